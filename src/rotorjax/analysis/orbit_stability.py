"""Floquet stability of the synchronous (unbalance) orbit: the tolerance-free onset.

At a constant rotor speed Omega the run-up ODE ``x' = f(t, x)`` of
:class:`rotorjax.dynamics.system.RunUpSystem` is T-periodic, T = 2 pi / Omega: time
enters only through the unbalance force, ``U Omega^2 (cos, sin)(Omega t)``, and the
rotor angle is not a state (the ring spins are states, their angles are not). The
system is therefore non-autonomous with no continuous symmetry, and a periodic orbit
has no trivial (neutral) Floquet multiplier; the one exception, a semi-floating ring
whose spin is locked (``dw_R/dt = 0`` identically, multiplier exactly 1), is removed
from the state on which the orbit is solved (:func:`free_state_mask`).

Shooting (Nayfeh & Balachandran, *Applied Nonlinear Dynamics*, Wiley 1995, Sec. 7.1
and 7.2; Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed., Springer
2010, Sec. 7.3): with Phi_T the flow map over one period, the orbit's state at the
unbalance angle 0 is the root of ``G(y) = Phi_T(y) - y``. Newton's method needs
``G'(y) = M - I`` with ``M = dPhi_T/dy`` the monodromy matrix; ``M`` is the solution
at T of the variational equation ``X' = f_x(t, x(t)) X``, ``X(0) = I``, and here it is
the forward-mode derivative (``jax.jacfwd``) of the discrete flow of the Rodas5P solve
(:mod:`rotorjax.dynamics.rosenbrock`; diffrax's step-size controller stops the gradient
through the step sizes, so ``M`` is the exact Jacobian of the computed map). Newton:

    y_{k+1} = y_k - (M(y_k) - I)^{-1} (Phi_T(y_k) - y_k).

Floquet theory (Nayfeh & Balachandran Sec. 7.1.2): a perturbation of the orbit grows
by the monodromy's eigenvalues mu (the Floquet multipliers) per period; the orbit is
asymptotically stable when ``max |mu| < 1`` and loses stability where a multiplier
leaves the unit circle: a complex pair (secondary Hopf / Neimark-Sacker: a whirl at a
frequency incommensurate with Omega sets in; the oil whirl of a floating ring bearing),
mu = -1 (period doubling) or mu = +1 (fold). The Floquet exponent
``lambda = log(mu) / T`` is the growth rate [1/s] and the whirl angular frequency.

**Aliasing.** ``mu = exp(lambda T)`` fixes Im(lambda) only modulo ``2 pi / T = Omega``:
``arg(mu) / (2 pi T)`` is the whirl frequency modulo the rotor speed (in Hz), and e.g.
0.45x and 0.55x give conjugate multipliers. It is resolved from the eigenvector: by
Floquet's theorem the perturbation along the eigenvector v is
``delta(t) = Phi(t) v = p(t) exp(lambda_0 t)`` with p T-periodic, lambda_0 the
principal logarithm. The Fourier series ``p(t) = sum_k P_k exp(i k Omega t)`` shows
which of the representatives ``lambda_0 + i k Omega`` carries the motion; the whirl
frequency is ``|Im(lambda_0) + k* Omega| / 2 pi`` with k* the harmonic of largest
energy in the position states (the dominant-harmonic rule of Lazarus & Thomas, "A
harmonic-based method for computing the stability of periodic solutions of dynamical
systems", C. R. Mecanique 338, 510 (2010), applied to sampled time histories).
``Phi(t)`` at ``n_samples`` equispaced times comes with the monodromy from the same
forward-mode pass. For a time-invariant system (a balanced rotor: the orbit is the
static equilibrium) the multipliers are ``exp(lambda T)`` of the Jacobian's eigenvalues
and the rule returns their imaginary parts exactly (tests/test_orbit_stability.py).

**Threshold.** :func:`synchronous_stability_threshold` follows the orbit over a
geometric grid of speeds (natural-parameter continuation: each speed's orbit starts
Newton at the previous one; Seydel Sec. 4.1), brackets the first crossing of
``max |mu| = 1`` and refines it by Brent's method on ``log max |mu|``, which is smooth
in the speed where one multiplier pair dominates.

Differentiation: :func:`synchronous_orbit` is jit-able (one compiled solve per system
structure and settings; the speed is traced) and forward-mode differentiable with
respect to float parameters of the system and to the speed: the Newton iterations run
without gradient, and one final Newton step at the converged point carries the
implicit-function-theorem derivative ``dy*/dp = -(M - I)^{-1} dPhi_T/dp`` (exact at
convergence); the monodromy is then taken at that point. Reverse mode is not
available (the diffrax solve runs in forward mode).
"""

