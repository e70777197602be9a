"""``rotorjax.run_up``: the run-up driver with its result in memory or in an HDF5 file.

The driver (:func:`rotorjax.dynamics.runup.simulate`) writes through a recorder; this
thin layer turns ``out=`` / ``resume=`` paths into the file recorder and the recorded
run into a :class:`RunUpResult`.
"""

from pathlib import Path

from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.recorder import MemoryRecorder
from rotorjax.dynamics.runup import RunUpError, simulate
from rotorjax.dynamics.solve import SolverSettings
from rotorjax.dynamics.speed import AbstractSpeedProfile
from rotorjax.io.results import HDF5Recorder, ResultFileError, ResultWriteError, RunUpResult


def run_up(
    model,
    profile: AbstractSpeedProfile | None = None,
    *,
    coupling: Coupling | str = Coupling.RIGID,
    settings: SolverSettings | None = None,
    t_end: float | None = None,
    out: str | Path | None = None,
    resume: str | Path | None = None,
    progress: bool = True,
    pin: bool = False,
) -> RunUpResult:
    """Simulate a run-up of ``model`` under the speed ``profile`` (default 0 -> 3500 Hz in 10 s).

    Args:
        model: a :class:`rotorjax.Turbocharger`.
        profile: rotor speed over time; ``t_end`` defaults to its duration.
        coupling: a :class:`rotorjax.Coupling` or its name: ``"rigid"`` bearing shells
            or ``"coupled"`` with the model's housing; ``"decoupled"`` runs the rigid-shell
            dynamics (its housing response comes afterwards,
            ``rotorjax.decoupled_housing_response``) and is recorded as ``"rigid"``.
        settings: solver, tolerances, segment length, output rate.
        out: HDF5 file written segment by segment, each segment committed atomically
            (optional; locked while the run writes it).
        resume: an interrupted run's file to continue (it is appended to in place). A run
            that stopped early (contact, max steps, ...) is refused: it stays stopped.
        progress: show a progress bar over simulated time and rotor speed, and the stop
            message.
        pin: step on one CPU core after the first segment (which compiles the solve
            with every core), so that XLA's threads do not migrate between cores: 2-2.5x
            faster where its CPU client has a pool of several threads (JAX started
            before rotorjax, or ``ROTORJAX_XLA_THREADS=pool``); with the one-thread pool
            that ``import rotorjax`` starts it makes no difference (docs/numerics.md,
            "How XLA runs on the CPU"). The process's affinity is restored afterwards.

    Returns a :class:`RunUpResult`; ``result.status`` is ``"ok"`` for a complete run,
    otherwise the reason it stopped (``"contact"``, ``"max_steps"``,
    ``"step_size_collapse"``, ``"non_finite"``) with everything computed up to there
    kept. Ctrl-C raises :class:`rotorjax.dynamics.runup.RunUpInterrupted` (a
    KeyboardInterrupt) with the file at status ``"interrupted"``; a failed write raises
    :class:`rotorjax.io.results.ResultWriteError`; a refused resume
    :class:`RunUpError`.
    """
    if out is not None and resume is not None:
        raise RunUpError("give out= (a new run) or resume= (continue one), not both")
    path = Path(resume if resume is not None else out) if (out or resume) else None
    recorder = MemoryRecorder() if path is None else HDF5Recorder(path, resume=resume is not None)
    try:
        outcome = simulate(model, profile, recorder=recorder, coupling=coupling,
                           settings=settings, t_end=t_end, progress=progress,
                           where=str(path) if path is not None else "memory", pin=pin)
    except ResultFileError as error:
        if resume is None:  # the file this run writes became unreadable under it
            raise ResultWriteError(f"cannot write {path}: {error}") from error
        raise RunUpError(f"cannot resume {path}: {error}") from error
    finally:
        if path is not None:
            recorder.close()
    if outcome.info["message"] and progress:
        print(outcome.info["message"])
    if path is None:
        return RunUpResult.from_memory(recorder, outcome)
    return RunUpResult.load(path)
