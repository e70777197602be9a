"""Fit model parameters to whirl targets with the whirl-branch predictor (optax).

A run-up answers "which whirl, at what frequency, from which speed" in minutes; the
predictor (rotorjax.analysis.whirl_branches) answers the same questions in seconds
and is differentiable. This module fits a few bounded model parameters so that the
predicted Sub 2 branch meets measured (or published) targets:

- **Sub 2 frequency** ``f_k`` at rotor speeds ``Omega_k``: the whirl frequency of the
  harmonic-balance cycle at ``Omega_k`` (:func:`~rotorjax.analysis.whirl_branches.whirl_orbit`);
- **Sub 2 amplitude** ``a_k`` at rotor speeds ``Omega_k``: the cycle's largest inner-film
  forward whirl amplitude over the bearings, in inner clearances (what a run-up's
  waterfall shows; a measured orbit divided by the clearance);
- **Sub 3 onset** ``Omega_3``: where the Sub 2 cycle loses its stability to a second,
  slow whirl (the Neimark-Sacker point at which a run-up's Sub 3 appears,
  docs/whirl_branches.md). Its residual is the cycle's largest Floquet growth rate at
  ``Omega_3`` (Hill's method, the phase exponent excluded), divided by that growth
  rate's slope along the branch at the start: an error in Hz;
- **Sub 2 persistence** up to ``Omega_end``: the static equilibrium's Sub 2 mode must
  still be unstable there (otherwise the branch has returned to the equilibrium, a
  second Hopf point, below ``Omega_end``). A one-sided residual: its growth rate below
  a margin, over the slope of the growth rate with speed.

The loss is the sum of the squared relative errors. Parameters are log-factors on
model paths (:func:`rotorjax.scale_parameters`), each bounded to ``[lower, upper]``
by a logistic map of an unconstrained variable, so that the optimiser cannot leave
the range a designer states as plausible. Derivatives are forward mode (a few
parameters, each a tangent) through the implicit function theorem of the cycles and
the equilibrium (optimistix) and JAX's eigenvalue derivative.

The fit is a driver (host loop over a compiled residual, like ``whirl_branches``):
each iteration warm-starts the cycles from the previous iteration's, and a step on
which a cycle cannot be found (the branch moved past a target speed) is halved.
"""

import dataclasses
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from rotorjax.analysis.regimes import Regime
from rotorjax.analysis.stability_map import linear_stability, stability_map
from rotorjax.analysis.whirl_branches import continue_branch, floquet_exponents, whirl_orbit
from rotorjax.dynamics.system import OMEGA_REF, build_system
from rotorjax.model.parameter_paths import current_values, resolve_all, scale_parameters

_TWO_PI = 2.0 * np.pi


@dataclasses.dataclass(frozen=True)
class FitParameter:
    """One fitted quantity: a factor on the model's values at ``paths`` (all scaled by
    the same factor, e.g. the four journal elements), bounded to ``[lower, upper]``
    (factors on the starting model's values); ``reason`` says why that range."""

    name: str
    paths: tuple
    lower: float
    upper: float
    reason: str = ""

    def __post_init__(self):
        if not 0.0 < self.lower < 1.0 < self.upper:
            raise ValueError(f"FitParameter {self.name!r}: need 0 < lower < 1 < upper "
                             f"(factors on the start), got [{self.lower}, {self.upper}]")
        if isinstance(self.paths, str):
            object.__setattr__(self, "paths", (self.paths,))


@dataclasses.dataclass(frozen=True)
class WhirlTargets:
    """What the predicted Sub 2 branch should do (module docstring); None skips a term.

    ``sub2_frequency_hz``: ``((rotor speed, whirl frequency), ...)`` [Hz];
    ``sub2_amplitude``: ``((rotor speed, amplitude / inner clearance), ...)``;
    ``sub3_onset_hz``: the speed where the Sub 2 cycle loses stability [Hz];
    ``sub2_until_hz``: the speed up to which the equilibrium's Sub 2 mode stays
    unstable [Hz] (one-sided; off by default: a run-up can keep a Sub 2 whirl on
    another branch after the harmonic-balance branch has returned to the equilibrium,
    docs/calibration.md). Defaults: the published small passenger-car turbocharger
    (docs/targets.md).
    """

    sub2_frequency_hz: tuple = ((630.0, 371.0), (2170.0, 917.0))
    sub2_amplitude: tuple = ()
    sub3_onset_hz: float | None = 1890.0
    sub2_until_hz: float | None = None
    until_margin: float = 5.0
    """Growth rate [1/s] the Sub 2 mode must keep at ``sub2_until_hz``."""


