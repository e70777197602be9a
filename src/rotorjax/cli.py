"""Command line interface: ``rotorjax <command>``. Each command is a thin wrapper that
builds a model from a preset, calls the library and writes files; no physics here."""

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

app = typer.Typer(add_completion=False, no_args_is_help=True,
                  help="rotorjax: differentiable nonlinear rotordynamics of turbochargers.")

ROTOR_PRESETS = ("passenger-car",)
COUPLINGS = ("rigid", "decoupled", "coupled")
# Linear stand-in for the floating ring bearings in the modal command: the short-bearing
# film stiffness mu |w| R L^3 / C^3 of the inner film (PHYSICS.md parameter set) is of
# order 1e6 N/m at 1 kHz; the damping is kept light so that every mode stays
# underdamped and shows in the Campbell diagram.
MODAL_BEARING_STIFFNESS = 1.0e6  # N/m, isotropic, both journals
MODAL_BEARING_DAMPING = 30.0  # N s/m
REPORT_SPEEDS_HZ = (0.0, 1000.0, 2000.0, 3500.0)
N_REPORTED_MODES = 8


@app.callback()
def main() -> None:
    """rotorjax command line."""


def _check_preset(preset: str) -> None:
    if preset not in ROTOR_PRESETS:
        raise typer.BadParameter(f"unknown preset {preset!r}; choose from {ROTOR_PRESETS}",
                                 param_hint="--preset")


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
            raise typer.BadParameter(str(error), param_hint="--config") from error
        if with_housing and loaded.housing is None:
            raise typer.BadParameter(f"no housing in {config.name}: add a [housing] table "
                                     "(see rotorjax.io.config) for --coupling decoupled or "
                                     "coupled", param_hint="--coupling")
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
) -> None:
    """Run-up 0 -> speed-max at ramp-rate: result file, figures and summary.json in --out."""
    import time

    import equinox as eqx

    import rotorjax as rj
    from rotorjax.analysis.subsync import classify_subsynchronous
    from rotorjax.analysis.summary import runup_summary

    if coupling not in COUPLINGS:
        raise typer.BadParameter(f"choose from {COUPLINGS}", param_hint="--coupling")
    model, housing, _ = _turbocharger(preset, config, with_housing=coupling != "rigid")
    profile = rj.LinearRamp(0.0, speed_max, speed_max / ramp_rate)
    try:
        settings = rj.SolverSettings(solver=solver, rtol=rtol, atol=atol)
    except ValueError as error:
        raise typer.BadParameter(str(error), param_hint="--solver") from error
    out.mkdir(parents=True, exist_ok=True)
    path = out / "runup.h5"
    if resume and not path.exists():
        raise typer.BadParameter(f"nothing to resume: {path} does not exist", param_hint="--resume")
    start = time.perf_counter()
    # The decoupled approach is a rigid-shell run-up first: its model has no housing, so
    # that `--coupling decoupled --resume` reuses a finished rigid run in --out.
    solved = model if coupling == "coupled" else eqx.tree_at(
        lambda m: m.housing, model, None, is_leaf=lambda x: x is None)
    result = rj.run_up(solved, profile, settings=settings, t_end=t_end, progress=progress,
                       coupling="coupled" if coupling == "coupled" else "rigid",
                       out=None if resume else path, resume=path if resume else None)
    subsync = classify_subsynchronous(result)
    summary = runup_summary(result, subsync)
    summary["coupling"] = coupling
    if coupling != "rigid":
        from rotorjax.analysis.housing_summary import housing_analysis, housing_summary

        response, _, resonances = housing_analysis(
            result, housing, model.housing, subsync, coupling)
        summary |= housing_summary(response, resonances)
        response.plot(out / "housing_shells.png")
        if response.probe_names:
            response.plot(out / "housing_probes.png", kind="probes")
    summary["wall_time_s"] = time.perf_counter() - start
    summary["preset"] = None if config is not None else preset
    rj.plot_runup(result, out / "runup.png")
    subsync.plot(out / "subsynchronous.png")
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    typer.echo(f"status {summary['status']}: wrote {path}, runup.png, subsynchronous.png and "
               f"summary.json to {out} ({summary['wall_time_s']:.0f} s)")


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

    out.mkdir(parents=True, exist_ok=True)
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
    typer.echo(f"wrote {', '.join(map(str, written))} and {out / 'modal.json'}; critical "
               "speeds [Hz]: " + ", ".join(f"{c:.0f}" for c in critical))
    if housing is not None:
        typer.echo("housing modes [Hz]: " + ", ".join(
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
            raise typer.BadParameter(f"no summary.json at {path}", param_hint=name)
        summaries.append(json.loads(file.read_text()))
    try:
        comparison = compare_couplings(*summaries)
    except ValueError as error:
        raise typer.BadParameter(str(error)) from error
    table = comparison_markdown(comparison)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "comparison.json").write_text(json.dumps(comparison, indent=2))
        (out / "comparison.md").write_text(table)
    typer.echo(table)
