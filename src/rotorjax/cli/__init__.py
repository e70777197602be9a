"""Command line interface: ``rotorjax <command>``. Each command is a thin wrapper that
builds a model from a preset, calls the library and writes files; no physics here.


Exit codes (README "Exit codes"): 0 complete, 1 results could not be written (disk full),
2 bad input (one line "Error: ..."), 3 run stopped early (contact, max steps, step size
collapse, non-finite state), 130 interrupted (Ctrl-C; resume with --resume)."""

import contextlib
import json
import math
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

# Plain (not rich) error output: every user error is the one line "Error: ..." after usage.
app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  pretty_exceptions_enable=False,
                  help="rotorjax: differentiable nonlinear rotordynamics of turbochargers.")

EXIT_WRITE_FAILED, EXIT_BAD_INPUT, EXIT_STOPPED, EXIT_INTERRUPTED = 1, 2, 3, 130
LOCK_FILE = ".rotorjax.lock"

ROTOR_PRESETS = ("passenger-car",)
COUPLINGS = ("rigid", "decoupled", "coupled")
# Linear stand-in for the floating ring bearings in the modal command: the short-bearing
# film stiffness mu |w| R L^3 / C^3 of the inner film (docs/physics.md parameter set) is of
# order 1e6 N/m at 1 kHz; the damping is kept light so that every mode stays
# underdamped and shows in the Campbell diagram.
MODAL_BEARING_STIFFNESS = 1.0e6  # N/m, isotropic, both journals
MODAL_BEARING_DAMPING = 30.0  # N s/m
REPORT_SPEEDS_HZ = (0.0, 1000.0, 2000.0, 3500.0)
N_REPORTED_MODES = 8
_OUTPUT = {"quiet": False}


def say(message: str) -> None:
    """A progress or result message on stderr, unless ``rotorjax --quiet`` (errors and stop
    messages are printed either way)."""
    if not _OUTPUT["quiet"]:
        typer.echo(message, err=True)


@app.callback()
def main(
    compile_cache: Annotated[bool, typer.Option(
        help="keep compiled solves between runs (JAX's persistent cache in "
             "ROTORJAX_CACHE_DIR, default ~/.cache/rotorjax/jax)")] = True,
    quiet: Annotated[bool, typer.Option(
        "--quiet", "-q", help="print nothing but errors and stop messages (no progress bar, "
                              "no step messages)")] = False,
) -> None:
    """rotorjax command line."""
    _OUTPUT["quiet"] = quiet
    if compile_cache:
        from rotorjax._runtime import enable_compilation_cache

        try:
            enable_compilation_cache()
        except OSError as error:  # an unwritable cache folder only costs compile time
            say(f"Warning: compilation cache off ({error})")


def fail(message: str, code: int = EXIT_BAD_INPUT):
    """End the command with the one line ``Error: message`` and exit ``code``."""
    typer.echo(f"Error: {message}", err=True)
    raise typer.Exit(code)

@contextlib.contextmanager
def run_errors(resume: bool, continue_with: str):
    """A run's errors as one line and their exit code (README, "Exit codes"): Ctrl-C
    (130, where it stopped and ``continue_with``), a refused run or a locked output (2),
    a failed write (1, free space then ``continue_with``)."""
    from rotorjax.dynamics.recorder import RecorderError
    from rotorjax.dynamics.runup import RunUpError, RunUpInterrupted
    from rotorjax.io.lock import LockedError

    try:
        yield
    except RunUpInterrupted as stop:
        typer.echo(f"{stop.message}; continue with: {continue_with}", err=True)
        raise typer.Exit(EXIT_INTERRUPTED) from None
    except (RunUpError, LockedError) as error:
        fail(f"--resume: {error}" if resume else str(error))
    except RecorderError as error:
        fail(f"{error}; free space, then continue with: {continue_with}", EXIT_WRITE_FAILED)


def _check_preset(preset: str) -> None:
    if preset not in ROTOR_PRESETS:
        fail(f"--preset: unknown preset {preset!r}; choose from {', '.join(ROTOR_PRESETS)}")


def _positive_finite(value, flag, unit=""):
    if not (math.isfinite(value) and value > 0):
        fail(f"{flag}: must be a finite number > 0{unit}, got {value}")


