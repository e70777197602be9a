"""Housing design against the "constant tone": eigenfrequencies out of the Sub 2 band.

The seed paper's conclusion (Sec. 4): the Sub 2 whirl of the inner films is the
critical excitation of the housing, and a housing eigenfrequency inside the band of
frequencies that Sub 2 sweeps over the run-up magnifies it (a broad resonance, the
"constant tone", where Sub 2 changes slowly with speed); "the turbocharger design
demands to avoid magnification ... by shifting the housing's eigenfrequencies out of
the Sub 2 excitation frequency range". This module does that with gradients:

1. :func:`sub2_band`: the band ``(low, high)`` [Hz] swept by Sub 2 in a run-up (from
   the tracks of :func:`rotorjax.classify_subsynchronous`; NumPy analysis of a finished
   result); :func:`excitation_band` spans several regimes.
2. :func:`band_clearance_loss`: a smooth exterior penalty on eigenfrequencies inside the
   band widened by a margin, in log frequency.
3. :class:`ClearanceObjective`: that penalty for chosen modes of the beam-frame housing
   (:func:`rotorjax.build_housing_frame`), followed by their shapes, as a function of
   the logarithms of chosen :class:`rotorjax.HousingFrameParams` fields, plus a ridge
   on the parameter changes and on the change of the housing mass; a pure pytree
   callable (``jit``, ``grad``, ``vmap``).
4. :func:`optimise_housing`: Adam (optax) on that objective with box bounds on the
   parameter changes, returning a :class:`HousingDesign` with the history.
5. :func:`line_amplitude`: the check by re-simulation -- the shell response at the
   Sub 2 frequency over the run-up (e.g. before and after the design change).

Which way each mode moves (``sides``): to the band edge that is nearer in *log*
frequency (:func:`nearest_sides`). An eigenfrequency ``f ~ sqrt(k / m)`` changes by
``d log f = (d log k - d log m) / 2``, so the relative frequency change measures the
relative change of stiffness or mass needed: the nearer edge in log frequency is the
cheaper design change. Modes already outside the band get the side they lie on, so the
penalty keeps them there while the others move (the parameters couple the modes).
Cheaper is not always better: a mode sent below Sub 2 may land in the band of Sub 3
(the outer-film whirl, lower in frequency), so the band to clear should span every
whirl the mode must avoid (:func:`excitation_band` of ``("sub2", "sub3")``), or the
``sides`` be given.

Transforms: the loss and the objective work under ``jit``, ``grad``, ``vmap`` and
``vmap(grad(...))`` (a batch of design gradients in one compiled call: the eigenproblem's
derivative, :func:`rotorjax.linalg.eigen.generalized_eigh`, is free of the batched
triangular solves that deadlock XLA:CPU in jax 0.10.2, docs/gradients.md).
"""

import dataclasses
from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jaxtyping import Array, Float, Int
from tqdm.auto import tqdm

from rotorjax.analysis.regimes import Regime, parse_regimes
from rotorjax.analysis.resonance import shell_waterfall
from rotorjax.linalg.eigen import undamped_modes
from rotorjax.model.housing import label_mode_shapes, most_similar_modes
from rotorjax.model.housing_frame import (
    HousingFrameParams,
    build_housing_frame,
    housing_frame_mass,
)
from rotorjax.model.validation import is_concrete

DESIGN_PARAMETERS = ("outlet_width_x", "outlet_height_y", "outlet_wall", "neck_width_x",
                     "neck_height_y", "neck_wall")
"""Default design variables: the cross-sections of the outlet duct (the mount at the
turbine outlet, which sets Mode-in I) and of the neck between bearing and turbine
housing (which sets Mode-out I) -- dimensions a housing designer can change without
moving the bearings or the volutes."""
DESIGN_MODES = ("Mode-in I", "Mode-out I")
"""Default modes to keep out of the band: the two the paper sees excited by Sub 2
(Mode-in II has its node at the bearings and is hardly excited, paper Sec. 3.1.2)."""
DEFAULT_MARGIN_HZ = 30.0
"""Band widening on each side [Hz]: 10 % of the lower edge (~300 Hz) of the preset's
Sub 2 band, two and a half half-power bandwidths ``2 zeta f`` of a 2 %-damped mode
there; 10 % detuning cuts the resonant magnification ``1 / (2 zeta)`` about five-fold
(``1 / |1 - r^2|`` at ``r = 1.1``, Chopra 2012, Sec. 3.2)."""
DEFAULT_SHARPNESS = 0.01
"""Width ``s`` of the smooth corner of the penalty, in log frequency (1 %)."""
DEFAULT_PARAMETER_WEIGHT = 0.1
"""Ridge weight on ``sum log(p / p_0)^2``: with the penalty's unit slope inside the band,
a converged mode sits a few ``s`` beyond the widened edge (where the penalty's slope
``sigmoid(v / s)`` balances the ridge)."""
DEFAULT_MASS_WEIGHT = 0.1
"""Ridge weight on ``log(m / m_0)^2`` of the housing mass."""
DEFAULT_BOUNDS = (0.5, 2.0)
"""Each design parameter stays within these factors of its start value."""


