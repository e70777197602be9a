"""``rotorjax run-up``: one run-up into ``--out`` (runup.h5, figures, summary.json),
resumable after Ctrl-C, with the housing response for ``--coupling decoupled`` or
``coupled`` (rotorjax.dynamics.coupling)."""

import json
from pathlib import Path
from typing import Annotated

import typer

from rotorjax.cli.application import (
    EXIT_INTERRUPTED,
    EXIT_STOPPED,
    fail,
    is_quiet,
    run_errors,
    say,
)
from rotorjax.cli.inputs import ROTOR_PRESETS, check_run_flags, output_folder, turbocharger
from rotorjax.cli.runup_summary import summary_and_figures
from rotorjax.dynamics.coupling import Coupling


def run_up_command(
    preset: Annotated[str, typer.Option(help=f"model preset, one of {ROTOR_PRESETS}")] = (
        "passenger-car"
    ),
    config: Annotated[Path | None, typer.Option(help="model TOML file (instead of --preset)",
                                                exists=True, dir_okay=False)] = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results"),
    coupling: Annotated[str, typer.Option(
        help="rigid (rigid bearing shells), decoupled (their film forces then drive the "
             "housing), coupled (rotor and housing in one ODE)")] = Coupling.RIGID.value,
    speed_max: Annotated[float, typer.Option(min=1.0, help="top rotor speed of the ramp [Hz]")] = (
        3500.0
    ),
    ramp_rate: Annotated[float, typer.Option(min=1.0, help="run-up rate [Hz/s]")] = 350.0,
    t_end: Annotated[float | None, typer.Option(min=0.0, help="stop at this time [s]")] = None,
    solver: Annotated[str, typer.Option(help="solver: Rodas5P, Rodas4, Kvaerno5, Tsit5, ...")] = (
        "Rodas5P"
    ),
    rtol: Annotated[float, typer.Option(help="relative tolerance (scaled state)")] = 1e-6,
    atol: Annotated[float, typer.Option(help="absolute tolerance (scaled state)")] = 1e-8,
    resume: Annotated[bool, typer.Option(
        help="continue an interrupted run in --out (a finished rigid run is reused as it is, "
             "e.g. for --coupling decoupled)")] = False,
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
    pin: Annotated[bool, typer.Option(
        help="step on one CPU core after the first segment, which compiles with every "
             "core (keeps XLA's threads from migrating between cores where its CPU client "
             "has several; docs/numerics.md)")] = True,
    threshold: Annotated[bool, typer.Option(
        help="add the tolerance-free Sub 1 threshold (Floquet stability of the synchronous "
             "orbit, about 1 minute on the preset) to summary.json")] = False,
) -> None:
    """Run-up 0 -> speed-max at ramp-rate: result file, figures and summary.json in --out.

    Exit codes: 0 complete, 1 results could not be written, 2 bad input, 3 stopped early
    (contact, ...), 130 interrupted (continue with --resume)."""
    try:
        coupling = Coupling.parse(coupling, "--coupling")
    except ValueError as error:
        fail(str(error))
    check_run_flags(speed_max, ramp_rate, rtol, atol, t_end)
    path = out / "runup.h5"
    if resume:
        _check_resumable(path)
    lock = output_folder(out)
    progress = progress and not is_quiet()
    try:
        _run_up(preset, config, out, path, coupling, speed_max, ramp_rate, t_end,
                solver, rtol, atol, resume, progress, pin)
        if threshold:
            _add_threshold(out / "summary.json", preset, config, coupling, speed_max)
    finally:
        lock.release()


def _add_threshold(summary_path, preset, config, coupling: Coupling, speed_max):
    from rotorjax.analysis.summary import synchronous_threshold_for_summary

    dynamics = coupling.dynamics
    model = turbocharger(preset, config, with_housing=dynamics is Coupling.COUPLED)[0]
    summary = json.loads(summary_path.read_text())
    summary |= synchronous_threshold_for_summary(model, speed_max, dynamics)
    summary_path.write_text(json.dumps(summary, indent=2))
    found = summary["sub1_threshold"]
    say(f"Sub 1 threshold (synchronous orbit): {found['status']}, "
        f"{found['speed_hz']} Hz, whirl {found['whirl_frequency_hz']} Hz")


def _check_resumable(path):
    """A file to resume: there, and a readable result (its run is checked at the start)."""
    from rotorjax.io.results import ResultFileError, read_checkpoint

    if not path.is_file():
        fail(f"--resume: nothing to resume: {path} does not exist")
    try:
        read_checkpoint(path)
    except ResultFileError as error:
        fail(f"--resume: {error}")


def _run_up(preset, config, out, path, coupling: Coupling, speed_max, ramp_rate, t_end,
            solver, rtol, atol, resume, progress, pin):
    import time

    import equinox as eqx

    import rotorjax as rj

    try:
        settings = rj.SolverSettings(solver=solver, rtol=rtol, atol=atol)
    except ValueError as error:
        fail(f"--solver: {error}")
    say("building the model" + (" and reducing the housing" if coupling.uses_housing else ""))
    try:
        model, housing, _ = turbocharger(preset, config, with_housing=coupling.uses_housing)
    except KeyboardInterrupt:
        typer.echo("interrupted while building the model: nothing was written", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    profile = rj.LinearRamp(0.0, speed_max, speed_max / ramp_rate)
    say(f"run-up 0 -> {speed_max:g} Hz ({coupling}, {solver}): " + (
        f"continuing {path} (a finished run is reused as it is)" if resume else
        "the first segment compiles the solver (about 10 s, kept in the compile cache for "
        "later runs)"))
    start = time.perf_counter()
    # The decoupled approach is a rigid-shell run-up first: its model has no housing, so
    # that `--coupling decoupled --resume` reuses a finished rigid run in --out.
    solved = model if coupling.dynamics is Coupling.COUPLED else eqx.tree_at(
        lambda m: m.housing, model, None, is_leaf=lambda x: x is None)
    with run_errors(resume, _resume_command(path.parent)):
        result = rj.run_up(solved, profile, settings=settings, t_end=t_end, progress=progress,
                           coupling=coupling.dynamics, pin=pin,
                           out=None if resume else path, resume=path if resume else None)
    try:
        summary = summary_and_figures(result, out, coupling, housing, model)
    except KeyboardInterrupt:
        typer.echo(f"interrupted while writing the summary and figures; the run-up in {path} "
                   f"is complete (status {result.status}): write them with: "
                   f"{_resume_command(path.parent)}", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    summary["wall_time_s"] = time.perf_counter() - start
    summary["preset"] = None if config is not None else preset
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    message = result.attr("run_info").get("message", "") if "run_info" in result.data.attrs \
        else ""
    if message and not progress:  # with progress, run_up has printed it
        typer.echo(message, err=result.status != "ok")
    say(f"status {result.status}: wrote {path}, figures and summary.json to {out} "
        f"({summary['wall_time_s']:.0f} s)")
    if result.status != "ok":
        raise typer.Exit(EXIT_STOPPED)


def _resume_command(out):
    import shlex
    import sys

    args = [a for a in sys.argv[1:] if a != "--resume"]
    if not args or args[0] != "run-up":  # not called as the rotorjax command (e.g. tests)
        return f"rotorjax run-up --out {shlex.quote(str(out))} <same options> --resume"
    return "rotorjax " + " ".join(shlex.quote(a) for a in args) + " --resume"