class _Anchors(eqx.Module):
    """Warm starts and fixed scales of the residual, updated on the host each step."""

    cycles: jax.Array  # (k, 3N + 2): the Sub 2 cycles at the speeds of cycle_speeds()
    onset_cycle: jax.Array  # (3N + 2,): the cycle at the Sub 3 onset target
    onset_slope: jax.Array  # d(growth rate)/d(speed) [1/(s Hz)] there, at the start
    until_eigenvalue: jax.Array  # the Sub 2 eigenvalue at sub2_until_hz (complex)
    until_slope: jax.Array  # |d(growth rate)/d(speed)| there [1/(s Hz)]


def _cycle_speeds(targets: WhirlTargets) -> list:
    """The distinct rotor speeds [Hz] at which the fit needs a Sub 2 cycle."""
    pairs = tuple(targets.sub2_frequency_hz) + tuple(targets.sub2_amplitude)
    return sorted({float(speed) for speed, _ in pairs})


def _log_factors(z, parameters):
    lo = jnp.log(jnp.array([p.lower for p in parameters]))
    hi = jnp.log(jnp.array([p.upper for p in parameters]))
    return lo + (hi - lo) * jax.nn.sigmoid(z)


def _unconstrained_start(parameters):
    """z with factor 1 (the starting model) for every parameter."""
    lo = np.log([p.lower for p in parameters])
    hi = np.log([p.upper for p in parameters])
    u = -lo / (hi - lo)
    return jnp.asarray(np.log(u / (1.0 - u)))


def fitted_model(model, parameters, log_factors):
    """``model`` with each parameter's paths scaled by ``exp(log_factors[j])``."""
    paths = [path for p in parameters for path in p.paths]
    logs = jnp.concatenate([jnp.full((len(p.paths),), log_factors[j])
                            for j, p in enumerate(parameters)])
    return scale_parameters(model, paths, logs)


def _growth_excluding_phase(exponents):
    """Largest real part of the Floquet exponents other than the one nearest 0."""
    phase = jnp.argmin(jnp.abs(exponents))
    real = jnp.where(jnp.arange(exponents.size) == phase, -jnp.inf, exponents.real)
    return jnp.max(real)


def _nearest(values, target):
    return values[jnp.argmin(jnp.abs(values - target))]


def predicted(model, targets: WhirlTargets, anchors: _Anchors, phase_index: int):
    """The predictor's values for ``targets`` (a dict of arrays) and the new anchors.

    Pure JAX (jit, forward- and reverse-mode derivatives in the model's floats).
    Keys: ``sub2_frequency_hz`` (k,), ``sub2_amplitude`` (k,), ``sub3_onset_growth`` [1/s] and
    ``sub3_onset_error_hz`` (the onset's distance from its target, linearised),
    ``until_growth`` [1/s] and ``until_shortfall_hz`` (>= 0).
    """
    system = build_system(model)
    out = {}
    cycles = anchors.cycles
    speeds = _cycle_speeds(targets)
    if speeds:
        orbits = {speed: whirl_orbit(system, speed, anchors.cycles[k], phase_index)
                  for k, speed in enumerate(speeds)}
        cycles = jnp.stack([orbits[speed].y for speed in speeds])
        if targets.sub2_frequency_hz:
            out["sub2_frequency_hz"] = jnp.stack([orbits[speed].frequency_hz
                                                  for speed, _ in targets.sub2_frequency_hz])
        if targets.sub2_amplitude:
            out["sub2_amplitude"] = jnp.stack([jnp.max(orbits[speed].inner_amplitude)
                                               for speed, _ in targets.sub2_amplitude])
    onset_cycle = anchors.onset_cycle
    if targets.sub3_onset_hz is not None:
        orbit = whirl_orbit(system, targets.sub3_onset_hz, anchors.onset_cycle, phase_index)
        growth = _growth_excluding_phase(floquet_exponents(system, orbit.y))
        out["sub3_onset_growth"] = growth
        out["sub3_onset_error_hz"] = -growth / anchors.onset_slope
        onset_cycle = orbit.y
    until_eigenvalue = anchors.until_eigenvalue
    if targets.sub2_until_hz is not None:
        lam = _nearest(linear_stability(system, targets.sub2_until_hz).eigenvalues,
                       anchors.until_eigenvalue)
        out["until_growth"] = jnp.real(lam)
        out["until_shortfall_hz"] = jax.nn.relu(targets.until_margin - jnp.real(lam)) \
            / anchors.until_slope
        until_eigenvalue = lam
    new = eqx.tree_at(lambda a: (a.cycles, a.onset_cycle, a.until_eigenvalue), anchors,
                      (cycles, onset_cycle, until_eigenvalue))
    return out, jax.lax.stop_gradient(new)


