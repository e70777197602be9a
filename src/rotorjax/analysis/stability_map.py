"""Linear stability map of the rotor in its floating ring bearings, and its Hopf points.

At each constant rotor speed Omega the machine's static equilibrium x*
(:func:`rotorjax.analysis.system_equilibrium.system_equilibrium`: reduced rotor, ring
translations, ring spins from the torque balance) is linearised, ``J = df/dx (x*)``
(the Jacobian of the run-up's first-order system at constant speed, without
unbalance), and its eigenvalues ``lambda = sigma + i omega`` are the growth rates
[1/s] and whirl frequencies [rad/s] of small motions about it (Lund, "Self-excited,
stationary whirl orbits of a journal in a sleeve bearing", PhD thesis RPI 1966, and
Childs, *Turbomachinery Rotordynamics*, Wiley 1993, ch. 3: a journal bearing's
equilibrium loses stability where a complex pair crosses the imaginary axis; for the
floating ring bearing Tatara, Bull. JSME 13 (1970) 1087, and Schweizer, Arch. Appl.
Mech. 79 (2009) 1).

**Mode labels** from the eigenvector v (time dependence exp(i omega t), omega > 0).
Each film's complex offset amplitude (X, Y) (clearance units) is ``P v`` with P the
map from the state to the film kernel inputs (rotorjax.dynamics.film_bank). The forward
circular component of a complex amplitude (x, y) is (x + i y) / 2, the backward one
(x - i y) / 2. Film: inner if the summed |X|^2 + |Y|^2 of the inner films exceeds that
of the outer films. Shape: conical where the forward journal components of the two
bearings differ in phase by more than 90 degrees, cylindrical otherwise (one bearing:
cylindrical); the run-up classifier's rule (rotorjax.analysis.subsync). Direction:
forward where the forward components of the deciding films outweigh the backward
ones. Regimes as in a run-up: Sub 1 conical/inner, Sub 2 cylindrical/inner, Sub 3
conical/outer, 0 otherwise.

**Hopf points** (Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed.,
Springer 2010, Sec. 2.10 and 5.7): on a speed grid the oscillatory eigenvalues of
neighbouring speeds are matched (an assignment on the complex distance, scipy's
``linear_sum_assignment``), a pair whose growth rate changes sign is bracketed, and
:func:`stability_map` refines the speed where ``sigma(Omega) = 0`` by secant steps in
its compiled batch, the eigenvalue followed being the one nearest the bracket's linear
interpolation. :func:`hopf_speed` is the differentiable form: Newton's method
(optimistix) on ``sigma / Omega``, whose derivative goes through the eigenvalue (JAX's
``eig`` derivative) and the equilibrium (implicit function theorem), so that
optimistix's implicit adjoint gives ``dOmega_c/dp = -(dsigma/dp) / (dsigma/dOmega)``.
"""

import dataclasses
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Complex, Float

from rotorjax.analysis.regimes import REGIMES, Regime
from rotorjax.analysis.system_equilibrium import (
    SystemEquilibrium,
    autonomous_field,
    system_equilibrium,
)
from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.film_bank import KERNEL_INPUTS
from rotorjax.dynamics.system import RunUpSystem, build_system
from rotorjax.linalg.eigen import eig

_TWO_PI = 2.0 * np.pi
CONICAL_PHASE_DEG = 90.0
"""Journal phase difference above which a mode counts as conical (as in a run-up)."""
OTHER = "other"
"""The regime name of a mode that is none of Sub 1/2/3 (code 0)."""
REGIME_NAMES = {0: OTHER, **{r.code: r for r in REGIMES}}
"""Regime code -> name: ``"other"`` or the :class:`rotorjax.Regime` (equal to ``"sub1"``, ...)."""


class LinearStability(eqx.Module):
    """The linearisation of the machine about its static equilibrium at ``speed_hz``.

    ``eigenvalues`` [1/s] (all N of the first-order system, unsorted); per eigenvalue
    the labels of the module docstring: ``inner_fraction`` (inner-film share of the
    summed film motion, in [0, 1]), ``phase_deg`` (journal phase difference, 0 for one
    bearing), ``forward_fraction`` (forward share of the deciding films' motion),
    ``inner_amplitude`` (the eigenvector's largest inner-film forward amplitude over
    its largest film amplitude, for scaling a limit cycle's start).
    """

    speed_hz: Float[Array, "..."]
    eigenvalues: Complex[Array, "... N"]
    eigenvectors: Complex[Array, "... N N"]
    inner_fraction: Float[Array, "... N"]
    phase_deg: Float[Array, "... N"]
    forward_fraction: Float[Array, "... N"]
    equilibrium: SystemEquilibrium

    @property
    def growth_rate(self):
        """sigma [1/s]."""
        return jnp.real(self.eigenvalues)

    @property
    def frequency_hz(self):
        """omega / 2 pi [Hz] (>= 0 for the member of a pair that is labelled)."""
        return jnp.imag(self.eigenvalues) / _TWO_PI

    @property
    def regime(self):
        """Regime code per eigenvalue (1, 2, 3: Sub 1, 2, 3; 0 otherwise)."""
        inner = self.inner_fraction > 0.5
        conical = self.phase_deg > CONICAL_PHASE_DEG
        sub1, sub2, sub3 = (r.code for r in REGIMES)
        return jnp.where(inner, jnp.where(conical, sub1, sub2), jnp.where(conical, sub3, 0))


