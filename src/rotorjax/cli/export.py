"""``rotorjax export``: a results folder's channels as netCDF or zarr."""

from pathlib import Path
from typing import Annotated

import typer

from rotorjax.cli.application import EXIT_WRITE_FAILED, fail, say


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