def _residuals(values, targets: WhirlTargets):
    """Relative errors, one per target term."""
    parts = []
    if targets.sub2_frequency_hz:
        wanted = jnp.array([f for _, f in targets.sub2_frequency_hz])
        parts.append((values["sub2_frequency_hz"] - wanted) / wanted)
    if targets.sub2_amplitude:
        wanted = jnp.array([a for _, a in targets.sub2_amplitude])
        parts.append((values["sub2_amplitude"] - wanted) / wanted)
    if targets.sub3_onset_hz is not None:
        parts.append(jnp.atleast_1d(values["sub3_onset_error_hz"] / targets.sub3_onset_hz))
    if targets.sub2_until_hz is not None:
        parts.append(jnp.atleast_1d(values["until_shortfall_hz"] / targets.sub2_until_hz))
    return jnp.concatenate(parts)


@dataclasses.dataclass(frozen=True)
class CalibrationStep:
    """One accepted iterate: ``factors`` (per parameter), ``loss``, ``values`` (the
    predictor's, numpy)."""

    factors: np.ndarray
    loss: float
    values: dict


@dataclasses.dataclass(frozen=True)
class Calibration:
    """The result of :func:`calibrate_whirl`: ``model`` (the best iterate's),
    ``factors`` / ``values`` (its parameter factors and absolute values, per
    parameter: the first path's), ``history`` (every accepted step), ``targets``,
    ``parameters``, ``wall_time_s``."""

    model: object
    parameters: tuple
    targets: WhirlTargets
    factors: np.ndarray
    values: np.ndarray
    history: tuple
    wall_time_s: float

    @property
    def best(self) -> CalibrationStep:
        return min(self.history, key=lambda s: s.loss)

    def table(self) -> str:
        """Markdown: each parameter's start, fitted value and range."""
        lines = ["| parameter | start | fitted | factor | range | why |",
                 "| --- | --- | --- | ---: | --- | --- |"]
        for p, f, v in zip(self.parameters, self.factors, self.values, strict=True):
            start = v / f
            lines.append(f"| {p.name} | {start:.4g} | {v:.4g} | {f:.3f} | "
                         f"{start * p.lower:.3g}-{start * p.upper:.3g} | {p.reason} |")
        return "\n".join(lines)


class CalibrationError(RuntimeError):
    """The predictor cannot start the fit (e.g. no Sub 2 branch through a target)."""


def _interpolated_cycle(branch, speed_hz):
    hits = branch.at(speed_hz)
    if not hits:
        raise CalibrationError(
            f"the starting model's Sub 2 branch does not pass {speed_hz:g} Hz (it spans "
            f"{branch.speed_hz.min():.0f}-{branch.speed_hz.max():.0f} Hz and ended: "
            f"{branch.end}); start from a model whose Sub 2 whirl reaches the targets")
    k, w = hits[0]
    y = (1 - w) * branch.states[k] + w * branch.states[k + 1]
    y[-1] = _TWO_PI * speed_hz / OMEGA_REF
    return jnp.asarray(y)