# --- the band ---------------------------------------------------------------------------

def excitation_band(subsync, regimes=(Regime.SUB2,), *, percentiles=(0.0, 100.0)
                    ) -> tuple[float, float]:
    """``(low, high)`` [Hz]: the span of the whirl frequencies of ``regimes`` in a run-up.

    ``regimes``: one :class:`rotorjax.Regime` or several (or their names, ``"sub2"`` or
    ``"Sub 2"``).

    ``subsync``: a :class:`rotorjax.SubsyncResult` (or anything with ``freq_hz`` of shape
    ``(3, n_windows)`` in Sub 1/2/3 order, NaN where a regime is absent). Each regime's
    band is spanned by the ``percentiles`` of its detected frequencies (default: all of
    them, min to max; e.g. ``(1, 99)`` drops isolated misdetections); several regimes
    give the span from the lowest to the highest (a mode in a gap between them narrower
    than the margins would still be excited).
    """
    low_pct, high_pct = percentiles
    if not 0.0 <= low_pct < high_pct <= 100.0:
        raise ValueError(f"percentiles: need 0 <= low < high <= 100, got {percentiles}")
    edges = []
    for regime in parse_regimes(regimes):
        freq = np.asarray(subsync.freq_hz, dtype=float)[regime.row]
        freq = freq[np.isfinite(freq)]
        if freq.size == 0:
            raise ValueError(f"excitation_band: the run-up has no {regime} whirl")
        edges.append(np.percentile(freq, [low_pct, high_pct]))
    edges = np.asarray(edges)
    return float(edges[:, 0].min()), float(edges[:, 1].max())


def sub2_band(subsync, *, percentiles=(0.0, 100.0)) -> tuple[float, float]:
    """``(low, high)`` [Hz]: the whirl frequencies Sub 2 sweeps over a run-up.

    :func:`excitation_band` of Sub 2 alone (see there for ``subsync`` and ``percentiles``).
    """
    return excitation_band(subsync, (Regime.SUB2,), percentiles=percentiles)


def _widened_log_edges(band, margin_hz):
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
    log_low, log_high = _widened_log_edges(band, margin_hz)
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


# --- the housing objective ------------------------------------------------------------

def _check_names(params, names):
    fields = {f.name for f in dataclasses.fields(params)}
    for name in names:
        if name not in fields or name == "clamped" or np.shape(getattr(params, name)) != ():
            raise ValueError(f"names: {name!r} is not a scalar float field of "
                             "HousingFrameParams")


def scaled_params(params: HousingFrameParams, names, log_ratio) -> HousingFrameParams:
    """``params`` with each field ``names[i]`` multiplied by ``exp(log_ratio[i])``."""
    log_ratio = jnp.asarray(log_ratio, dtype=float)
    values = [getattr(params, n) * jnp.exp(log_ratio[i]) for i, n in enumerate(names)]
    return eqx.tree_at(lambda p: [getattr(p, n) for n in names], params, values)


def followed_modes(params: HousingFrameParams, reference_shapes):
    """``(frequencies_hz, index)`` of the modes of ``build_housing_frame(params)`` most
    like ``reference_shapes`` ``(n_dof, n_modes)``.

    Each reference picks its most similar mode
    (:func:`rotorjax.model.housing.most_similar_modes`), so a mode keeps its identity
    when it crosses another one (Mode-in I rising past Mode-in II). The choice is
    piecewise constant, the frequency differentiable.
    """
    housing = build_housing_frame(params)
    omega, shapes = undamped_modes(housing.M, housing.K)
    index = most_similar_modes(housing.M, reference_shapes, shapes)
    return omega[index] / (2.0 * jnp.pi), index