import dataclasses
import time

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Bool, Complex, Float, Int

from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.rosenbrock import Rodas5P
from rotorjax.dynamics.speed import ConstantSpeed
from rotorjax.dynamics.system import OMEGA_REF, RunUpSystem, build_system

_TWO_PI = 2.0 * np.pi


class OrbitSettings(eqx.Module):
    """Numerical settings of the shooting method (all static: changing one recompiles).

    ``rtol``/``atol``: Rodas5P tolerances on the scaled state (order one, see
    rotorjax.dynamics.state), far below the run-up's so that the multipliers do not
    depend on them. ``min_steps_per_period`` bounds the step (dtmax = T / it) so that
    the variational solution, which the step-size controller does not see, stays
    resolved.
    ``n_samples``: samples of Phi(t) per period for the aliasing rule (even).
    ``newton_tol``: converged when the Newton correction's largest component (scaled
    state) is below it. ``settle_periods``: periods integrated from the initial guess
    before the first Newton step when no orbit guess is given.
    """

    rtol: float = eqx.field(static=True, default=1e-8)
    atol: float = eqx.field(static=True, default=1e-10)
    min_steps_per_period: int = eqx.field(static=True, default=32)
    max_steps: int = eqx.field(static=True, default=200_000)
    n_samples: int = eqx.field(static=True, default=32)
    newton_tol: float = eqx.field(static=True, default=1e-9)
    max_newton_steps: int = eqx.field(static=True, default=20)
    settle_periods: int = eqx.field(static=True, default=20)

    def __check_init__(self):
        if self.rtol <= 0 or self.atol <= 0 or self.newton_tol <= 0:
            raise ValueError("OrbitSettings: rtol, atol and newton_tol must be positive")
        if self.n_samples < 4 or self.n_samples % 2:
            raise ValueError(f"OrbitSettings.n_samples must be even and >= 4, got {self.n_samples}")
        if self.min_steps_per_period < 1 or self.max_newton_steps < 1:
            raise ValueError("OrbitSettings: min_steps_per_period, max_newton_steps must be >= 1")


# -- generic T-periodic shooting ---------------------------------------------------


def _flow_samples(vector_field, args, y0, period, settings: OrbitSettings):
    """States at t_j = j T / N, j = 1..N (the last is Phi_T(y0)), shape (N, n)."""
    n = settings.n_samples
    ts = period * jnp.arange(1, n + 1) / n
    controller = dfx.PIDController(rtol=settings.rtol, atol=settings.atol,
                                   dtmax=period / settings.min_steps_per_period)
    sol = dfx.diffeqsolve(
        dfx.ODETerm(vector_field), Rodas5P(), 0.0, period, period / settings.min_steps_per_period,
        y0, args=args, saveat=dfx.SaveAt(ts=ts), stepsize_controller=controller,
        max_steps=settings.max_steps, adjoint=dfx.ForwardMode(), throw=True,
    )
    return sol.ys


def _flow_end(vector_field, args, y0, t1, settings: OrbitSettings, dtmax):
    controller = dfx.PIDController(rtol=settings.rtol, atol=settings.atol, dtmax=dtmax)
    sol = dfx.diffeqsolve(
        dfx.ODETerm(vector_field), Rodas5P(), 0.0, t1, dtmax, y0, args=args,
        saveat=dfx.SaveAt(t1=True), stepsize_controller=controller,
        max_steps=settings.max_steps, adjoint=dfx.ForwardMode(), throw=True,
    )
    return sol.ys[0]


