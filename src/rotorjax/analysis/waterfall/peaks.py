"""Spectral peaks of a waterfall: the largest local maximum per window in a band.

The peak bin is refined for the Hann window (Grandke 1983), which removes the
scalloping loss of a tone between bins; :func:`band_peak` picks a band in orders of
the rotor speed and leaves out the bins of the static offset and the 1x line.
"""

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Bool, Float, Int

HANN_MAIN_LOBE_BINS = 2
"""Half-width of the Hann main lobe in bins (Harris 1978, Table I): bins this close to
0 Hz or to the 1x line belong to the DC offset or the synchronous response."""

class SpectralPeak(eqx.Module):
    """The largest local maximum per window inside a frequency band.

    ``freq_hz`` and ``amplitude`` are refined from the ratio ``r`` of the larger
    neighbour bin to the maximum bin, exact for one tone under the Hann window
    (Grandke 1983, "Interpolation algorithms for discrete Fourier transforms of weighted
    signals", IEEE Trans. Instrum. Meas. 32(2)): the tone lies
    ``delta = (2 r - 1) / (r + 1)`` bins towards that neighbour and its amplitude is the
    bin value divided by the Hann kernel ``sinc(delta) / (1 - delta^2)``. ``index`` is
    the bin of the maximum (to read other channels' coefficients at the same bin);
    ``found`` is false where the band is empty or its maximum is no local maximum of
    the whole spectrum (the shoulder of a stronger line outside the band).
    """

    index: Int[Array, " n_windows"]
    freq_hz: Float[Array, " n_windows"]
    amplitude: Float[Array, " n_windows"]
    found: Bool[Array, " n_windows"]


@eqx.filter_jit
def spectral_peak(
    amplitude: Float[Array, "n_windows n_freq"],
    freq_hz: Float[Array, " n_freq"],
    f_low_hz: Float[Array, " n_windows"],
    f_high_hz: Float[Array, " n_windows"],
    allowed: Bool[Array, "n_windows n_freq"] | None = None,
) -> SpectralPeak:
    """Peak of ``amplitude`` within ``f_low_hz <= f <= f_high_hz`` (per window).

    ``allowed`` (optional) further restricts the bins the peak may lie on; the
    local-maximum test still compares with the neighbours outside.
    """
    amplitude = jnp.asarray(amplitude)
    freq_hz = jnp.asarray(freq_hz)
    f_low = jnp.broadcast_to(jnp.asarray(f_low_hz, dtype=float), amplitude.shape[:1])
    f_high = jnp.broadcast_to(jnp.asarray(f_high_hz, dtype=float), amplitude.shape[:1])
    in_band = (freq_hz >= f_low[:, None]) & (freq_hz <= f_high[:, None])
    if allowed is not None:
        in_band = in_band & allowed
    index = jnp.argmax(jnp.where(in_band, amplitude, -jnp.inf), axis=1)
    n_freq = freq_hz.shape[0]

    def at(offset):
        rows = jnp.clip(index + offset, 0, n_freq - 1)[:, None]
        return jnp.take_along_axis(amplitude, rows, axis=1)[:, 0]

    below, centre, above = at(-1), at(0), at(1)
    below = jnp.where(index > 0, below, 0.0)
    above = jnp.where(index < n_freq - 1, above, 0.0)
    found = jnp.any(in_band, axis=1) & (centre >= below) & (centre >= above) & (centre > 0)
    safe_centre = jnp.where(centre > 0, centre, 1.0)
    ratio = jnp.clip(jnp.maximum(below, above) / safe_centre, 0.0, 1.0)
    delta = jnp.where(above >= below, 1.0, -1.0) * (2 * ratio - 1) / (ratio + 1)
    delta = jnp.where(found, jnp.clip(delta, -0.5, 0.5), 0.0)
    hann_kernel = jnp.sinc(delta) / (1 - delta**2)
    df = freq_hz[1] - freq_hz[0]
    return SpectralPeak(
        index=index,
        freq_hz=freq_hz[index] + delta * df,
        amplitude=centre / hann_kernel,
        found=found,
    )


@eqx.filter_jit
def band_peak(
    amplitude: Float[Array, "n_windows n_freq"],
    freq_hz: Float[Array, " n_freq"],
    speed_hz: Float[Array, " n_windows"],
    lower_order: float,
    upper_order: float,
) -> SpectralPeak:
    """Peak between ``lower_order`` and ``upper_order`` times the rotor speed.

    Bins within the Hann main lobe (:data:`HANN_MAIN_LOBE_BINS`) of 0 Hz and of the
    1x line are left out, so that the static offset and the synchronous response
    cannot pose as a subsynchronous whirl.
    """
    freq_hz = jnp.asarray(freq_hz)
    speed_hz = jnp.asarray(speed_hz)
    guard = HANN_MAIN_LOBE_BINS * (freq_hz[1] - freq_hz[0])
    f = freq_hz[None, :]
    near_dc_or_1x = (jnp.abs(f) < guard) | (jnp.abs(f - speed_hz[:, None]) < guard)
    return spectral_peak(
        amplitude, freq_hz, lower_order * speed_hz, upper_order * speed_hz, ~near_dc_or_1x
    )