def film_amplitudes(system: RunUpSystem, v):
    """``(n_films, 2)`` complex film offset amplitudes (X, Y) [clearance] of a complex
    state vector ``v`` (films ordered inner, outer of bearing 0, then bearing 1, ...)."""
    Z = (system.kernel_input_map @ v).reshape(-1, KERNEL_INPUTS)
    return Z[:, :2]


def _labels(system: RunUpSystem, v):
    """(inner_fraction, phase_deg, forward_fraction) of one eigenvector ``v``."""
    offsets = film_amplitudes(system, v)
    forward = jnp.abs(offsets[:, 0] + 1j * offsets[:, 1]) ** 2
    backward = jnp.abs(offsets[:, 0] - 1j * offsets[:, 1]) ** 2
    energy = forward + backward
    inner_e, outer_e = energy[0::2].sum(), energy[1::2].sum()
    inner_fraction = inner_e / (inner_e + outer_e)
    deciding = jnp.where(inner_fraction > 0.5, 0, 1)
    fwd = jnp.where(deciding == 0, forward[0::2].sum(), forward[1::2].sum())
    bwd = jnp.where(deciding == 0, backward[0::2].sum(), backward[1::2].sum())
    nb = system.layout.n_bearings
    journal = (system.journal_map @ system.layout.split(v)["z_rotor"]).reshape(nb, 2)
    circular = journal[:, 0] + 1j * journal[:, 1]
    if nb >= 2:
        phase = jnp.degrees(jnp.abs(jnp.angle(circular[0] * jnp.conj(circular[-1]))))
    else:
        phase = jnp.zeros(())
    return inner_fraction, phase, fwd / (fwd + bwd)


def linearised(system: RunUpSystem, speed_hz):
    """``(equilibrium, J)``: the static equilibrium at ``speed_hz`` and the Jacobian there."""
    eq = system_equilibrium(system, speed_hz)
    omega = _TWO_PI * eq.speed_hz
    return eq, jax.jacfwd(lambda x: autonomous_field(system, x, omega))(eq.state)


def linear_stability(system: RunUpSystem, speed_hz) -> LinearStability:
    """Eigenvalues and labelled modes of ``system`` (rigid shells) linearised about its
    static equilibrium at constant ``speed_hz`` [Hz] > 0 (module docstring).

    jit, vmap (over the speed or float parameters) and differentiable in the
    eigenvalues (rotorjax.linalg.eigen.eig: forward and reverse mode, the eigenvectors
    too, which JAX's own ``eig`` refuses; the equilibrium by the implicit function
    theorem). Runs on the CPU (LAPACK ``geev``).
    """
    eq, J = linearised(system, speed_hz)
    values, vectors = eig(J)
    inner, phase, forward = jax.vmap(lambda v: _labels(system, v), in_axes=1)(vectors)
    return LinearStability(speed_hz=eq.speed_hz, eigenvalues=values, eigenvectors=vectors,
                           inner_fraction=inner, phase_deg=phase, forward_fraction=forward,
                           equilibrium=eq)


def _nearest(values, target):
    """The eigenvalue of ``values`` nearest ``target`` (complex)."""
    return values[jnp.argmin(jnp.abs(values - target))]


