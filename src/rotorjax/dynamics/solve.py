"""One compiled implicit solve of the run-up ODE over a time window.

``solve_window`` is the pure, jit-able kernel that ``run_up`` calls once per
segment; users call it directly to ``vmap`` over unbalances or design parameters
or to differentiate a response (forward mode is the cheaper default for a few
parameters, see docs/numerics.md).
"""

import contextlib

import diffrax as dfx
import equinox as eqx
import equinox._errors as _eqx_errors
import jax
import jax.numpy as jnp
import numpy as np

from rotorjax.dynamics.root_finder import ConvergingChord
from rotorjax.dynamics.rosenbrock import (
    AbstractRosenbrock,
    DiagonalSubsystem,
    LinearisedODETerm,
    Rodas4,
    Rodas5P,
)
from rotorjax.dynamics.system import OMEGA_REF, check_product_patterns
from rotorjax.model.floating_ring import check_contact

IMPLICIT_SOLVERS = {
    "Kvaerno3": dfx.Kvaerno3,
    "Kvaerno4": dfx.Kvaerno4,
    "Kvaerno5": dfx.Kvaerno5,
    "ImplicitEuler": dfx.ImplicitEuler,
}
EXPLICIT_SOLVERS = {"Tsit5": dfx.Tsit5, "Dopri5": dfx.Dopri5, "Dopri8": dfx.Dopri8}
# Linearly implicit (one Jacobian + one LU per step, no root finder): Rodas5P took 3.5-6x
# less time per simulated second than Kvaerno5 on the run-up, at 10x smaller error.
ROSENBROCK_SOLVERS = {"Rodas4": Rodas4, "Rodas5P": Rodas5P}
_SOLVERS = IMPLICIT_SOLVERS | EXPLICIT_SOLVERS | ROSENBROCK_SOLVERS
SOLVER_NAMES = tuple(_SOLVERS)


class SolverSettings(eqx.Module):
    """Integrator settings of a run-up (all static: changing one recompiles).

    ``rtol``/``atol`` act on the scaled state (positions / clearance, see
    rotorjax.dynamics.state). ``segment_duration`` is the length of one compiled
    solve [s]; ``samples_per_revolution`` sets the output rate at the profile's top
    speed (20 per revolution at 3500 Hz = 70 kHz) unless ``sample_rate_hz`` fixes the
    output rate directly. ``solver``: a diffrax solver instance (e.g. ``rj.Rodas5P()``,
    ``diffrax.Kvaerno5(root_finder=...)``) or the name of one of the project's defaults
    (model files and the CLI name them; :data:`SOLVER_NAMES`).
    """

    solver: str | dfx.AbstractSolver = eqx.field(static=True, default="Rodas5P")
    rtol: float = eqx.field(static=True, default=1e-6)
    atol: float = eqx.field(static=True, default=1e-8)
    dtmin: float = eqx.field(static=True, default=1e-10)
    max_steps_per_segment: int = eqx.field(static=True, default=400_000)
    segment_duration: float = eqx.field(static=True, default=0.1)
    samples_per_revolution: int = eqx.field(static=True, default=20)
    sample_rate_hz: float | None = eqx.field(static=True, default=None)
    detect_contact: bool = eqx.field(static=True, default=True)

    def __check_init__(self):
        if isinstance(self.solver, str) and self.solver not in _SOLVERS:
            raise ValueError(f"SolverSettings.solver must be a diffrax solver or one of "
                             f"{list(SOLVER_NAMES)}, got {self.solver!r}")
        if not isinstance(self.solver, str | dfx.AbstractSolver):
            raise ValueError(f"SolverSettings.solver must be a diffrax solver or one of "
                             f"{list(SOLVER_NAMES)}, got {type(self.solver).__name__}")
        for name in ("rtol", "atol", "segment_duration"):
            if getattr(self, name) <= 0:
                raise ValueError(f"SolverSettings.{name} must be positive")
        if self.samples_per_revolution < 2:
            raise ValueError("SolverSettings.samples_per_revolution must be >= 2")

    @property
    def solver_name(self) -> str:
        """The solver's name as result files record it."""
        return self.solver if isinstance(self.solver, str) else type(self.solver).__name__

    def make_solver(self):
        if isinstance(self.solver, dfx.AbstractSolver):
            return self.solver
        if self.solver in IMPLICIT_SOLVERS:
            root_finder = ConvergingChord(rtol=self.rtol, atol=self.atol)
            return IMPLICIT_SOLVERS[self.solver](root_finder=root_finder)
        return _SOLVERS[self.solver]()

    def as_dict(self):
        values = {name: getattr(self, name) for name in self.__dataclass_fields__}
        return values | {"solver": self.solver_name}