def _anchors(model, targets, *, step, max_points, speed_range_hz=(5.0, 3500.0), n_speeds=96):
    """Continue the starting model's Sub 2 branch; warm starts and slopes from it."""
    system = build_system(model)
    smap = stability_map(system, speed_range_hz=speed_range_hz, n_speeds=n_speeds)
    hopf = [h for h in smap.hopf_points
            if h.destabilising and h.forward and h.regime == Regime.SUB2]
    if not hopf:
        raise CalibrationError("the starting model has no destabilising forward Sub 2 Hopf "
                               "point: nothing to fit")
    branch = continue_branch(system, hopf[0], step=step, max_points=max_points,
                             stability=False)
    n = system.layout.size
    speeds = _cycle_speeds(targets)
    cycles = jnp.stack([_interpolated_cycle(branch, s) for s in speeds]) if speeds \
        else jnp.zeros((0, 3 * n + 2))
    p = branch.phase_index
    onset_cycle, onset_slope = jnp.zeros(3 * n + 2), jnp.asarray(1.0)
    if targets.sub3_onset_hz is not None:
        growth, ds = [], 0.005 * targets.sub3_onset_hz
        for s in (targets.sub3_onset_hz - ds, targets.sub3_onset_hz + ds):
            orbit = whirl_orbit(system, s, _interpolated_cycle(branch, s), p)
            growth.append(float(_growth_excluding_phase(floquet_exponents(system, orbit.y))))
        onset_slope = jnp.asarray((growth[1] - growth[0]) / (2.0 * ds))
        if abs(float(onset_slope)) < 1e-4:
            raise CalibrationError(f"the Sub 2 cycle's stability does not change near "
                                   f"{targets.sub3_onset_hz:g} Hz: no Sub 3 onset to move")
        onset_cycle = _interpolated_cycle(branch, targets.sub3_onset_hz)
    until_eigenvalue, until_slope = jnp.asarray(0j), jnp.asarray(1.0)
    if targets.sub2_until_hz is not None:
        until_eigenvalue, until_slope = _until_anchor(system, smap, branch, targets)
    anchors = _Anchors(cycles=cycles, onset_cycle=onset_cycle, onset_slope=onset_slope,
                       until_eigenvalue=until_eigenvalue, until_slope=until_slope)
    return anchors, p, branch


def _until_anchor(system, smap, branch, targets):
    """The Sub 2 eigenvalue at ``sub2_until_hz`` and its growth rate's slope."""
    speed = targets.sub2_until_hz
    ratio = branch.frequency_hz[-1] / branch.speed_hz[-1]
    found = []
    for s in (speed - 50.0, speed):
        lin = linear_stability(system, s)
        codes = np.asarray(lin.regime)
        freq = np.asarray(lin.frequency_hz)
        values = np.asarray(lin.eigenvalues)
        candidates = np.flatnonzero((codes == Regime.SUB2.code) & (freq > 0))
        if candidates.size == 0:
            raise CalibrationError(f"no Sub 2 mode of the equilibrium at {s:g} Hz")
        k = candidates[np.argmin(np.abs(freq[candidates] - ratio * s))]
        found.append(values[k])
    slope = abs(found[1].real - found[0].real) / 50.0
    return jnp.asarray(found[1]), jnp.asarray(max(slope, 1e-3))


