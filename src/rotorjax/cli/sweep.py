"""``rotorjax sweep``: run-ups over a parameter grid, on this process or a Dask cluster.

A thin wrapper (registered by rotorjax.cli): it reads ``--param PATH=START:STOP:N``
(or ``PATH=V1,V2,...``) and ``--sweep-file``, builds the preset or ``--config`` model
(and, for ``--coupling decoupled`` or a coupled sweep over housing fields, its housing
design: the preset's frame or the
model file's ``[housing]``), calls :func:`rotorjax.sweep` and writes the figures
(rotorjax.plots.sweep).
"""

import math
import tomllib
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from rotorjax.cli.application import fail, run_errors
from rotorjax.cli.inputs import ROTOR_PRESETS, check_run_flags
from rotorjax.cli.inputs import output_folder as _output_folder
from rotorjax.cli.inputs import turbocharger as _turbocharger
from rotorjax.dynamics.coupling import Coupling


def parse_values(text: str, where: str) -> list[float]:
    """``START:STOP:N`` (N values from START to STOP, both included) or ``V1,V2,...``."""
    try:
        if ":" in text:
            start, stop, n = text.split(":")
            n = int(n)
            if n < 1:
                raise ValueError("N must be >= 1")
            values = np.linspace(float(start), float(stop), n).tolist()
        else:
            values = [float(v) for v in text.split(",")]
    except ValueError as error:
        fail(f"{where}: cannot read {text!r} ({error}); give START:STOP:N or V1,V2,...")
    if not all(math.isfinite(v) for v in values):
        fail(f"{where}: values must be finite, got {text!r}")
    return values


def parse_param(text: str) -> tuple[str, list[float]]:
    path, sep, values = text.partition("=")
    if not sep or not path.strip():
        fail(f"--param: expected PATH=START:STOP:N or PATH=V1,V2,..., got {text!r}")
    return path.strip(), parse_values(values.strip(), f"--param {path.strip()}")


def read_sweep_file(path: Path) -> tuple[dict, bool]:
    """A sweep file (TOML): ``grid = true|false`` (optional) and a table ``[parameters]``
    of ``PATH = [values]`` or ``PATH = "START:STOP:N"`` (quote paths with brackets:
    ``"bearings[0].inner.clearance" = [...]``)."""
    try:
        table = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        fail(f"--sweep-file: cannot read {path}: {error}")
    unknown = [k for k in table if k not in ("parameters", "grid")]
    if unknown:
        fail(f"--sweep-file: unknown key {unknown[0]!r} in {path.name}; allowed: parameters, "
             "grid")
    params = table.get("parameters")
    if not isinstance(params, dict) or not params:
        fail(f"--sweep-file: {path.name} needs a [parameters] table of PATH = values")
    parameters = {}
    for key, value in params.items():
        where = f"--sweep-file parameters.{key}"
        if isinstance(value, dict):
            fail(f"{where}: quote a path with dots (\"bearings.inner.clearance\" = ...), "
                 "or give a list of values or \"START:STOP:N\"")
        if isinstance(value, str):
            parameters[key] = parse_values(value, where)
        elif isinstance(value, list) and value and all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in value):
            parameters[key] = [float(v) for v in value]
        else:
            fail(f"{where}: give a list of numbers or \"START:STOP:N\", got {value!r}")
    grid = table.get("grid", True)
    if not isinstance(grid, bool):
        fail(f"--sweep-file: grid must be true or false, got {grid!r}")
    return parameters, grid


def _client(workers, scheduler):
    """A Dask client: a LocalCluster of ``workers`` single-threaded processes, or the
    scheduler at ``scheduler``; None for neither."""
    if workers is None and scheduler is None:
        return None, None
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        fail("--workers/--scheduler: needs dask[distributed] (pip install 'dask[distributed]')")
    if workers is not None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=None)
        return Client(cluster), cluster
    try:
        return Client(scheduler, timeout="20s"), None
    except (OSError, TimeoutError, ValueError) as error:
        fail(f"--scheduler: cannot connect to {scheduler}: {error}")


def _model_and_source(preset, config, coupling, housing_fields=False):
    """The model of ``--preset`` or ``--config`` and, for ``--coupling decoupled`` (or
    ``coupled`` over housing fields, ``housing_fields``), what its housing is made from
    (the preset's frame, or the model file's ``[housing]``, which it must have); None
    otherwise."""
    import rotorjax as rj

    design = coupling is Coupling.DECOUPLED or (coupling is Coupling.COUPLED and housing_fields)
    # with a design, the run-ups need no reduced housing of the model (the preset is built
    # without it: decoupled runs rigid shells, coupled reduces each member's own)
    if config is None or coupling is Coupling.RIGID:
        model = _turbocharger(preset, config,
                              with_housing=coupling is Coupling.COUPLED and not design)[0]
        return model, rj.HousingSource(params=rj.HousingFrameParams()) if design else None
    from rotorjax.io.config import ConfigError, load_model_file_and_source

    try:
        loaded, source = load_model_file_and_source(config)
    except (ConfigError, OSError) as error:
        fail(f"--config: {error}")
    if loaded.housing is None:
        fail(f"--coupling: no housing in {config.name}: add a [housing] table (see "
             "rotorjax.io.config) for --coupling decoupled or coupled")
    return loaded.model, source if design else None