class ShootingSolution(eqx.Module):
    """A T-periodic orbit of ``y' = f(t, y)`` and its Floquet data.

    ``y0``: the orbit's state at t = 0 (and T); ``samples``: states at t_j = j T / N,
    j = 1..N; ``sample_jacobians``: Phi(t_j) = dy(t_j)/dy0 over the free states (the
    last is the monodromy matrix); ``free``: the states solved for (the others are
    held); ``newton_steps``: iterations (each one period); ``monodromy_evaluations``:
    how many of them took the monodromy (the rest reused it); ``correction``: the last
    Newton correction (inf norm); ``converged``.
    """

    y0: Float[Array, " n"]
    period: Float[Array, ""]
    samples: Float[Array, "N n"]
    sample_jacobians: Float[Array, "N m m"]
    free: tuple = eqx.field(static=True)
    newton_steps: Int[Array, ""]
    monodromy_evaluations: Int[Array, ""]
    correction: Float[Array, ""]
    converged: Bool[Array, ""]

    @property
    def monodromy(self) -> Float[Array, "m m"]:
        return self.sample_jacobians[-1]


_SLOW_CONTRACTION = 0.2
"""Modified Newton: take a fresh monodromy when a step shrinks the correction by less."""


def shoot(vector_field, y_guess, period, args=None, *, free=None, monodromy_guess=None,
          settle_periods=0, settings: OrbitSettings | None = None) -> ShootingSolution:
    """The T-periodic orbit of ``vector_field(t, y, args)`` by Newton shooting.

    Modified Newton (Seydel Sec. 7.3; Deuflhard, *Newton Methods for Nonlinear
    Problems*, Springer 2004, Sec. 2.1.4): a step ``y -= (A - I)^{-1} (Phi_T(y) - y)``
    reuses the matrix A, a monodromy taken at an earlier iterate (or ``monodromy_guess``,
    e.g. the orbit's at a nearby speed), until a step contracts by less than
    ``_SLOW_CONTRACTION``; then the monodromy is taken afresh at the current iterate. The
    iteration ends with a step whose matrix is the monodromy at that iterate and whose
    correction is below ``settings.newton_tol``, so the returned Floquet data belong to
    the orbit to that accuracy. One compiled copy of each solve (period map, and period
    map with its forward-mode Jacobian) serves every iteration; a ``monodromy_guess``
    with a NaN means none (so that guessed and unguessed calls share one compilation).

    ``free``: boolean mask of the states solved for (default all); the others keep their
    ``y_guess`` values (they must be invariant, e.g. a locked spin). ``settle_periods``
    (may be traced): periods integrated from ``y_guess`` before Newton. jit-able;
    forward-mode differentiable in ``args`` and ``period`` (module docstring).
    """
    settings = OrbitSettings() if settings is None else settings
    y_guess = jnp.asarray(y_guess, dtype=float)
    n = y_guess.shape[0]
    free = np.ones(n, dtype=bool) if free is None else np.asarray(free, dtype=bool)
    index = np.flatnonzero(free)
    m = index.size
    period = jnp.asarray(period, dtype=float)
    y_fixed = jax.lax.stop_gradient(y_guess)
    args_ng, period_ng = jax.lax.stop_gradient((args, period))

    def samples_of(u, args, period):
        ys = _flow_samples(vector_field, args, y_fixed.at[index].set(u), period, settings)
        return ys[:, index], ys

    jacobian_and_samples = jax.jacfwd(samples_of, has_aux=True)

    def with_jacobian(u):
        jacobians, ys = jacobian_and_samples(u, args_ng, period_ng)
        return ys, jacobians

    def without_jacobian(u):
        ys = samples_of(u, args_ng, period_ng)[1]
        return ys, jnp.full((settings.n_samples, m, m), jnp.nan)

    # settle: whole periods from the guess (no Jacobian)
    dtmax = period_ng / settings.min_steps_per_period
    u0 = jax.lax.fori_loop(
        0, settle_periods,
        lambda _, u: _flow_end(vector_field, args_ng, y_fixed.at[index].set(u), period_ng,
                               settings, dtmax)[index],
        y_fixed[index])

    if monodromy_guess is None:
        monodromy_guess = jnp.full((m, m), jnp.nan)
    matrix0 = jax.lax.stop_gradient(jnp.asarray(monodromy_guess, dtype=float))
    have_guess = jnp.all(jnp.isfinite(matrix0))
    nan_jac = jnp.full((settings.n_samples, m, m), jnp.nan)
    # carry: u, A, correction, fresh (A taken at u this step), k, evaluations, ys, jacobians
    carry = (u0, matrix0, jnp.asarray(jnp.inf), jnp.asarray(False), jnp.asarray(0),
             jnp.asarray(0), jnp.zeros((settings.n_samples, n)), nan_jac,
             ~have_guess)

    def iterate(carry):
        u, matrix, correction, _, k, evaluations, _, _, refresh = carry
        ys, jacobians = jax.lax.cond(refresh, with_jacobian, without_jacobian, u)
        matrix = jnp.where(refresh, jacobians[-1], matrix)
        step = jnp.linalg.solve(matrix - jnp.eye(m), ys[-1, index] - u)
        new = jnp.max(jnp.abs(step))
        converged = new <= settings.newton_tol
        # a fresh matrix next when converging slowly, or to end on one at the orbit
        refresh_next = (~refresh) & (converged | (new > _SLOW_CONTRACTION * correction)
                                     | jnp.isnan(new))
        return (u - step, matrix, new, refresh, k + 1, evaluations + refresh, ys, jacobians,
                refresh_next)

    def not_done(carry):
        _, _, correction, fresh, k, _, _, _, _ = carry
        finished = fresh & (correction <= settings.newton_tol)
        return ~finished & (k < settings.max_newton_steps) & ~jnp.isnan(correction)

    u, matrix, correction, fresh, k, evaluations, ys, jacobians, _ = jax.lax.while_loop(
        not_done, iterate, carry)
    converged = fresh & (correction <= settings.newton_tol)
    u = jax.lax.stop_gradient(u)
    # One more Newton step, with the converged monodromy, that carries the implicit-
    # function derivative -(M - I)^{-1} dPhi_T/dp (its value is below newton_tol).
    y_end = _flow_end(vector_field, args, y_fixed.at[index].set(u), period, settings,
                      period / settings.min_steps_per_period)
    u_star = u - jnp.linalg.solve(jax.lax.stop_gradient(matrix) - jnp.eye(m), y_end[index] - u)
    return ShootingSolution(
        y0=y_fixed.at[index].set(u_star), period=period, samples=ys,
        sample_jacobians=jacobians, free=tuple(bool(f) for f in free), newton_steps=k,
        monodromy_evaluations=evaluations, correction=correction, converged=converged,
    )


