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


def _rotor_and_bearing_nodes(preset: str):
    from rotorjax.presets import REFERENCE_ROTOR_NODES, reference_rotor

    if preset not in ROTOR_PRESETS:
        raise typer.BadParameter(f"unknown preset {preset!r}; choose from {ROTOR_PRESETS}",
                                 param_hint="--preset")
    nodes = REFERENCE_ROTOR_NODES
    return reference_rotor(), (nodes.compressor_bearing, nodes.turbine_bearing)


@app.command()
def modal(
    preset: Annotated[str, typer.Option(help=f"rotor preset, one of {ROTOR_PRESETS}")] = (
        "passenger-car"
    ),
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results"),
    n_speeds: Annotated[int, typer.Option(min=2, help="speeds in the Campbell diagram")] = 101,
    max_speed_hz: Annotated[float, typer.Option(min=1.0, help="top rotor speed [Hz]")] = 3500.0,
) -> None:
    """Campbell diagram of the rotor on linear journal bearings: campbell.png, modal.json."""
    import rotorjax as rj

    rotor, bearing_nodes = _rotor_and_bearing_nodes(preset)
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
        "preset": preset,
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
    (out / "modal.json").write_text(json.dumps(summary, indent=2))
    typer.echo(f"wrote {out / 'campbell.png'} and {out / 'modal.json'}; critical speeds [Hz]: "
               + ", ".join(f"{c:.0f}" for c in critical))