def check_run_flags(speed_max, ramp_rate, rtol, atol, t_end):
    """The ramp, tolerance and end-time flags of run-up and sweep: positive and finite."""
    _positive_finite(speed_max, "--speed-max", " Hz")
    _positive_finite(ramp_rate, "--ramp-rate", " Hz/s")
    _positive_finite(rtol, "--rtol")
    _positive_finite(atol, "--atol")
    if t_end is not None:
        _positive_finite(t_end, "--t-end", " s")


def _output_folder(out: Path):
    """``out`` as a writable folder, locked for this process (the lock is returned)."""
    from rotorjax.io.lock import LockedError, OutputLock

    _make_folder(out)
    try:
        return OutputLock(out / LOCK_FILE, f"--out {out}").acquire()
    except LockedError as error:
        fail(f"--out: {error}")
    except OSError as error:
        fail(f"--out: cannot write into {out}: {error.strerror or error}")


def _make_folder(out: Path) -> None:
    if out.exists() and not out.is_dir():
        fail(f"--out: {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        fail(f"--out: cannot create {out}: {error.strerror or error}")


def _preset_housing():
    """The preset's unreduced housing and its mass [kg]."""
    from rotorjax.model.housing_frame import (
        HousingFrameParams,
        housing_frame_mass,
        passenger_car_housing,
    )

    return passenger_car_housing(), float(housing_frame_mass(HousingFrameParams()))


def _turbocharger(preset: str, config: Path | None, with_housing: bool = False):
    """``(model, housing, housing_mass_kg)`` of ``--config`` or ``--preset``
    (``rotorjax.io.config.ModelFile``): ``housing`` unreduced (None without one),
    ``model.housing`` its reduction. ``with_housing``: the preset gets its housing, and a
    model file must have one (a model file keeps its housing either way)."""
    from rotorjax.io.config import ConfigError, ModelFile, load_model_file

    if config is not None:
        try:
            loaded = load_model_file(config)
        except (ConfigError, OSError) as error:
            fail(f"--config: {error}")
        if with_housing and loaded.housing is None:
            fail(f"--coupling: no housing in {config.name}: add a [housing] table (see "
                 "rotorjax.io.config) for --coupling decoupled or coupled")
        return loaded
    from rotorjax.presets import passenger_car

    _check_preset(preset)
    return ModelFile(passenger_car(housing=with_housing),
                     *(_preset_housing() if with_housing else (None, None)))


@app.command("run-up")
def run_up_command(
    preset: Annotated[str, typer.Option(help=f"model preset, one of {ROTOR_PRESETS}")] = (
        "passenger-car"
    ),
    config: Annotated[Path | None, typer.Option(help="model TOML file (instead of --preset)",
                                                exists=True, dir_okay=False)] = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results"),
    coupling: Annotated[str, typer.Option(
        help="rigid (rigid bearing shells), decoupled (their film forces then drive the "
             "housing), coupled (rotor and housing in one ODE)")] = "rigid",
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
        help="run on one CPU core (2-2.5x faster than letting XLA's threads migrate "
             "between cores; docs/numerics.md)")] = True,
    threshold: Annotated[bool, typer.Option(
        help="add the tolerance-free Sub 1 threshold (Floquet stability of the synchronous "
             "orbit, about 1 minute on the preset) to summary.json")] = False,
) -> None:
    """Run-up 0 -> speed-max at ramp-rate: result file, figures and summary.json in --out.

    Exit codes: 0 complete, 1 results could not be written, 2 bad input, 3 stopped early
    (contact, ...), 130 interrupted (continue with --resume)."""
    if coupling not in COUPLINGS:
        fail(f"--coupling: choose from {', '.join(COUPLINGS)}, got {coupling!r}")
    check_run_flags(speed_max, ramp_rate, rtol, atol, t_end)
    path = out / "runup.h5"
    if resume:
        _check_resumable(path)
    lock = _output_folder(out)
    progress = progress and not _OUTPUT["quiet"]
    from rotorjax._runtime import one_core
    try:
        with one_core() if pin else contextlib.nullcontext():
            _run_up(preset, config, out, path, coupling, speed_max, ramp_rate, t_end,
                    solver, rtol, atol, resume, progress)
        if threshold:
            _add_threshold(out / "summary.json", preset, config, coupling, speed_max)
    finally:
        lock.release()


