"""The band clearance penalty: a smooth exterior penalty on eigenfrequencies in a band.

The band is widened by a margin on each side and the penalty measured in log frequency
(module docstring of :mod:`rotorjax.analysis.design` for why); jit/grad/vmap-safe.
"""

import jax
import jax.numpy as jnp
import numpy as np

from rotorjax.model.validation import is_concrete

DEFAULT_MARGIN_HZ = 30.0
"""Band widening on each side [Hz]: 10 % of the lower edge (~300 Hz) of the preset's
Sub 2 band, two and a half half-power bandwidths ``2 zeta f`` of a 2 %-damped mode
there; 10 % detuning cuts the resonant magnification ``1 / (2 zeta)`` about five-fold
(``1 / |1 - r^2|`` at ``r = 1.1``, Chopra 2012, Sec. 3.2)."""
DEFAULT_SHARPNESS = 0.01
"""Width ``s`` of the smooth corner of the penalty, in log frequency (1 %)."""


def widened_log_edges(band, margin_hz):
    """``log(low - margin)``, ``log(high + margin)`` with the band checked when concrete."""
    if np.shape(band) != (2,):
        raise ValueError(f"band: shape {np.shape(band)}, expected (2,) = (low, high) [Hz]")
    if is_concrete((band, margin_hz)):
        (low, high), margin = np.asarray(band, dtype=float), float(np.asarray(margin_hz))
        if not 0.0 < low < high:
            raise ValueError(f"band: need 0 < low < high [Hz], got {(low, high)}")
        if not 0.0 <= margin < low:
            raise ValueError(f"margin_hz: need 0 <= margin < band low {low} Hz, got {margin}")
    band = jnp.asarray(band, dtype=float)
    return jnp.log(band[0] - margin_hz), jnp.log(band[1] + margin_hz)


def _violations(frequencies_hz, band, margin_hz):
    """``(below, above)``: how far (log f) each mode must fall / rise to clear the band.

    Positive inside the widened band, negative outside on that side.
    """
    log_low, log_high = widened_log_edges(band, margin_hz)
    log_f = jnp.log(jnp.asarray(frequencies_hz, dtype=float))
    return log_f - log_low, log_high - log_f


def nearest_sides(frequencies_hz, band, margin_hz=DEFAULT_MARGIN_HZ):
    """``-1`` (move below the band) or ``+1`` (above) per mode: the nearer edge in log f.

    See the module docstring for why log frequency. A mode outside the widened band gets
    the side it lies on.
    """
    below, above = _violations(frequencies_hz, band, margin_hz)
    return jnp.where(below < above, -1.0, 1.0)


def band_clearance_loss(frequencies_hz, band, margin_hz=DEFAULT_MARGIN_HZ, *, sides=None,
                        sharpness=DEFAULT_SHARPNESS):
    """Smooth penalty on eigenfrequencies inside ``band`` widened by ``margin_hz``.

    Per mode the violation ``v`` is the log-frequency distance it still has to travel to
    the widened edge of its side (``sides``: -1 below, +1 above; default
    :func:`nearest_sides`); the penalty is the softplus hinge ``s log(1 + exp(v / s))``
    of ``sharpness`` ``s`` (a smooth exterior penalty, Nocedal and Wright, *Numerical
    Optimization*, 2nd ed., 2006, Sec. 17.1): ``~ v`` inside, a pull of unit slope
    towards the edge however deep the mode sits, and decaying like ``s exp(v / s)``
    outside, smooth everywhere. Returns the sum over the modes (log frequency).
    jit/grad/vmap-safe in every argument.
    """
    below, above = _violations(frequencies_hz, band, margin_hz)
    if sides is None:
        sides = nearest_sides(frequencies_hz, band, margin_hz)
    violation = jnp.where(jnp.asarray(sides) < 0, below, above)
    return jnp.sum(sharpness * jax.nn.softplus(violation / sharpness))