def calibrate_whirl(model, parameters, targets: WhirlTargets = WhirlTargets(), *,
                    steps: int = 120, learning_rate: float = 0.2, decay: float = 0.99,
                    tolerance: float = 1e-4,
                    branch_step: float = 0.1, max_points: int = 250,
                    speed_range_hz=(5.0, 3500.0), n_speeds: int = 96,
                    progress: bool = True) -> Calibration:
    """Fit ``parameters`` (:class:`FitParameter`) of ``model`` (a rigid-shell
    Turbocharger) so that its predicted Sub 2 branch meets ``targets`` (module
    docstring): optax Adam on the unconstrained variables (its learning rate
    ``learning_rate * decay^k`` at step k), ``steps`` iterations at most, stopping when
    the loss (sum of squared relative errors) is below ``tolerance``.

    The starting branch comes from the stability map over ``speed_range_hz`` at
    ``n_speeds`` speeds and pseudo-arclength steps of ``branch_step`` (at most
    ``max_points``). Returns the best iterate (:class:`Calibration`); confirm it with
    run-ups, which the predictor approximates (docs/whirl_branches.md).
    """
    parameters = tuple(parameters)
    if not parameters:
        raise ValueError("calibrate_whirl: give at least one FitParameter")
    resolve_all(model, [path for p in parameters for path in p.paths])  # names bad paths
    start = time.perf_counter()
    anchors, phase_index, _ = _anchors(model, targets, step=branch_step, max_points=max_points,
                                       speed_range_hz=speed_range_hz, n_speeds=n_speeds)

    @eqx.filter_jit
    def evaluate(z, anchors):
        def res(z):
            values, new = predicted(fitted_model(model, parameters, _log_factors(z, parameters)),
                                    targets, anchors, phase_index)
            return _residuals(values, targets), (values, new)

        r, jac, (values, new) = _residuals_and_jacobian(res, z)
        return r, jac, values, new

    schedule = optax.exponential_decay(learning_rate, transition_steps=1, decay_rate=decay)
    optimiser = optax.adam(schedule)
    z = _unconstrained_start(parameters)
    state = optimiser.init(z)
    history = []
    z_prev, r, jac, values, anchors = _attempt(evaluate, z, anchors)
    if r is None:
        raise CalibrationError("the predictor fails at the starting model")
    for it in range(steps):
        loss = float(np.sum(np.square(r)))
        history.append(CalibrationStep(
            factors=np.exp(np.asarray(_log_factors(z_prev, parameters))), loss=loss,
            values={k: np.asarray(v) for k, v in values.items()}))
        if progress:
            print(f"calibrate_whirl: step {it}: loss {loss:.3e}, factors "
                  f"{np.round(history[-1].factors, 4).tolist()}", flush=True)
        if loss < tolerance:
            break
        grad = 2.0 * jac.T @ r
        updates, state = optimiser.update(grad, state)
        for _ in range(6):  # halve a step on which a cycle is lost
            z_try = z_prev + updates
            outcome = _attempt(evaluate, z_try, anchors)
            if outcome[1] is not None:
                break
            updates = 0.5 * updates
        else:
            if progress:
                print("calibrate_whirl: no step keeps the cycles; stopping", flush=True)
            break
        z_prev, r, jac, values, anchors = outcome
    best = min(history, key=lambda s: s.loss)
    log_best = jnp.log(jnp.asarray(best.factors))
    fitted = fitted_model(model, parameters, log_best)
    absolute = np.array([current_values(fitted, [p.paths[0]])[0] for p in parameters])
    return Calibration(model=fitted, parameters=parameters, targets=targets,
                       factors=best.factors, values=absolute, history=tuple(history),
                       wall_time_s=time.perf_counter() - start)


def _residuals_and_jacobian(res, z):
    """Residuals, their Jacobian in ``z`` (forward mode, one tangent per parameter) and
    the auxiliary output, in one pass."""
    def both(z):
        r, aux = res(z)
        return r, (r, aux)

    jac, (r, aux) = jax.jacfwd(both, has_aux=True)(z)
    return r, jac, aux


def _attempt(evaluate, z, anchors):
    """``(z, r, jac, values, new anchors)``, or ``(z, None, ...)`` where a cycle's
    Newton iteration fails (equinox raises on the host) or gives non-finite values."""
    try:
        r, jac, values, new = evaluate(z, anchors)
        jax.block_until_ready(r)
    except eqx.EquinoxRuntimeError:
        return z, None, None, None, anchors
    if not (np.all(np.isfinite(np.asarray(r))) and np.all(np.isfinite(np.asarray(jac)))):
        return z, None, None, None, anchors
    return z, r, jac, values, new
