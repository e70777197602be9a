"""The run-up driver: segmented implicit solves, progress, result file, resume.

``run_up`` cuts the run into equal segments, each one call of the compiled
:func:`rotorjax.dynamics.solve.solve_window` (compiled once, reused). Every finished
segment is appended to the result file together with the state at its end, so an
interrupted run keeps its work and ``run_up(..., resume=path)`` continues from the
last finished segment. Each segment starts with the controller's own initial step
size, so a resumed run takes exactly the same steps as an uninterrupted one.
"""

import hashlib
import json
import math
import time
from pathlib import Path

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np
from tqdm.auto import tqdm

from rotorjax._version import __version__
from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.dynamics.speed import AbstractSpeedProfile, LinearRamp
from rotorjax.dynamics.system import build_system
from rotorjax.io.results import CHANNEL_DIMS, ResultWriter, RunUpResult, read_attrs, read_checkpoint
from rotorjax.model.floating_ring import check_contact, contact_message


class RunUpError(RuntimeError):
    """A run-up could not start or continue (e.g. a resume file from another model)."""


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


def run_up(
    model,
    profile: AbstractSpeedProfile | None = None,
    *,
    coupling: str = "rigid",
    settings: SolverSettings | None = None,
    t_end: float | None = None,
    out: str | Path | None = None,
    resume: str | Path | None = None,
    progress: bool = True,
) -> RunUpResult:
    """Simulate a run-up of ``model`` under the speed ``profile`` (default 0 -> 3500 Hz in 10 s).

    Args:
        model: a :class:`rotorjax.Turbocharger`.
        profile: rotor speed over time; ``t_end`` defaults to its duration.
        coupling: ``"rigid"`` bearing shells or ``"coupled"`` with the model's housing.
        settings: solver, tolerances, segment length, output rate.
        out: HDF5 file written segment by segment (optional).
        resume: an interrupted run's file to continue (it is appended to in place).
        progress: show a progress bar over simulated time and rotor speed.

    Returns a :class:`RunUpResult`; ``result.status`` is ``"ok"`` for a complete run,
    otherwise the reason it stopped (``"contact"``, ``"max_steps"``,
    ``"step_size_collapse"``) with everything computed up to there kept.
    """
    profile = LinearRamp() if profile is None else profile
    settings = SolverSettings() if settings is None else settings
    t_end = float(profile.t_end if t_end is None else t_end)
    if t_end <= 0:
        raise ValueError(f"t_end must be positive, got {t_end}")
    system = build_system(model, coupling)
    n_segments, segment, n_per_segment = sample_grid(profile, t_end, settings)
    attrs = {
        "model": describe_pytree(model),
        "profile": {"type": type(profile).__name__, **describe_pytree(profile)},
        "solver": settings.as_dict(),
        "coupling": coupling,
        "t_end": t_end,
    }
    probes = list(model.probe_names)
    bearings = list(model.bearing_names)
    clearance_inner = [float(b.inner.clearance) for b in model.bearings]
    clearance_outer = [float(b.outer.clearance) for b in model.bearings]
    housing_probes = list(model.housing.probe_names) if coupling == "coupled" else []

    start_segment, y0, stats = 0, system.initial_state(), {"num_steps": 0, "num_rejected": 0}
    path = Path(resume) if resume is not None else (Path(out) if out is not None else None)
    first_channels = None
    if resume is not None:
        stored = read_attrs(resume)
        for key in ("model", "profile", "solver", "coupling", "t_end"):
            if _canonical(stored.get(key)) != _canonical(attrs[key]):
                raise RunUpError(f"cannot resume {resume}: its {key!r} differs from this run's")
        checkpoint = read_checkpoint(resume)
        if checkpoint is None:
            raise RunUpError(f"cannot resume {resume}: it holds no finished segment")
        start_segment = int(checkpoint["segment"]) + 1
        y0 = jnp.asarray(checkpoint["state"])
        stats = {"num_steps": int(checkpoint["num_steps"]),
                 "num_rejected": int(checkpoint["num_rejected"])}
        writer = ResultWriter.reopen(resume)
    else:
        writer = None
        if path is not None:
            writer = ResultWriter(path, probes=probes, bearings=bearings,
                                  clearance_inner=clearance_inner,
                                  clearance_outer=clearance_outer, attrs=attrs,
                                  housing_probes=housing_probes)
        first_channels = jax.tree_util.tree_map(
            lambda a: np.asarray(a)[None], system.channels(0.0, y0, profile))
        if writer is not None:
            writer.append(np.zeros(1), first_channels, _checkpoint(-1, y0, stats))

    pieces_t, pieces = ([np.zeros(1)], [first_channels]) if first_channels is not None else ([], [])
    status, message = "ok", ""
    wall_start = time.perf_counter()
    bar = tqdm(total=n_segments, initial=start_segment, disable=not progress,
               unit="seg", desc="run-up", dynamic_ncols=True)
    for k in range(start_segment, n_segments):
        t0, t1 = k * segment, (k + 1) * segment
        ts = t0 + segment * np.arange(1, n_per_segment + 1) / n_per_segment
        ts[-1] = t1
        sol = solve_window(system, profile, y0, t0, t1, jnp.asarray(ts), settings)
        stats["num_steps"] += int(sol.num_steps)
        stats["num_rejected"] += int(sol.num_rejected_steps)
        status = _status(sol.result)
        valid = np.isfinite(np.asarray(sol.ts))
        channels = jax.tree_util.tree_map(lambda a, v=valid: np.asarray(a)[v], sol.channels)
        seg_t = np.asarray(sol.ts)[valid]
        y0 = sol.y_end
        pieces_t.append(seg_t)
        pieces.append(channels)
        if writer is not None:
            writer.append(seg_t, channels, _checkpoint(k, y0, stats))
        speed_now = float(profile.speed_hz(float(sol.t_end)))
        bar.update(1)
        bar.set_postfix(t=f"{float(sol.t_end):.3f}s", speed=f"{speed_now:.0f}Hz")
        if status != "ok":
            message = _stop_message(status, system, profile, sol, bearings)
            break
    bar.close()
    wall = time.perf_counter() - wall_start
    run_info = {"status": status, "message": message, "wall_time_s": wall, **stats}
    if writer is not None:
        writer.finish(status, {"run_info": run_info})
        result = RunUpResult.load(path)
    else:
        result = RunUpResult.from_arrays(
            np.concatenate(pieces_t),
            {name: np.concatenate([p[name] for p in pieces]) for name in CHANNEL_DIMS},
            probes=probes, bearings=bearings, housing_probes=housing_probes,
            clearance_inner=clearance_inner, clearance_outer=clearance_outer,
            attrs={**attrs, "status": status, "run_info": run_info,
                   "rotorjax_version": __version__},
            final_state=y0,
        )
    if message and progress:
        print(message)
    return result


def _canonical(value):
    return json.dumps(value, sort_keys=True)


def _checkpoint(segment, y, stats):
    return {"segment": segment, "state": np.asarray(y), **stats}


def _stop_message(status, system, profile, sol, bearing_names):
    t = float(sol.t_end)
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
    if status == "max_steps":
        return f"run-up stopped: maximum number of steps per segment reached {where}"
    if status == "step_size_collapse":
        return f"run-up stopped: step size fell below dtmin {where}"
    return f"run-up stopped: solver failure ({sol.result}) {where}"