def floquet_analysis(solution: ShootingSolution, position: np.ndarray | None = None):
    """Multipliers, exponents and alias-resolved whirl frequencies of a shooting solution.

    Returns ``(mu, lambda_, freq_hz, coefficients)`` sorted by decreasing |mu|:
    ``lambda_ = log(mu) / T`` (principal branch), ``freq_hz >= 0`` the resolved whirl
    frequency of each multiplier (module docstring) and ``coefficients[:, k]`` the
    complex amplitude over the free states of multiplier k's motion at that frequency
    (``delta(t) ~ Re(c exp(i 2 pi f t))``, its dominant harmonic). ``position``: mask
    over the free states whose energy picks the harmonic (default all).
    """
    mu, vectors = jnp.linalg.eig(solution.monodromy)
    order = jnp.argsort(-jnp.abs(mu))
    mu, vectors = mu[order], vectors[:, order]
    period = solution.period
    lam = jnp.log(mu) / period
    n = solution.sample_jacobians.shape[0]
    t = period * jnp.arange(1, n + 1) / n
    # periodic part p(t_j) = Phi(t_j) v exp(-lambda_0 t_j), shape (N, states, modes)
    p = jnp.einsum("jab,bk->jak", solution.sample_jacobians.astype(complex), vectors)
    p = p * jnp.exp(-lam[None, None, :] * t[:, None, None])
    # its Fourier coefficients P_q, q = -N/2 + 1 .. N/2 - 1 (exact for |q| < N/2)
    qs = jnp.arange(-(n // 2) + 1, n // 2)
    omega = _TWO_PI / period
    basis = jnp.exp(-1j * omega * qs[:, None] * t[None, :]) / n
    P = jnp.einsum("qj,jak->qak", basis, p)
    weight = P if position is None else P[:, np.asarray(position, dtype=bool), :]
    energy = jnp.sum(jnp.abs(weight) ** 2, axis=1)  # (harmonics, modes)
    best = jnp.argmax(energy, axis=0)
    angular = lam.imag + qs[best] * omega
    dominant = jnp.take_along_axis(P, best[None, None, :], axis=0)[0]
    coefficients = jnp.where(angular[None, :] >= 0, dominant, jnp.conj(dominant))
    return mu, lam, jnp.abs(angular) / _TWO_PI, coefficients


# -- the run-up system at constant speed --------------------------------------------


def _system_field(t, y, args):
    system, profile = args
    return system.vector_field(t, y, profile)


def free_state_mask(system: RunUpSystem) -> np.ndarray:
    """States of the orbit problem: all but the spins of semi-floating (locked) rings."""
    mask = np.ones(system.layout.size, dtype=bool)
    spins = system.layout.slices()["w_ring"]
    locked = np.array([bearing.semi_floating for bearing in system.bearings], dtype=bool)
    mask[np.arange(spins.start, spins.stop)[locked]] = False
    return mask


def _position_mask(system: RunUpSystem, free: np.ndarray) -> np.ndarray:
    """Over the free states: the position blocks (rotor, rings, housing)."""
    mask = np.zeros(system.layout.size, dtype=bool)
    for name in ("z_rotor", "z_ring", "z_housing"):
        mask[system.layout.slices()[name]] = True
    return mask[free]


def _start_state(system: RunUpSystem, speed_hz):
    """Everything centred, each free ring spinning at its centred-film speed ratio."""
    y = system.initial_state()
    omega = _TWO_PI * jnp.asarray(speed_hz, dtype=float)
    ratios = jnp.stack([jnp.where(b.semi_floating, 0.0, b.centred_ring_speed_ratio)
                        for b in system.bearings])
    return y.at[system.layout.slices()["w_ring"]].set(ratios * omega / OMEGA_REF)


class OrbitStability(eqx.Module):
    """The synchronous orbit at one constant speed and its Floquet multipliers.

    Multiplier-indexed arrays are sorted by decreasing |mu|; index 0 is critical.
    ``frequencies_hz``: alias-resolved whirl frequency of each multiplier (module
    docstring); ``exponents``: principal ``log(mu) / T`` [1/s] (real part = growth
    rate); ``forward``: whether each multiplier's motion whirls forward at the journals
    (|x + i y| of its dominant harmonic beats |x - i y|); ``y0``: orbit state at
    rotor angle 0 (scaled, see rotorjax.dynamics.state); ``orbit``: states at j T / N.
    """

    speed_hz: Float[Array, ""]
    y0: Float[Array, " n"]
    orbit: Float[Array, "N n"]
    monodromy: Float[Array, "m m"]
    multipliers: Complex[Array, " m"]
    exponents: Complex[Array, " m"]
    frequencies_hz: Float[Array, " m"]
    forward: Bool[Array, " m"]
    newton_steps: Int[Array, ""]
    monodromy_evaluations: Int[Array, ""]
    correction: Float[Array, ""]
    converged: Bool[Array, ""]

    @property
    def period(self):
        return 1.0 / self.speed_hz

    @property
    def spectral_radius(self) -> Float[Array, ""]:
        """max |mu|: < 1 stable."""
        return jnp.abs(self.multipliers[0])

    @property
    def stable(self) -> Bool[Array, ""]:
        return self.spectral_radius < 1.0

    @property
    def critical_frequency_hz(self) -> Float[Array, ""]:
        """Whirl frequency of the critical multiplier [Hz]."""
        return self.frequencies_hz[0]

    @property
    def growth_rate(self) -> Float[Array, ""]:
        """Real part of the critical Floquet exponent [1/s]."""
        return self.exponents[0].real


@eqx.filter_jit
def _synchronous_orbit(system, speed_hz, y_guess, monodromy_guess, settle_periods, settings):
    profile = ConstantSpeed(speed_hz)
    free = free_state_mask(system)
    solution = shoot(_system_field, y_guess, 1.0 / speed_hz, (system, profile), free=free,
                     monodromy_guess=monodromy_guess, settle_periods=settle_periods,
                     settings=settings)
    mu, lam, freq_hz, coefficients = floquet_analysis(solution, _position_mask(system, free))
    # whirl direction at the journals: the dominant harmonic's (x, y) at each journal
    rows = np.flatnonzero(free)
    z = system.layout.slices()["z_rotor"]
    local = np.searchsorted(rows, np.arange(z.start, z.stop))
    journal = system.journal_map @ coefficients[local, :]
    jx, jy = journal[0::2], journal[1::2]
    forward = jnp.sum(jnp.abs(jx + 1j * jy) ** 2, axis=0) > jnp.sum(jnp.abs(jx - 1j * jy) ** 2,
                                                                    axis=0)
    return OrbitStability(
        speed_hz=speed_hz, y0=solution.y0, orbit=solution.samples,
        monodromy=solution.monodromy, multipliers=mu, exponents=lam, frequencies_hz=freq_hz,
        forward=forward, newton_steps=solution.newton_steps,
        monodromy_evaluations=solution.monodromy_evaluations, correction=solution.correction,
        converged=solution.converged,
    )


def synchronous_orbit(system: RunUpSystem, speed_hz, y_guess=None, monodromy_guess=None,
                      settings: OrbitSettings | None = None) -> OrbitStability:
    """The synchronous orbit of ``system`` at constant ``speed_hz`` and its stability.

    ``y_guess``: a state near the orbit at rotor angle 0 (e.g. the orbit at a nearby
    speed, with its ``monodromy`` as ``monodromy_guess``); without one, Newton starts
    after ``settings.settle_periods`` periods from the centred state with each ring at
    its centred speed ratio. jit-able (the speed is traced: one compilation serves
    every speed) and forward-mode differentiable in the system's float parameters and
    the speed for the orbit ``y0`` (module docstring). Check ``converged``.
    """
    settings = OrbitSettings() if settings is None else settings
    speed_hz = jnp.asarray(speed_hz, dtype=float)
    m = int(free_state_mask(system).sum())
    settle_periods = 0 if y_guess is not None else settings.settle_periods
    y_guess = _start_state(system, speed_hz) if y_guess is None else y_guess
    monodromy_guess = jnp.full((m, m), jnp.nan) if monodromy_guess is None else monodromy_guess
    return _synchronous_orbit(system, speed_hz, jnp.asarray(y_guess, dtype=float),
                              jnp.asarray(monodromy_guess, dtype=float),
                              jnp.asarray(settle_periods), settings)


# -- the threshold ------------------------------------------------------------------


def _as_system(model, coupling: Coupling | str) -> RunUpSystem:
    return model if isinstance(model, RunUpSystem) else build_system(model, coupling)


def _bifurcation(mu: complex) -> str:
    """How a multiplier leaves the unit circle (Nayfeh & Balachandran Sec. 7.1.2)."""
    if abs(mu.imag) > 1e-6 * abs(mu):
        return "Neimark-Sacker (secondary Hopf): a whirl incommensurate with the rotor speed"
    return "period doubling" if mu.real < 0 else "fold (cyclic)"


@dataclasses.dataclass(frozen=True)
class StabilityThreshold:
    """Lowest speed of a range where the synchronous orbit loses stability.

    ``speed_hz``: the threshold (None when the orbit is stable over the whole range,
    or already unstable at its lowest speed: see ``status``); ``whirl_frequency_hz``,
    ``forward``, ``multiplier``, ``bifurcation``: of the critical multiplier there;
    ``grid_*``: the bracketing grid up to the crossing (speeds, max |mu|, critical
    frequency); ``evaluations``: speeds at which the orbit was solved (grid and
    refinement, in order), with ``spectral_radii`` and the ``orbits``; ``orbit``: the
    OrbitStability at the threshold; ``rtol``/``atol``: of the shooting solves (the
    threshold does not depend on them to the reported digits); ``wall_time_s``
    (compilation included).
    """

    status: str
    speed_hz: float | None
    whirl_frequency_hz: float | None
    forward: bool | None
    multiplier: complex | None
    bifurcation: str | None
    grid_speeds_hz: np.ndarray
    grid_spectral_radius: np.ndarray
    grid_frequency_hz: np.ndarray
    evaluations: np.ndarray
    spectral_radii: np.ndarray
    orbits: tuple
    orbit: OrbitStability | None
    rtol: float
    atol: float
    wall_time_s: float

    @property
    def whirl_ratio(self) -> float | None:
        """Whirl frequency over rotor speed at the threshold."""
        return None if self.speed_hz is None else self.whirl_frequency_hz / self.speed_hz

    def as_dict(self) -> dict:
        """JSON-able summary (Hz, dimensionless, s)."""
        mu = self.multiplier
        return {
            "status": self.status,
            "speed_hz": self.speed_hz,
            "whirl_frequency_hz": self.whirl_frequency_hz,
            "whirl_ratio": self.whirl_ratio,
            "forward_whirl": self.forward,
            "multiplier_abs": None if mu is None else abs(mu),
            "multiplier_arg_rad": None if mu is None else float(np.angle(mu)),
            "bifurcation": self.bifurcation,
            "method": "Floquet multipliers of the synchronous orbit at constant speed "
                      "(shooting, Rodas5P + forward-mode monodromy)",
            "rtol": self.rtol,
            "atol": self.atol,
            "wall_time_s": self.wall_time_s,
        }


def synchronous_stability_threshold(
    model,
    speed_range_hz: tuple[float, float],
    *,
    n_grid: int = 8,
    xtol_hz: float = 0.1,
    coupling: Coupling | str = Coupling.RIGID,
    settings: OrbitSettings | None = None,
) -> StabilityThreshold:
    """The lowest speed in ``speed_range_hz`` where max |mu| of the synchronous orbit
    crosses 1 (module docstring).

    ``model``: a Turbocharger (built with ``coupling``) or a RunUpSystem. The orbit is
    continued upward over ``n_grid`` geometrically spaced speeds until max |mu| >= 1
    (the grid beyond the crossing is not computed), then Brent's method on log max |mu|
    refines the bracket to ``xtol_hz``. Every orbit starts Newton at the nearest orbit
    already found (its state and monodromy), the first one after settling. Not jit-able
    (a search over compiled orbit solves); the result is plain numpy.
    """
    from scipy.optimize import brentq

    settings = OrbitSettings() if settings is None else settings
    low, high = (float(s) for s in speed_range_hz)
    if not 0 < low < high:
        raise ValueError(f"speed_range_hz: need 0 < low < high, got {speed_range_hz}")
    if n_grid < 2:
        raise ValueError(f"n_grid must be >= 2, got {n_grid}")
    start = time.perf_counter()
    system = _as_system(model, coupling)
    solved: list[OrbitStability] = []

    def orbit_at(speed_hz):
        for orbit in solved:
            if float(orbit.speed_hz) == speed_hz:
                return orbit
        nearest = min(solved, key=lambda o: abs(float(o.speed_hz) - speed_hz), default=None)
        guess = {} if nearest is None else {"y_guess": nearest.y0,
                                            "monodromy_guess": nearest.monodromy}
        orbit = synchronous_orbit(system, speed_hz, settings=settings, **guess)
        if not bool(orbit.converged) and nearest is not None:  # retry from a settled state
            orbit = synchronous_orbit(system, speed_hz, settings=settings)
        if not bool(orbit.converged):
            raise RuntimeError(
                f"synchronous_stability_threshold: no periodic orbit found at {speed_hz:.3f} "
                f"Hz (last Newton correction {float(orbit.correction):.2e})")
        solved.append(orbit)
        return orbit

    grid = np.geomspace(low, high, n_grid)
    radii, freqs = [], []
    crossing = None
    for i, speed in enumerate(grid):
        orbit = orbit_at(float(speed))
        radii.append(float(orbit.spectral_radius))
        freqs.append(float(orbit.critical_frequency_hz))
        if radii[-1] >= 1.0:
            crossing = i
            break
    n = len(radii)

    def result(status, orbit=None, speed=None):
        mu = None if orbit is None else complex(orbit.multipliers[0])
        return StabilityThreshold(
            status=status, speed_hz=speed,
            whirl_frequency_hz=None if orbit is None else float(orbit.critical_frequency_hz),
            forward=None if orbit is None else bool(orbit.forward[0]),
            multiplier=mu, bifurcation=None if mu is None else _bifurcation(mu),
            grid_speeds_hz=grid[:n], grid_spectral_radius=np.array(radii),
            grid_frequency_hz=np.array(freqs),
            evaluations=np.array([float(o.speed_hz) for o in solved]),
            spectral_radii=np.array([float(o.spectral_radius) for o in solved]),
            orbits=tuple(solved),
            orbit=orbit, rtol=settings.rtol, atol=settings.atol,
            wall_time_s=time.perf_counter() - start,
        )

    if crossing is None:
        return result("stable over the range")
    if crossing == 0:
        return result("unstable at the lowest speed", solved[0], None)

    def log_radius(speed_hz):
        return float(np.log(orbit_at(speed_hz).spectral_radius))

    speed = brentq(log_radius, grid[crossing - 1], grid[crossing], xtol=xtol_hz)
    return result("crossing", orbit_at(float(speed)), float(speed))