def resolve_modes(params: HousingFrameParams, modes: Sequence[str | int]):
    """``(shapes (n_dof, n_modes), frequencies_hz, names)`` of ``modes`` of the housing
    ``build_housing_frame(params)``: labels such as ``"Mode-out I"``
    (:func:`rotorjax.model.housing.label_mode_shapes`) or indices of the ascending
    spectrum. Concrete values only (labels are strings)."""
    housing = build_housing_frame(params)
    omega, shapes = (np.asarray(a) for a in undamped_modes(housing.M, housing.K))
    frequencies = omega / (2.0 * np.pi)
    labels = label_mode_shapes(housing, frequencies, shapes)
    index = [labels.index(m) if isinstance(m, str) else int(m) for m in modes]
    if not index:
        raise ValueError("modes: choose at least one mode")
    return shapes[:, index], frequencies[index], tuple(labels.name[k] for k in index)


class ObjectiveTerms(eqx.Module):
    """The parts of one objective evaluation: the clearance penalty, the ridge terms,
    the followed eigenfrequencies [Hz] and their positions in the ascending spectrum,
    and the housing mass [kg]."""

    clearance: Float[Array, ""]
    regularisation: Float[Array, ""]
    frequencies_hz: Float[Array, " n_modes"]
    mode_index: Int[Array, " n_modes"]
    mass_kg: Float[Array, ""]


class ClearanceObjective(eqx.Module):
    """Band clearance of chosen housing modes as a function of log parameter ratios.

    ``objective(log_ratio) -> (loss, ObjectiveTerms)`` with ``log_ratio[i] =
    log(p_i / p_i0)`` for the fields ``names`` of the start design ``params``:

        loss = band_clearance_loss(f, band, margin_hz, sides)
               + parameter_weight * sum_i log_ratio_i^2
               + mass_weight * log(m / m_0)^2,

    with the undamped eigenfrequencies ``f`` of the modes of
    :func:`rotorjax.build_housing_frame` that follow the start design's ``modes``
    (:func:`followed_modes`) and the frame mass ``m``. The ridge (Tikhonov) terms keep
    the design near the start: among the changes that clear the band, small relative
    ones, and little added mass. ``sides`` default: :func:`nearest_sides` of the start
    frequencies. Construct it with concrete values (the modes are found by their
    labels); the call is pure: jit, grad and vmap over ``log_ratio`` and the float
    leaves.
    """

    params: HousingFrameParams
    reference_shapes: Float[Array, "n_dof n_modes"]
    band: Float[Array, "2"]
    margin_hz: Float[Array, ""]
    sides: Float[Array, " n_modes"]
    parameter_weight: Float[Array, ""]
    mass_weight: Float[Array, ""]
    sharpness: Float[Array, ""]
    names: tuple[str, ...] = eqx.field(static=True)
    mode_names: tuple[str, ...] = eqx.field(static=True)

    def __init__(self, params, band, *, names=DESIGN_PARAMETERS, modes=DESIGN_MODES,
                 sides=None, margin_hz=DEFAULT_MARGIN_HZ,
                 parameter_weight=DEFAULT_PARAMETER_WEIGHT, mass_weight=DEFAULT_MASS_WEIGHT,
                 sharpness=DEFAULT_SHARPNESS):
        _check_names(params, names)
        shapes, frequencies, self.mode_names = resolve_modes(params, modes)
        self.params = params
        self.reference_shapes = jnp.asarray(shapes)
        self.band = jnp.asarray(band, dtype=float)
        self.margin_hz = jnp.asarray(margin_hz, dtype=float)
        self.names = tuple(names)
        if sides is None:
            sides = nearest_sides(frequencies, self.band, self.margin_hz)
        self.sides = jnp.broadcast_to(jnp.asarray(sides, dtype=float), frequencies.shape)
        self.parameter_weight = jnp.asarray(parameter_weight, dtype=float)
        self.mass_weight = jnp.asarray(mass_weight, dtype=float)
        self.sharpness = jnp.asarray(sharpness, dtype=float)

    def __check_init__(self):
        _widened_log_edges(self.band, self.margin_hz)
        if is_concrete(self.sides) and not np.all(np.abs(np.asarray(self.sides)) == 1.0):
            raise ValueError(f"sides: each must be -1 or +1, got {np.asarray(self.sides)}")

    def __call__(self, log_ratio):
        design = scaled_params(self.params, self.names, log_ratio)
        frequencies, index = followed_modes(design, self.reference_shapes)
        mass = housing_frame_mass(design)
        clearance = band_clearance_loss(frequencies, self.band, self.margin_hz,
                                        sides=self.sides, sharpness=self.sharpness)
        regularisation = (self.parameter_weight * jnp.sum(jnp.asarray(log_ratio) ** 2)
                          + self.mass_weight
                          * jnp.log(mass / housing_frame_mass(self.params)) ** 2)
        return clearance + regularisation, ObjectiveTerms(clearance, regularisation,
                                                          frequencies, index, mass)

    @eqx.filter_jit
    def value_and_grad(self, log_ratio):
        """``((loss, ObjectiveTerms), d loss / d log_ratio)``, jit-compiled once per
        structure (names, modes) and shared by every objective of that structure."""
        return jax.value_and_grad(self, has_aux=True)(log_ratio)