def _vector_field(t, x, args):
    system, profile = args
    return system.vector_field(t, x, profile)


def _linearise(t, x, args):
    system, profile = args
    return system.linearise(t, x, profile)


def _term(settings, system):
    """The vector field, with its cheap linearisation, its kinematic rows (dz/dt =
    omega_ref v, eliminated from the linear solves) and, coupled, the housing velocities
    as the block the linear solves invert on its own (in modal coordinates, as a
    diagonal plus the shell forces' low-rank term), for the Rosenbrock solvers."""
    if isinstance(settings.make_solver(), AbstractRosenbrock):
        z, v = system.layout.kinematic_pairs()
        housing = system.layout.slices()["v_housing"]
        subsystem = tuple(range(housing.start, housing.stop)) or None
        structure = system.housing_structure()
        return LinearisedODETerm(
            _vector_field, _linearise, kinematics=(z, v, OMEGA_REF), subsystem=subsystem,
            subsystem_structure=None if structure is None else DiagonalSubsystem.of(*structure))
    return dfx.ODETerm(_vector_field)


def _contact(t, x, args, **kwargs):
    system, profile = args
    thresholds = jnp.stack([b.contact_threshold for b in system.bearings])
    flags = check_contact(*system.eccentricities(x), thresholds)
    return jnp.any(flags > 0)


class WindowSolution(eqx.Module):
    """Output of :func:`solve_window`."""

    ts: jnp.ndarray
    channels: dict
    """Sampled channels at ``ts`` (docs/results.md); inf after an early stop."""
    states: jnp.ndarray
    """The scaled ODE states at ``ts`` ((n_samples, N)); inf after an early stop."""
    y_end: jnp.ndarray
    t_end: jnp.ndarray
    result: dfx.RESULTS
    num_steps: jnp.ndarray
    num_accepted_steps: jnp.ndarray
    num_rejected_steps: jnp.ndarray


def solve_window(system, profile, y0, t0, t1, ts, settings: SolverSettings | None = None,
                 adjoint: dfx.AbstractAdjoint | None = None, dt0=None):
    """Integrate the run-up ODE of ``system`` from (t0, y0) to t1, sampling at ``ts``.

    Compiled once per system structure, settings and number of samples: the times are
    passed as arrays, so consecutive segments reuse the compiled solve. Never raises
    on solver failure: ``result`` says what happened (successful, event = film
    contact, max steps, dt below dtmin, ...). ``adjoint``: how diffrax differentiates
    the solve (default ``diffrax.RecursiveCheckpointAdjoint()``, reverse mode;
    ``diffrax.ForwardMode()`` for ``jax.jvp``/``jax.jacfwd``; docs/gradients.md).
    ``dt0``: the first step size tried [s] (default: diffrax's estimate from ``y0``).
    """
    settings = SolverSettings() if settings is None else settings
    _check_sample_times(t0, t1, ts)
    check_product_patterns(system)
    adjoint = dfx.RecursiveCheckpointAdjoint() if adjoint is None else adjoint
    times = (jnp.asarray(t, dtype=float) for t in (t0, t1, ts))
    dt0 = None if dt0 is None else jnp.asarray(dt0, dtype=float)
    with _checks_without_host_callbacks():
        return _solve_window(system, profile, jnp.asarray(y0, dtype=float), *times, settings,
                             adjoint, dt0)


def _check_sample_times(t0, t1, ts):
    """Sample times increasing inside [t0, t1] (checked here where they are concrete;
    under a transform, the solve's own check turns bad times into NaN samples)."""
    if any(isinstance(t, jax.core.Tracer) for t in (t0, t1, ts)):
        return
    ts = np.asarray(ts, dtype=float)
    if np.any(np.diff(ts) <= 0.0) or np.any((ts < float(t0)) | (ts > float(t1))):
        raise ValueError(f"sample times must increase inside [t0, t1] = [{float(t0)}, "
                         f"{float(t1)}]; got {ts.min()} ... {ts.max()} ({ts.size} times)")


