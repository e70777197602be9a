"""The run-up driver: segmented implicit solves, progress, a recorder per segment, resume.

``simulate`` cuts the run into equal segments, each one call of the compiled
:func:`rotorjax.dynamics.solve.solve_window` (compiled once, reused), and hands every
finished segment with the state at its end to a recorder
(:mod:`rotorjax.dynamics.recorder`: in memory, or the HDF5 file of
:mod:`rotorjax.io.results`). A recorder that holds an interrupted run makes ``simulate``
continue from its last committed segment. Each segment starts with the controller's own
initial step size, so a resumed run takes exactly the same steps as an uninterrupted
one. The driver knows nothing about files; ``rotorjax.run_up(..., out=, resume=)``
(:mod:`rotorjax.io.runs`) builds the recorder from paths.
"""

import contextlib
import hashlib
import json
import math
import signal
import threading
import time
from dataclasses import dataclass

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from rotorjax._runtime import one_core
from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.recorder import (
    CONTINUABLE,
    STOPPED,
    Checkpoint,
    MemoryRecorder,
    Recorder,
    RunMeta,
)
from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.dynamics.speed import AbstractSpeedProfile, LinearRamp
from rotorjax.dynamics.system import build_system
from rotorjax.model.floating_ring import check_contact, contact_message


class RunUpError(RuntimeError):
    """A run-up could not start or continue (e.g. a resume of another model's run)."""


class RunUpInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run-up: the recorder holds status ``interrupted``; ``message``
    says where it stopped."""

    def __init__(self, message: str, t: float):
        super().__init__(message)
        self.message, self.t = message, t


MAX_LISTED_LEAF_SIZE = 64


def _describe_leaf(leaf):
    array = np.asarray(leaf)
    if array.size <= MAX_LISTED_LEAF_SIZE:
        return array.tolist()
    digest = hashlib.sha256(np.ascontiguousarray(array, dtype=float).tobytes()).hexdigest()
    return {"shape": list(array.shape), "sha256": digest}


def describe_pytree(tree) -> dict:
    """A JSON-able description of every float leaf of a model pytree, keyed by path.

    Small leaves are listed; large ones (e.g. a housing's reduction basis) by shape and
    hash, so that a resume still recognises the model.
    """
    leaves = jax.tree_util.tree_flatten_with_path(tree)[0]
    return {
        jax.tree_util.keystr(path): _describe_leaf(leaf)
        for path, leaf in leaves
        if isinstance(leaf, (jax.Array, np.ndarray, float, int))
    }


def _status(result) -> str:
    if result == dfx.RESULTS.successful:
        return "ok"
    if result == dfx.RESULTS.event_occurred:
        return "contact"
    if result == dfx.RESULTS.max_steps_reached:
        return "max_steps"
    if result == dfx.RESULTS.dt_min_reached:
        return "step_size_collapse"
    return "solver_failure"


def sample_grid(profile: AbstractSpeedProfile, t_end: float, settings: SolverSettings):
    """Equal segments over [0, t_end] and the number of output samples in each."""
    sample_rate = settings.sample_rate_hz
    if sample_rate is None:
        probe_times = jnp.linspace(0.0, t_end, 257)
        top_speed_hz = float(np.max(np.asarray(jax.vmap(profile.speed_hz)(probe_times))))
        sample_rate = settings.samples_per_revolution * max(top_speed_hz, 1.0)
    n_segments = max(1, math.ceil(t_end / settings.segment_duration - 1e-9))
    segment = t_end / n_segments
    n_per_segment = max(1, round(segment * sample_rate))
    return n_segments, segment, n_per_segment


@dataclass(frozen=True)
class RunOutcome:
    """How a run ended: ``status`` (``"ok"`` or why it stopped), ``info`` (message, steps,
    wall time), ``final_state`` (the scaled ODE state at the last committed segment)."""

    status: str
    info: dict
    final_state: np.ndarray
    meta: RunMeta


def run_meta(model, profile, settings, coupling, t_end, system=None) -> RunMeta:
    """The description a recorder stores (and a resume must match) and the channel labels.

    With ``system``, ``state_basis`` records what a stored state means: the physical rotor
    displacement of each scaled reduced coordinate (``RunUpSystem.rotor_basis``); a resume
    compares it numerically with its own build's (:data:`STATE_BASIS_RTOL`).
    """
    coupling = Coupling.parse(coupling).dynamics
    attrs = {"model": describe_pytree(model),
             "profile": {"type": type(profile).__name__, **describe_pytree(profile)},
             "solver": settings.as_dict(), "coupling": coupling.value, "t_end": t_end}
    if system is not None:
        attrs["state_basis"] = np.asarray(system.rotor_basis).tolist()
    return RunMeta(
        attrs=attrs,
        probes=tuple(model.probe_names), bearings=tuple(model.bearing_names),
        housing_probes=(tuple(model.housing.probe_names) if coupling is Coupling.COUPLED
                        else ()),
        clearance_inner=tuple(float(b.inner.clearance) for b in model.bearings),
        clearance_outer=tuple(float(b.outer.clearance) for b in model.bearings))


def check_t_end(t_end) -> float:
    t_end = float(t_end)
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end must be a finite time > 0 s, got {t_end}")
    return t_end


def simulate(
    model,
    profile: AbstractSpeedProfile | None = None,
    *,
    recorder: Recorder | None = None,
    coupling: Coupling | str = Coupling.RIGID,
    settings: SolverSettings | None = None,
    t_end: float | None = None,
    progress: bool = True,
    where: str = "the recorder",
    pin: bool = False,
) -> RunOutcome:
    """Simulate a run-up of ``model`` into ``recorder`` (default: a new MemoryRecorder).

    Continues the run the recorder holds, if any (it must be the same run: model,
    profile, solver, coupling and t_end; and running or interrupted, not stopped).
    Ctrl-C records status ``interrupted`` and raises :class:`RunUpInterrupted`; a failed
    write (:class:`rotorjax.dynamics.recorder.RecorderError`) propagates, everything
    committed before it kept. ``where`` names the recorder in messages (e.g. its file).
    ``coupling``: a :class:`rotorjax.Coupling` or its name; a decoupled run-up is the
    rigid-shell one (``Coupling.dynamics``), recorded as ``"rigid"``.
    ``pin``: after the first segment this call solves (the one that compiles the solve,
    on every core the process may use: XLA compiles in parallel), step on one core
    (:func:`rotorjax._runtime.one_core`), restored when the call returns.
    """
    profile = LinearRamp() if profile is None else profile
    settings = SolverSettings() if settings is None else settings
    recorder = MemoryRecorder() if recorder is None else recorder
    t_end = check_t_end(profile.t_end if t_end is None else t_end)
    coupling = Coupling.parse(coupling).dynamics
    system = build_system(model, coupling)
    n_segments, segment, n_per_segment = sample_grid(profile, t_end, settings)
    meta = run_meta(model, profile, settings, coupling, t_end, system)

    stored = recorder.start(meta)
    checkpoint = None if stored is None else _continue_from(stored, meta, where)
    status, message = "ok", ""
    wall_start = time.perf_counter()
    bar = None
    ctrl_c = contextlib.ExitStack()
    interrupted = ctrl_c.enter_context(_ctrl_c_between_segments())
    pinned = False
    try:
        if checkpoint is None:  # a new run, or one stopped before its first commit
            y0 = system.initial_state()
            first = jax.tree_util.tree_map(lambda a: np.asarray(a)[None],
                                           system.channels(0.0, y0, profile))
            recorder.append(np.zeros(1), first, Checkpoint(-1, np.asarray(y0)))
            checkpoint = Checkpoint(-1, np.asarray(y0))
        y0 = jnp.asarray(checkpoint.state)
        stats = {"num_steps": checkpoint.num_steps, "num_rejected": checkpoint.num_rejected}
        bar = tqdm(total=n_segments, initial=checkpoint.segment + 1, disable=not progress,
                   unit="seg", desc="run-up", dynamic_ncols=True)
        for k in range(checkpoint.segment + 1, n_segments):
            _raise_if(interrupted)
            t0, t1 = k * segment, (k + 1) * segment
            ts = t0 + segment * np.arange(1, n_per_segment + 1) / n_per_segment
            ts[-1] = t1
            sol = solve_window(system, profile, y0, t0, t1, jnp.asarray(ts), settings)
            stats["num_steps"] += int(sol.num_steps)
            stats["num_rejected"] += int(sol.num_rejected_steps)
            status, seg_t, channels, y_end, t_stop = finish_segment(system, profile, y0, sol)
            recorder.append(seg_t, channels, Checkpoint(k, y_end, **stats))
            checkpoint = Checkpoint(k, y_end, **stats)  # committed
            y0 = jnp.asarray(y_end)
            if pin and not pinned:  # the solve has compiled: step on one core
                ctrl_c.enter_context(one_core())
                pinned = True
            bar.update(1)
            bar.set_postfix(t=f"{t_stop:.3f}s", speed=f"{float(profile.speed_hz(t_stop)):.0f}Hz")
            if status != "ok":
                message = _stop_message(status, system, profile, sol, meta.bearings, t_stop)
                break
        if status == "ok":
            _raise_if(interrupted)  # Ctrl-C during the last segment
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        done = -1 if checkpoint is None else checkpoint.segment
        t = (done + 1) * segment
        message = (f"run-up interrupted at t = {t:.6f} s, rotor speed "
                   f"{float(profile.speed_hz(t)):.1f} Hz ({done + 1} of "
                   f"{n_segments} segments kept in {where})")
        kept = {"num_steps": 0 if checkpoint is None else checkpoint.num_steps,
                "num_rejected": 0 if checkpoint is None else checkpoint.num_rejected}
        recorder.finish("interrupted", _info("interrupted", message, wall_start, kept))
        raise RunUpInterrupted(message, t) from None
    finally:
        ctrl_c.close()
    bar.close()
    info = _info(status, message, wall_start, stats)
    recorder.finish(status, info)
    return RunOutcome(status, info, np.asarray(checkpoint.state), meta)


@contextlib.contextmanager
def _ctrl_c_between_segments():
    """Ctrl-C (SIGINT) sets a flag that the segment loop turns into KeyboardInterrupt at
    its next safe point; a second Ctrl-C interrupts at once.

    Python raises KeyboardInterrupt wherever the main thread happens to be; inside a
    weakref or ``__del__`` callback (garbage collection during a segment) the
    exception is printed and swallowed, and the run would go on as if never
    interrupted. The flag cannot be lost. Installed only in the main thread and only
    over Python's default handler (a user's own handler is left alone).
    """
    flag = threading.Event()
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield flag
        return

    def handler(signum, frame):
        if flag.is_set():
            raise KeyboardInterrupt
        flag.set()

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)


def _raise_if(flag):
    if flag.is_set():
        raise KeyboardInterrupt


def finish_segment(system, profile, y0, sol):
    """``(status, times, channels, y_end, t_stop)`` of one segment's solve ``sol``, as
    committed: the samples the solve reached, cut before the first non-finite one
    (status ``non_finite``, the last finite state kept); numpy arrays."""
    status = _status(sol.result)
    seg_t, y_end, t_stop = np.asarray(sol.ts), np.asarray(sol.y_end), float(sol.t_end)
    channels = {n: np.asarray(v) for n, v in sol.channels.items()}
    keep = np.isfinite(seg_t)  # the samples the solve reached
    bad = np.flatnonzero(keep & ~_finite_rows(channels, len(seg_t)))
    if bad.size or not _finite_state(system, profile, t_stop, y_end, status):
        status = "non_finite"
        if bad.size:
            t_stop = float(seg_t[bad[0]])
            keep &= seg_t < t_stop
        if not np.isfinite(y_end).all():  # keep the last finite state, never NaN
            y_end = np.asarray(y0)
    return status, seg_t[keep], {n: v[keep] for n, v in channels.items()}, y_end, t_stop


def _info(status, message, wall_start, stats):
    return {"status": status, "message": message,
            "wall_time_s": time.perf_counter() - wall_start, **stats}


def _finite_rows(channels, n) -> np.ndarray:
    """Per sample: every channel finite."""
    return np.all([np.isfinite(v.reshape(n, -1)).all(axis=1) for v in channels.values()], axis=0)


def _finite_state(system, profile, t, y, status) -> bool:
    """The end state is finite and, after a solver failure, so is the vector field there
    (a NaN field makes the controller reject every step: max steps or dt collapse)."""
    if not np.isfinite(y).all():
        return False
    if status in ("ok", "contact"):
        return True
    return bool(np.isfinite(np.asarray(system.vector_field(t, jnp.asarray(y), profile))).all())


def _continue_from(stored, meta, where) -> Checkpoint | None:
    """The checkpoint to continue from (None: nothing committed, start over); a different
    or stopped run is refused."""
    for key in ("model", "profile", "solver", "coupling", "t_end"):
        mine, theirs = meta.attrs[key], stored.attrs.get(key)
        if _canonical(mine) != _canonical(theirs):
            detail = f" ({theirs!r} there, {mine!r} here)" if key in ("coupling", "t_end") \
                else f" ({_first_difference(theirs, mine)})"
            raise RunUpError(f"cannot resume {where}: its {key} differs from this run's{detail}")
    if stored.status in STOPPED:
        reason = stored.message or f"status {stored.status}"
        raise RunUpError(f"cannot resume {where}: that run stopped early and stays stopped "
                         f"({reason}); start a new run instead")
    if stored.status not in (*CONTINUABLE, "ok"):
        raise RunUpError(f"cannot resume {where}: unknown status {stored.status!r}")
    if stored.checkpoint is None:  # interrupted or killed before its first commit
        return None
    _check_state_basis(stored.attrs.get("state_basis"), meta.attrs["state_basis"], where)
    return stored.checkpoint


STATE_BASIS_RTOL = 1e-6
"""Two builds of one model give the same reduced basis to ~1e-10 (canonical basis,
rotorjax.linalg.eigen); a stored state continues only where the bases agree to this."""


def _check_state_basis(theirs, mine, where):
    """Refuse to continue a state stored in another reduced basis (its coordinates would
    mean another motion here)."""
    if theirs is None:
        raise RunUpError(
            f"cannot resume {where}: it was written before result files recorded their "
            "reduced basis (rotorjax < 0.2), so its stored state has no fixed meaning in "
            "this build; start a new run")
    theirs, mine = np.asarray(theirs, dtype=float), np.asarray(mine, dtype=float)
    scale = np.max(np.abs(mine)) if mine.size else 1.0
    if theirs.shape != mine.shape or np.max(np.abs(theirs - mine)) > STATE_BASIS_RTOL * scale:
        raise RunUpError(
            f"cannot resume {where}: its stored state is in another reduced basis than this "
            "build's (a different rotor reduction); start a new run")


def _first_difference(theirs, mine) -> str:
    if isinstance(theirs, dict) and isinstance(mine, dict):
        for key in sorted(set(theirs) | set(mine)):
            if _canonical(theirs.get(key)) != _canonical(mine.get(key)):
                return f"first at {key}"
    return "values differ"


def _canonical(value):
    return json.dumps(value, sort_keys=True)


def _stop_message(status, system, profile, sol, bearing_names, t):
    speed = float(profile.speed_hz(t))
    where = f"at t = {t:.6f} s, rotor speed {speed:.1f} Hz"
    if status == "contact":
        _, forces = system.bearing_forces(sol.t_end, sol.y_end, profile)
        messages = []
        for i, bearing in enumerate(system.bearings):
            eps_i = float(forces.eccentricity_inner[i])
            eps_o = float(forces.eccentricity_outer[i])
            flags = check_contact(eps_i, eps_o, bearing.contact_threshold)
            if int(flags):
                messages.append(contact_message(
                    bearing, flags, time=t, speed_hz=speed, eccentricity_inner=eps_i,
                    eccentricity_outer=eps_o, bearing_name=f"{bearing_names[i]} bearing"))
        return "run-up stopped by film contact: " + "; ".join(messages)
    if status == "non_finite":
        return f"run-up stopped: the state became non-finite (NaN or inf) {where}"
    if status == "max_steps":
        return f"run-up stopped: maximum number of steps per segment reached {where}"
    if status == "step_size_collapse":
        return f"run-up stopped: step size fell below dtmin {where}"
    return f"run-up stopped: solver failure ({sol.result}) {where}"