# --- the optimiser --------------------------------------------------------------------

class HousingDesign(eqx.Module):
    """Result of :func:`optimise_housing`: the designs and the optimisation history.

    ``objective``: the :class:`ClearanceObjective` minimised (start design, band,
    margin, sides, weights, parameter and mode names); ``params``: the optimised
    :class:`rotorjax.HousingFrameParams`, ``log_ratio`` its ``log(p / p_0)`` of the
    fields ``objective.names``. History, one row per step plus the final design
    (``steps + 1`` rows): ``loss``, ``clearance``, ``frequencies_hz`` and
    ``mode_index`` (position in the ascending spectrum) of the followed modes
    ``(steps + 1, n_modes)``, ``mass_kg``.
    """

    objective: ClearanceObjective
    params: HousingFrameParams
    log_ratio: Float[Array, " n_params"]
    loss: Float[Array, " n_rows"]
    clearance: Float[Array, " n_rows"]
    frequencies_hz: Float[Array, "n_rows n_modes"]
    mode_index: Int[Array, "n_rows n_modes"]
    mass_kg: Float[Array, " n_rows"]

    @property
    def initial_params(self) -> HousingFrameParams:
        """The start design."""
        return self.objective.params

    @property
    def cleared(self):
        """Per followed mode: is its final eigenfrequency outside the band (no margin)?"""
        f = np.asarray(self.frequencies_hz[-1])
        low, high = np.asarray(self.objective.band)
        return (f < low) | (f > high)

    def table(self):
        """Rows ``{"mode", "side", "before_hz", "after_hz", "index_before", "index_after",
        "cleared"}`` of the followed modes."""
        return [
            {"mode": name, "side": "below" if side < 0 else "above",
             "before_hz": float(self.frequencies_hz[0, i]),
             "after_hz": float(self.frequencies_hz[-1, i]),
             "index_before": int(self.mode_index[0, i]),
             "index_after": int(self.mode_index[-1, i]), "cleared": bool(self.cleared[i])}
            for i, (name, side) in enumerate(zip(self.objective.mode_names,
                                                 np.asarray(self.objective.sides)))
        ]

    def parameter_table(self):
        """Rows ``{"name", "before", "after", "ratio"}`` of the design parameters [SI]."""
        return [
            {"name": n, "before": float(getattr(self.initial_params, n)),
             "after": float(getattr(self.params, n)), "ratio": float(np.exp(self.log_ratio[i]))}
            for i, n in enumerate(self.objective.names)
        ]

    def plot(self, target=None):
        """Followed eigenfrequencies over the steps; see
        :func:`rotorjax.plots.design.plot_design`."""
        from rotorjax.plots.design import plot_design

        return plot_design(self, target)