def _check_as_nan(x, pred, index, msgs, *, on_error):
    """equinox's check, as a function of its own: jitted below, its traces are cached
    apart from equinox's (filter_jit caches per function)."""
    return _eqx_errors.branched_error_if_impl(x, pred, index, msgs, on_error=on_error)


_CHECKS_AS_NAN = eqx.filter_jit(_check_as_nan)  # only ever traced with the checks as NaN


@contextlib.contextmanager
def _checks_without_host_callbacks():
    """Trace the solve with equinox's runtime checks returning NaN instead of raising.

    The only such checks in the solve are diffrax's of the sample times (increasing,
    inside [t0, t1]; ``sample_grid`` makes them so). Raising needs a host callback in
    the compiled program, and JAX's persistent compilation cache stores no program
    with host callbacks: with the checks as NaN, a second run of the same model loads
    its compiled solve instead of compiling it again (tests/test_runtime.py). A bad
    sample time gives NaN samples, which the run-up reports as a non-finite state.

    equinox resolves ``EQX_ON_ERROR`` (read once at import) while tracing its jitted
    check, whose trace JAX then caches for inputs of the same shapes; so the check is
    swapped for a jitted copy of its own that is only ever traced here (any other
    diffrax solve in the process keeps equinox's raising check, and this one never
    reuses a raising trace). A user's own ``EQX_ON_ERROR`` other than ``raise`` is left
    alone.
    """
    saved, saved_check = _eqx_errors.EQX_ON_ERROR, _eqx_errors.branched_error_if_impl_jit
    if saved != "raise":
        yield
        return
    _eqx_errors.EQX_ON_ERROR = "nan"
    _eqx_errors.branched_error_if_impl_jit = _CHECKS_AS_NAN
    try:
        yield
    finally:
        _eqx_errors.EQX_ON_ERROR = saved
        _eqx_errors.branched_error_if_impl_jit = saved_check


def _channels_at(system, profile, times, states, y_fill):
    """The sampled channels of ``states`` at ``times``; inf where diffrax saved nothing
    (after an early stop its unsaved times and states are inf)."""
    saved = jnp.isfinite(times)
    safe_t = jnp.where(saved, times, 0.0)
    safe_y = jnp.where(saved[:, None], states, y_fill[None, :])
    channels = jax.vmap(lambda t, y: system.channels(t, y, profile))(safe_t, safe_y)

    def mask(channel):
        where = saved.reshape((-1,) + (1,) * (channel.ndim - 1))
        return jnp.where(where, channel, jnp.inf)

    return jax.tree_util.tree_map(mask, channels)


@eqx.filter_jit
def _solve_window(system, profile, y0, t0, t1, ts, settings, adjoint, dt0):
    controller = dfx.PIDController(
        rtol=settings.rtol, atol=settings.atol, dtmin=settings.dtmin, pcoeff=0.3, icoeff=0.4
    )
    # States only inside the step loop (the dense output at ts); the channels are then
    # one vectorised evaluation over all samples (5 us per step less than evaluating
    # them sample by sample inside the loop).
    saveat = dfx.SaveAt(subs=[dfx.SubSaveAt(ts=ts), dfx.SubSaveAt(t1=True)])
    event = dfx.Event(_contact) if settings.detect_contact else None
    stepped = system.prepared()
    sol = dfx.diffeqsolve(
        _term(settings, stepped), settings.make_solver(), t0, t1, dt0, y0,
        args=(stepped, profile), saveat=saveat, stepsize_controller=controller,
        max_steps=settings.max_steps_per_segment, event=event, throw=False, adjoint=adjoint,
    )
    states, y_end = sol.ys[0], sol.ys[1]
    channels = _channels_at(system, profile, sol.ts[0], states, y0)
    return WindowSolution(
        ts=sol.ts[0], channels=channels, states=states, y_end=y_end[0], t_end=sol.ts[1][0],
        result=sol.result,
        num_steps=sol.stats["num_steps"], num_accepted_steps=sol.stats["num_accepted_steps"],
        num_rejected_steps=sol.stats["num_rejected_steps"],
    )