def sweep_command(
    param: Annotated[list[str] | None, typer.Option(
        help="PATH=START:STOP:N or PATH=V1,V2,... (repeat for a grid); paths as in model "
             "files, e.g. bearings.inner.clearance, bearings[0].outer.clearance, "
             "rotor.unbalances[1].mass_radius; with --coupling decoupled or coupled also "
             "housing design fields, e.g. housing.params.neck_width_x")] = None,
    preset: Annotated[str, typer.Option(help=f"model preset, one of {ROTOR_PRESETS}")] = (
        "passenger-car"
    ),
    config: Annotated[Path | None, typer.Option(help="model TOML file (instead of --preset)",
                                                exists=True, dir_okay=False)] = None,
    sweep_file: Annotated[Path | None, typer.Option(
        help="TOML file with a [parameters] table (PATH = [values] or \"START:STOP:N\") and "
             "grid = true|false", exists=True, dir_okay=False)] = None,
    points: Annotated[bool, typer.Option(
        help="one member per position of the --param lists (all of one length) instead "
             "of their grid")] = False,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("sweep"),
    coupling: Annotated[str, typer.Option(
        help="rigid (rigid bearing shells), decoupled (their film forces then drive the "
             "housing, one run-up per distinct non-housing member; housing.* parameters "
             "allowed), coupled (rotor and housing in one ODE; housing.* parameters "
             "allowed, every member keeping the base design's number of housing "
             "modes)")] = Coupling.RIGID.value,
    speed_max: Annotated[float, typer.Option(help="top rotor speed of the ramp [Hz]")] = 3500.0,
    ramp_rate: Annotated[float, typer.Option(help="run-up rate [Hz/s]")] = 350.0,
    t_end: Annotated[float | None, typer.Option(help="stop at this time [s]")] = None,
    solver: Annotated[str, typer.Option(help="solver: Rodas5P, Rodas4, Kvaerno5, ...")] = (
        "Rodas5P"
    ),
    rtol: Annotated[float, typer.Option(help="relative tolerance (scaled state)")] = 1e-6,
    atol: Annotated[float, typer.Option(help="absolute tolerance (scaled state)")] = 1e-8,
    batch_size: Annotated[int | None, typer.Option(
        min=1, help="members per vmapped batch (default: all; with Dask, one batch per "
                    "worker)")] = None,
    workers: Annotated[int | None, typer.Option(
        min=1, help="run the batches on a local Dask cluster of N worker processes")] = None,
    scheduler: Annotated[str | None, typer.Option(
        help="run the batches on the Dask cluster of this scheduler (tcp://host:port); "
             "--out must be a folder every worker can write")] = None,
    resume: Annotated[bool, typer.Option(help="continue the interrupted sweep in --out")] = (
        False
    ),
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
    pin: Annotated[bool, typer.Option(
        help="in this process, step on one CPU core after each batch's first segment "
             "(which compiles with every core; not with --workers or --scheduler)")] = True,
) -> None:
    """Run-ups over a parameter grid: members/*.h5 (decoupled: runups/*.h5, shared by
    the members that differ only in the housing), summary.json (decoupled: with each
    member's housing peaks), stability.nc and the figures stability_map.png, onsets.png,
    sub2_band.png in --out.

    Exit codes: 0 done (a member that stopped early, e.g. by film contact, is a result:
    its status is in summary.json), 1 results could not be written, 2 bad input,
    130 interrupted (continue with --resume)."""
    import rotorjax as rj
    from rotorjax.io.sweeps import check_sweep_parameters, parameter_values
    from rotorjax.model.parameter_paths import is_housing_path
    from rotorjax.plots.sweep import plot_sweep

    if workers is not None and scheduler is not None:
        fail("--workers/--scheduler: give one of them, not both")
    parameters, grid = read_sweep_file(sweep_file) if sweep_file is not None else ({}, True)
    for text in param or []:
        path, values = parse_param(text)
        if path in parameters:
            fail(f"--param: {path} given twice")
        parameters[path] = values
    if not parameters:
        fail("--param: give at least one PATH=START:STOP:N (or --sweep-file)")
    grid = grid and not points
    check_run_flags(speed_max, ramp_rate, rtol, atol, t_end)
    try:
        settings = rj.SolverSettings(solver=solver, rtol=rtol, atol=atol)
    except ValueError as error:
        fail(f"--solver: {error}")
    try:
        coupling = Coupling.parse(coupling, "--coupling")
    except ValueError as error:
        fail(str(error))
    housing_fields = any(is_housing_path(p) for p in parameters)
    model, design = _model_and_source(preset, config, coupling, housing_fields)
    try:
        paths, values = parameter_values(parameters, grid)
        check_sweep_parameters(model, paths, values, coupling, design)
    except ValueError as error:  # includes ParameterPathError
        hint = (" (--coupling decoupled or coupled)" if "coupling='decoupled'" in str(error)
                else "")
        fail(f"--param: {error}{hint}")
    lock = _output_folder(out)
    client, cluster = None, None
    try:
        client, cluster = _client(workers, scheduler)
        if client is not None and batch_size is None:
            n_workers = max(1, len(client.scheduler_info()["workers"]))
            batch_size = -(-len(values) // n_workers)
        profile = rj.LinearRamp(0.0, speed_max, speed_max / ramp_rate)
        with run_errors(resume, "the same command and --resume"):
            result = rj.sweep(model, parameters, profile, t_end=t_end, grid=grid,
                              settings=settings, coupling=coupling, housing=design, out=out,
                              resume=resume, progress=progress, batch_size=batch_size,
                              client=client, pin=pin)
        plot_sweep(result, out)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
        lock.release()
    counts = ", ".join(f"{result.status.count(s)} {s}" for s in dict.fromkeys(result.status))
    runups = "" if result.runups is None else f", {len(set(result.runups))} run-ups"
    typer.echo(f"{len(result)} members ({counts}{runups}): wrote {out / 'summary.json'}, "
               f"{out / 'stability.nc'}, {out / 'members'} and the figures to {out}")