def hopf_speed(system: RunUpSystem, speed_guess_hz, eigenvalue_guess, eigenvalue_slope, *,
               rtol: float = 1e-9, atol: float = 1e-9, max_steps: int = 32):
    """The speed [Hz] near ``speed_guess_hz`` where the followed eigenvalue's growth rate
    vanishes (module docstring); the eigenvalue followed is the one nearest
    ``eigenvalue_guess + eigenvalue_slope * (speed - speed_guess_hz)`` [1/s, 1/(s Hz)].

    Newton's method (optimistix) on ``sigma / (2 pi speed)``; differentiable in the
    system's float parameters (implicit function theorem), jit and vmap. Returns
    ``(speed_hz, converged)``: the growth rate's rounding error scales with the largest
    Jacobian entry, so a very stiff film may keep Newton from meeting ``atol``; the
    caller then keeps its bracket's estimate.
    """
    speed_guess_hz = jnp.asarray(speed_guess_hz, dtype=float)

    def residual(speed, args):
        target = eigenvalue_guess + eigenvalue_slope * (speed - speed_guess_hz)
        lam = _nearest(jnp.linalg.eigvals(linearised(system, speed)[1]), target)
        return jnp.real(lam) / (_TWO_PI * speed)

    solver = optx.Newton(rtol=rtol, atol=atol)
    solution = optx.root_find(residual, solver, speed_guess_hz, max_steps=max_steps,
                              throw=False)
    return solution.value, solution.result == optx.RESULTS.successful


@dataclasses.dataclass(frozen=True)
class HopfPoint:
    """One crossing of the imaginary axis by a complex pair at ``speed_hz``.

    ``frequency_hz`` (the whirl there), ``whirl_ratio`` (frequency / speed),
    ``regime`` (a :class:`rotorjax.Regime`, equal to "sub1", "sub2" or "sub3", or
    "other"), ``forward`` (whirl direction),
    ``destabilising`` (the pair enters the right half plane with rising speed),
    ``inner_fraction``, ``phase_deg``: the labels of the module docstring.
    """

    speed_hz: float
    frequency_hz: float
    regime: Regime | str
    forward: bool
    destabilising: bool
    inner_fraction: float
    phase_deg: float

    @property
    def whirl_ratio(self) -> float:
        return self.frequency_hz / self.speed_hz


@dataclasses.dataclass(frozen=True)
class StabilityMap:
    """Eigenvalues over a speed grid and the Hopf points found on it.

    ``speeds_hz`` (n,), ``eigenvalues`` (n, N) [1/s] with their labels (arrays as in
    :class:`LinearStability`), ``ring_speed_ratio`` (n, n_bearings), ``hopf_points``
    (by speed), ``wall_time_s`` (compilation included).
    """

    speeds_hz: np.ndarray
    eigenvalues: np.ndarray
    inner_fraction: np.ndarray
    phase_deg: np.ndarray
    forward_fraction: np.ndarray
    ring_speed_ratio: np.ndarray
    eccentricity_inner: np.ndarray
    eccentricity_outer: np.ndarray
    hopf_points: tuple
    wall_time_s: float

    @property
    def regime(self) -> np.ndarray:
        inner = self.inner_fraction > 0.5
        conical = self.phase_deg > CONICAL_PHASE_DEG
        sub1, sub2, sub3 = (r.code for r in REGIMES)
        return np.where(inner, np.where(conical, sub1, sub2), np.where(conical, sub3, 0))

    def unstable(self, regime: Regime | str | None = None) -> np.ndarray:
        """(n,) bool: an oscillatory forward mode (of ``regime``, if given: a Regime,
        either spelling of its name, or ``"other"``) grows."""
        lam = self.eigenvalues
        mask = (lam.real > 0) & (lam.imag > 0) & (self.forward_fraction > 0.5)
        if regime is not None:
            code = 0 if regime == OTHER else Regime.parse(regime).code
            mask &= self.regime == code
        return mask.any(axis=1)

    def table(self) -> str:
        """A Markdown table of the Hopf points."""
        lines = ["| speed | whirl | ratio | regime | direction | stability change |",
                 "| --- | --- | --- | --- | --- | --- |"]
        for h in self.hopf_points:
            lines.append(f"| {h.speed_hz:.2f} Hz | {h.frequency_hz:.2f} Hz | "
                         f"{h.whirl_ratio:.3f} | {h.regime} | "
                         f"{'forward' if h.forward else 'backward'} | "
                         f"{'loses' if h.destabilising else 'regains'} |")
        return "\n".join(lines)


_linear_stability_batch = eqx.filter_jit(jax.vmap(linear_stability, in_axes=(None, 0)))


def _oscillatory(lam):
    return (lam.imag > 1e-6 * np.abs(lam)) & (lam.imag > 0)


def _crossings(speeds, eigenvalues):
    """(k, i, j): eigenvalue i at speed k and its match j at speed k + 1, whose growth
    rates differ in sign (oscillatory eigenvalues, matched by assignment)."""
    from scipy.optimize import linear_sum_assignment

    found = []
    for k in range(len(speeds) - 1):
        a_idx = np.flatnonzero(_oscillatory(eigenvalues[k]))
        b_idx = np.flatnonzero(_oscillatory(eigenvalues[k + 1]))
        a, b = eigenvalues[k, a_idx], eigenvalues[k + 1, b_idx]
        cost = np.abs(a[:, None] - b[None, :])
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows, cols):
            if np.sign(a[r].real) != np.sign(b[c].real):
                found.append((k, a_idx[r], b_idx[c]))
    return found