def _add_threshold(summary_path, preset, config, coupling, speed_max):
    from rotorjax.analysis.summary import synchronous_threshold_for_summary

    model = _turbocharger(preset, config, with_housing=coupling == "coupled")[0]
    summary = json.loads(summary_path.read_text())
    summary |= synchronous_threshold_for_summary(
        model, speed_max, "coupled" if coupling == "coupled" else "rigid")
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


def _run_up(preset, config, out, path, coupling, speed_max, ramp_rate, t_end, solver, rtol,
            atol, resume, progress):
    import time

    import equinox as eqx

    import rotorjax as rj

    try:
        settings = rj.SolverSettings(solver=solver, rtol=rtol, atol=atol)
    except ValueError as error:
        fail(f"--solver: {error}")
    say("building the model" + (" and reducing the housing" if coupling != "rigid" else ""))
    try:
        model, housing, _ = _turbocharger(preset, config, with_housing=coupling != "rigid")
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
    solved = model if coupling == "coupled" else eqx.tree_at(
        lambda m: m.housing, model, None, is_leaf=lambda x: x is None)
    with run_errors(resume, _resume_command(path.parent)):
        result = rj.run_up(solved, profile, settings=settings, t_end=t_end, progress=progress,
                           coupling="coupled" if coupling == "coupled" else "rigid",
                           out=None if resume else path, resume=path if resume else None)
    try:
        summary = _summary_and_figures(result, out, coupling, housing, model)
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


def _summary_and_figures(result, out, coupling, housing, model) -> dict:
    """summary.json's content and the figures; what exists is always summarised, also
    when the run stopped too early for the analyses (``analysis_error`` says why)."""
    import rotorjax as rj
    from rotorjax.analysis.subsync import classify_subsynchronous
    from rotorjax.analysis.summary import runup_summary

    info = result.attr("run_info") if "run_info" in result.data.attrs else {}
    try:
        say("analysis: waterfalls and Sub 1/2/3")
        subsync = classify_subsynchronous(result)
        summary = runup_summary(result, subsync)
        summary["coupling"] = coupling
        response, modes_hz = None, ()
        if coupling != "rigid":
            from rotorjax.analysis.housing_summary import housing_analysis, housing_summary

            say("housing response: " + ("the recorded shell forces drive the housing"
                                        if coupling == "decoupled" else "from the coupled run")
                + ", resonance peaks")
            response, labels, resonances = housing_analysis(
                result, housing, model.housing, subsync, coupling)
            modes_hz = labels.frequencies_hz
            summary |= housing_summary(response, resonances)
            say("figures: housing_shells.png, housing_probes.png")
            if coupling == "decoupled":  # kept for listen / export / plots (coupled: in runup.h5)
                from rotorjax.io.housing_file import HOUSING_FILE, write_housing_response

                write_housing_response(response, out / HOUSING_FILE)
            response.plot(out / "housing_shells.png")
            if response.probe_names:
                response.plot(out / "housing_probes.png", kind="probes")
        say("figures: runup.png, subsynchronous.png, orders.png")
        rj.plot_runup(result, out / "runup.png")
        subsync.plot(out / "subsynchronous.png")
        summary |= _order_tracks(result, subsync, response, modes_hz, out / "orders.png")
    except Exception as error:  # noqa: BLE001 -- a run too short or broken to analyse
        data = result.data
        speed = data["speed_hz"].values
        summary = {
            "rotorjax_version": rj.__version__, "status": result.status,
            "message": info.get("message", ""), "coupling": coupling,
            "n_samples": int(data.sizes["time"]),
            "t_end_s": float(data["time"].values[-1]) if data.sizes["time"] else None,
            "speed_hz_max": float(np.nanmax(speed)) if speed.size else None,
            "n_steps": info.get("num_steps"), "n_rejected_steps": info.get("num_rejected"),
            "analysis_error": f"{type(error).__name__}: {error}",
        }
    return summary


def _order_tracks(result, subsync, response, modes_hz, path) -> dict:
    """summary.json's ``order_tracks`` and their figure at ``path``; where they cannot be
    computed, ``order_tracks_error`` says why and the rest of the summary stays."""
    import rotorjax as rj

    try:
        tracks = rj.order_tracks(result, subsync, response, housing_modes_hz=modes_hz)
        tracks.plot(path, waterfall=rj.waterfall(result, "probe_disp"))
    except Exception as error:  # noqa: BLE001 -- e.g. a run with no whirl channel to read
        return {"order_tracks_error": f"{type(error).__name__}: {error}"}
    return {"order_tracks": tracks.as_dict()}


