"""``rotorjax modal``: the Campbell diagram of the rotor on linear journal bearings and
the housing's modes, as figures and modal.json."""

import json
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from rotorjax.cli.application import say
from rotorjax.cli.inputs import ROTOR_PRESETS, make_folder, preset_housing, turbocharger

# Linear stand-in for the floating ring bearings in the modal command: the short-bearing
# film stiffness mu |w| R L^3 / C^3 of the inner film (docs/physics.md parameter set) is of
# order 1e6 N/m at 1 kHz; the damping is kept light so that every mode stays
# underdamped and shows in the Campbell diagram.
MODAL_BEARING_STIFFNESS = 1.0e6  # N/m, isotropic, both journals
MODAL_BEARING_DAMPING = 30.0  # N s/m
REPORT_SPEEDS_HZ = (0.0, 1000.0, 2000.0, 3500.0)
N_REPORTED_MODES = 8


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

    make_folder(out)
    model, housing, housing_mass = turbocharger(preset, config)
    if config is None:  # the preset always has its housing; its modes need no reduction
        housing, housing_mass = preset_housing()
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