def _followed(batch_values, targets):
    """Per row, the eigenvalue nearest its target."""
    k = np.argmin(np.abs(batch_values - targets[:, None]), axis=1)
    return batch_values[np.arange(len(targets)), k], k


def stability_map(model, speeds_hz=None, *, speed_range_hz=(5.0, 3500.0), n_speeds: int = 96,
                  refine_steps: int = 8) -> StabilityMap:
    """The linear stability map of ``model`` (a Turbocharger, built with rigid shells, or a
    RunUpSystem) over ``speeds_hz`` (default: ``n_speeds`` geometrically spaced speeds
    over ``speed_range_hz``) and its Hopf points.

    Each bracketed crossing is refined by ``refine_steps`` secant steps on the followed
    eigenvalue's growth rate (all crossings at once, in the compiled batch of the grid,
    padded to its size: no further compilation); the speeds agree with
    :func:`hopf_speed`'s Newton solve, which is the differentiable form. Not jit-able
    itself (a search over compiled solves); the result is plain numpy.
    """
    start = time.perf_counter()
    system = model if isinstance(model, RunUpSystem) else build_system(model, Coupling.RIGID)
    if speeds_hz is None:
        low, high = (float(s) for s in speed_range_hz)
        if not 0 < low < high:
            raise ValueError(f"speed_range_hz: need 0 < low < high, got {speed_range_hz}")
        speeds_hz = np.geomspace(low, high, n_speeds)
    speeds = np.asarray(speeds_hz, dtype=float)
    if speeds.ndim != 1 or speeds.size < 2 or np.any(speeds <= 0) or np.any(np.diff(speeds) <= 0):
        raise ValueError("speeds_hz: need at least two increasing speeds > 0")
    batch = _linear_stability_batch(system, jnp.asarray(speeds))
    lam = np.asarray(batch.eigenvalues)
    crossings = _crossings(speeds, lam)[: len(speeds)]

    def evaluate(at_speeds):
        padded = np.concatenate([at_speeds, np.full(len(speeds) - len(at_speeds), speeds[0])])
        return _linear_stability_batch(system, jnp.asarray(padded))

    points = []
    if crossings:
        k, i, j = (np.array(c) for c in zip(*crossings))
        s0, s1, l0, l1 = speeds[k], speeds[k + 1], lam[k, i], lam[k + 1, j]
        slope = (l1 - l0) / (s1 - s0)
        # secant iteration on sigma(speed) from the bracket's ends
        a, fa, b, fb = s0, l0.real, s1, l1.real
        for _ in range(refine_steps):
            c = b - fb * (b - a) / np.where(fb != fa, fb - fa, 1.0)
            c = np.clip(c, s0 - 0.5 * (s1 - s0), s1 + 0.5 * (s1 - s0))
            values, _ = _followed(np.asarray(evaluate(c).eigenvalues)[: len(c)],
                                  l0 + slope * (c - s0))
            a, fa, b, fb = b, fb, c, values.real
        at = evaluate(b)
        values, m = _followed(np.asarray(at.eigenvalues)[: len(b)], l0 + slope * (b - s0))
        rows = np.arange(len(b))
        regime = np.asarray(at.regime)[rows, m]
        forward = np.asarray(at.forward_fraction)[rows, m]
        inner = np.asarray(at.inner_fraction)[rows, m]
        phase = np.asarray(at.phase_deg)[rows, m]
        for n in rows:
            points.append(HopfPoint(
                speed_hz=float(b[n]), frequency_hz=float(values[n].imag / _TWO_PI),
                regime=REGIME_NAMES[int(regime[n])], forward=bool(forward[n] > 0.5),
                destabilising=bool(l1[n].real > l0[n].real),
                inner_fraction=float(inner[n]), phase_deg=float(phase[n])))
    points.sort(key=lambda h: h.speed_hz)
    eq = batch.equilibrium
    return StabilityMap(
        speeds_hz=speeds, eigenvalues=lam, inner_fraction=np.asarray(batch.inner_fraction),
        phase_deg=np.asarray(batch.phase_deg), forward_fraction=np.asarray(batch.forward_fraction),
        ring_speed_ratio=np.asarray(eq.ring_speed_ratio),
        eccentricity_inner=np.asarray(eq.eccentricity_inner),
        eccentricity_outer=np.asarray(eq.eccentricity_outer),
        hopf_points=tuple(points), wall_time_s=time.perf_counter() - start)