def _housing_modes(housing, mass_kg, path) -> dict:
    """The housing's modes: their figure at ``path`` (paper Fig. 2) and modal.json entry.

    Damped natural frequencies (``rotorjax.modal_analysis``), each mode labelled by
    ``rotorjax.label_housing_modes`` (which section moves most, in or out of phase).
    """
    import rotorjax as rj

    result = rj.modal_analysis(housing)
    labels = rj.label_housing_modes(housing, result)
    rj.plot_housing_modes(housing, result, path)
    return {"mass_kg": mass_kg, "n_dof": housing.n_dof,
            "damping_ratio": float(housing.damping_ratio),
            "modes": labels.table(min(N_REPORTED_MODES, len(labels.name)))}


@app.command()
def modal(
    preset: Annotated[str, typer.Option(help=f"model preset, one of {ROTOR_PRESETS}")] = (
        "passenger-car"
    ),
    config: Annotated[Path | None, typer.Option(help="model TOML file (instead of --preset)",
                                                exists=True, dir_okay=False)] = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results"),
    n_speeds: Annotated[int, typer.Option(min=2, help="speeds in the Campbell diagram")] = 101,
    max_speed_hz: Annotated[float, typer.Option(min=1.0, help="top rotor speed [Hz]")] = 3500.0,
) -> None:
    """Campbell diagram of the rotor on linear journal bearings (campbell.png) and, where the
    model has a housing, the housing's modes (housing_modes.png); both in modal.json."""
    import rotorjax as rj

    _make_folder(out)
    model, housing, housing_mass = _turbocharger(preset, config)
    if config is None:  # the preset always has its housing; its modes need no reduction
        housing, housing_mass = _preset_housing()
    rotor = model.rotor
    bearing_nodes = tuple(b.node for b in model.bearings)
    supports = [rj.LinearBearing(node=k, kxx=MODAL_BEARING_STIFFNESS, kyy=MODAL_BEARING_STIFFNESS,
                                 cxx=MODAL_BEARING_DAMPING, cyy=MODAL_BEARING_DAMPING)
                for k in bearing_nodes]
    reported = [s for s in REPORT_SPEEDS_HZ if s <= max_speed_hz]
    speeds = np.unique(np.concatenate([np.linspace(0.0, max_speed_hz, n_speeds), reported]))
    result = rj.campbell(rotor, speeds, supports)

    result.plot(out / "campbell.png")
    critical, whirl, _ = result.critical_speeds()
    rows = [int(np.flatnonzero(speeds == s)[0]) for s in reported]
    summary = {
        "preset": None if config is not None else preset,
        "rotor": {"n_nodes": rotor.n_nodes, "n_dof": rotor.n_dof, "mass_kg": float(rotor.mass)},
        "bearings": {"nodes": list(bearing_nodes), "stiffness_N_per_m": MODAL_BEARING_STIFFNESS,
                     "damping_N_s_per_m": MODAL_BEARING_DAMPING},
        "modes": [
            {
                "speed_hz": float(speeds[r]),
                "frequencies_hz": np.asarray(result.frequencies_hz)[r, :N_REPORTED_MODES].tolist(),
                "whirl": result.whirl[r, :N_REPORTED_MODES].tolist(),
                "log_dec": np.asarray(result.log_dec)[r, :N_REPORTED_MODES].tolist(),
            }
            for r in rows
        ],
        "critical_speeds_hz": critical.tolist(),
        "critical_whirl": ["forward" if w > 0 else "backward" for w in whirl],
    }
    written = [out / "campbell.png"]
    if housing is not None:
        summary["housing"] = _housing_modes(housing, housing_mass, out / "housing_modes.png")
        written.append(out / "housing_modes.png")
    (out / "modal.json").write_text(json.dumps(summary, indent=2))
    say(f"wrote {', '.join(map(str, written))} and {out / 'modal.json'}; critical "
        "speeds [Hz]: " + ", ".join(f"{c:.0f}" for c in critical))
    if housing is not None:
        say("housing modes [Hz]: " + ", ".join(
            f"{m['name']} {m['frequency_hz']:.0f}" for m in summary["housing"]["modes"]))