def optimise_housing(params: HousingFrameParams, band, *, names=DESIGN_PARAMETERS,
                     modes=DESIGN_MODES, sides=None, margin_hz=DEFAULT_MARGIN_HZ,
                     steps=200, learning_rate=0.02, bounds=DEFAULT_BOUNDS,
                     parameter_weight=DEFAULT_PARAMETER_WEIGHT,
                     mass_weight=DEFAULT_MASS_WEIGHT, sharpness=DEFAULT_SHARPNESS,
                     progress=False) -> HousingDesign:
    """Move housing ``modes`` out of ``band`` by changing the fields ``names`` of ``params``.

    Minimises :class:`ClearanceObjective` over ``log(p / p_0)`` with Adam (Kingma and
    Ba, ICLR 2015; ``optax.adam``) for ``steps`` steps of ``learning_rate`` (in log
    units: about the largest relative change per step), projecting after each step onto
    the box ``bounds`` (factors on the start values). ``modes``: labels (found with
    :func:`rotorjax.model.housing.label_mode_shapes` on the start design) or indices
    of its ascending spectrum, followed by their shapes (:func:`followed_modes`);
    ``sides``: -1/+1 per mode, default the nearer edge in log frequency
    (:func:`nearest_sides`). Each step is one call of the jit-compiled
    :meth:`ClearanceObjective.value_and_grad`; the loop itself is Python (``progress``
    shows a tqdm bar).
    """
    lower, upper = bounds
    if not 0.0 < lower <= 1.0 <= upper:
        raise ValueError(f"bounds: need 0 < lower <= 1 <= upper (factors), got {bounds}")
    if steps < 0:
        raise ValueError(f"steps: must be >= 0, got {steps}")
    objective = ClearanceObjective(params, band, names=names, modes=modes, sides=sides,
                                   margin_hz=margin_hz, parameter_weight=parameter_weight,
                                   mass_weight=mass_weight, sharpness=sharpness)
    optimiser = optax.adam(optax.cosine_decay_schedule(learning_rate, max(steps, 1)))

    @jax.jit
    def update(log_ratio, gradient, state):
        change, state = optimiser.update(gradient, state, log_ratio)
        return jnp.clip(optax.apply_updates(log_ratio, change), np.log(lower),
                        np.log(upper)), state

    log_ratio = jnp.zeros(len(objective.names))
    state = optimiser.init(log_ratio)
    history = []
    bar = tqdm(total=steps, disable=not progress, desc="housing design")
    for _ in range(steps):
        (loss, terms), gradient = objective.value_and_grad(log_ratio)
        history.append((loss, terms))
        log_ratio, state = update(log_ratio, gradient, state)
        bar.update()
        bar.set_postfix(loss=f"{float(loss):.3e}")
    bar.close()
    history.append(objective.value_and_grad(log_ratio)[0])  # the same compiled function
    losses, terms = zip(*history)
    return HousingDesign(
        objective=objective,
        params=scaled_params(params, objective.names, log_ratio),
        log_ratio=log_ratio,
        loss=jnp.stack(losses),
        clearance=jnp.stack([t.clearance for t in terms]),
        frequencies_hz=jnp.stack([t.frequencies_hz for t in terms]),
        mode_index=jnp.stack([t.mode_index for t in terms]),
        mass_kg=jnp.stack([t.mass_kg for t in terms]),
    )


# --- the check by re-simulation ---------------------------------------------------------

def line_amplitude(response, subsync, regime=Regime.SUB2, *, bearing="compressor", axis="x",
                   window_s=None):
    """``(speed_hz, amplitude)``: the shell motion [C_o] at a whirl regime's frequency.

    The waterfall (:func:`rotorjax.signal_waterfall`) of one shell channel of a
    :class:`rotorjax.HousingResponse` normalised by C_o (the channel the paper and
    :func:`rotorjax.find_housing_resonances` read), and per window the spectral peak
    within one bin of the regime's whirl frequency (``subsync``: its window nearest in
    time; a :class:`rotorjax.SubsyncResult` or anything with ``time_s`` and
    ``freq_hz``), refined for the Hann window; twice the one-sided value, the
    amplitude of a real signal. NaN where the regime is absent or shows no peak.
    NumPy analysis of a finished response.
    """
    if response.speed_hz is None:
        raise ValueError("line_amplitude: the response has no speed_hz")
    row = Regime.parse(regime).row
    waterfall = shell_waterfall(response, bearing, axis, window_s)
    track_time = np.asarray(subsync.time_s, dtype=float)
    nearest = np.rint(np.interp(np.asarray(waterfall.time_s), track_time,
                                np.arange(track_time.size))).astype(int)
    line = np.asarray(subsync.freq_hz, dtype=float)[row][nearest]
    peak = waterfall.line_peak(line)
    amplitude = np.where(np.asarray(peak.found), 2.0 * np.asarray(peak.amplitude), np.nan)
    return np.asarray(waterfall.speed_hz), amplitude