@app.command()
def compare(
    decoupled: Annotated[Path, typer.Argument(
        help="output folder (or summary.json) of a --coupling decoupled run-up")],
    coupled: Annotated[Path, typer.Argument(
        help="output folder (or summary.json) of a --coupling coupled run-up")],
    out: Annotated[Path | None, typer.Option(
        help="write comparison.json and comparison.md into this folder")] = None,
) -> None:
    """Decoupled vs coupled: housing resonance peaks and rotor numbers side by side."""
    from rotorjax.analysis.coupling_comparison import compare_couplings, comparison_markdown

    summaries = []
    for name, path in (("DECOUPLED", decoupled), ("COUPLED", coupled)):
        file = path / "summary.json" if path.is_dir() else path
        if not file.is_file():
            fail(f"{name}: no summary.json at {path}")
        try:
            summary = json.loads(file.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as error:
            fail(f"{name}: {file} is not a run-up summary (not JSON: {error})")
        if not isinstance(summary, dict):
            fail(f"{name}: {file} is not a run-up summary (not a JSON object)")
        summaries.append(summary)
    try:
        comparison = compare_couplings(*summaries)
        table = comparison_markdown(comparison)
    except (ValueError, KeyError, TypeError) as error:
        fail(f"cannot compare {decoupled} and {coupled}: {type(error).__name__}: {error}")
    if out is not None:
        _make_folder(out)
        (out / "comparison.json").write_text(json.dumps(comparison, indent=2))
        (out / "comparison.md").write_text(table)
    typer.echo(table)


@app.command("export")
def export_command(
    folder: Annotated[Path, typer.Argument(help="results folder of a run-up (its runup.h5)")],
    format: Annotated[str, typer.Option(help="netcdf (netCDF-4, h5netcdf) or zarr")] = "netcdf",
    out: Annotated[Path | None, typer.Option(
        help="file (netcdf) or folder (zarr) to write; default DIR/runup.nc or DIR/runup.zarr")
    ] = None,
) -> None:
    """Every channel of a results folder (and its housing.h5) as netCDF or zarr, with units,
    long names and the model and run description as attributes."""
    from rotorjax.io.export import ExportError, export_results

    try:
        path = export_results(folder, format, out)
    except ExportError as error:
        fail(str(error))
    except OSError as error:
        fail(f"--out: cannot write {out}: {error.strerror or error}", EXIT_WRITE_FAILED)
    say(f"wrote {path}")


@app.command()
def listen(
    folder: Annotated[Path, typer.Argument(help="results folder of a decoupled or coupled "
                                                "run-up (or any run-up, for rotor probes)")],
    out: Annotated[Path | None, typer.Option(help="WAV file to write (default DIR/runup.wav)")
                   ] = None,
    channel: Annotated[str | None, typer.Option(
        help="housing:<point>:<x|y|z> (default: the first, compressor-side point in x), "
             "shell:<bearing>:<x|y> or probe:<probe>:<x|y>")] = None,
    rate: Annotated[int, typer.Option(help="sample rate, 44100 or 48000 Hz")] = 44100,
    quantity: Annotated[str, typer.Option(
        help="acceleration, velocity or displacement")] = "acceleration",
) -> None:
    """The run-up as sound: a channel's acceleration over the run's real duration, resampled
    to an audio rate and normalised, as a 16-bit WAV file."""
    from rotorjax.io.audio import listen as write_clip
    from rotorjax.io.results import ResultFileError

    if not folder.is_dir():
        fail(f"FOLDER: {folder} is not a folder")
    out = folder / "runup.wav" if out is None else out
    try:
        clip = write_clip(folder, out, channel, rate=rate, quantity=quantity)
    except (ResultFileError, ValueError) as error:
        fail(str(error))
    except OSError as error:
        fail(f"--out: cannot write {out}: {error.strerror or error}", EXIT_WRITE_FAILED)
    say(f"wrote {out}: {clip.channel} {clip.quantity}, {clip.duration_s:.2f} s at "
        f"{clip.rate} Hz (full scale {clip.scale:.3g} {clip.unit})")
# Registered last: the sweep command's module uses the helpers above.
from rotorjax.cli.sweep import sweep_command  # noqa: E402

app.command("sweep")(sweep_command)
