"""``housing.h5``: the decoupled housing response of a results folder, kept for later.

A decoupled run-up drives the housing with the recorded shell forces
(:func:`rotorjax.housing_response`); the response is written next to ``runup.h5`` so that
it can be listened to (``rotorjax listen``), plotted, exported and compared without
recomputing. The file is netCDF-4 (HDF5, written by xarray's ``h5netcdf`` engine) of
``HousingResponse.to_dataset()``: ``shell_disp`` (time, bearing, axis),
``housing_disp`` (time, point, direction), ``clearance_outer`` (bearing) and
``speed_hz`` (time), all SI.
"""

from pathlib import Path

import jax.numpy as jnp
import xarray as xr

from rotorjax.dynamics.housing_response import HousingResponse
from rotorjax.io.results import ResultFileError

HOUSING_FILE = "housing.h5"
REQUIRED = ("shell_disp", "housing_disp", "clearance_outer")


def write_housing_response(response: HousingResponse, path) -> Path:
    """Write ``response`` to ``path`` (atomically: a temporary file renamed)."""
    path = Path(path)
    tmp = path.with_suffix(path.suffix + ".tmp")
    response.to_dataset().to_netcdf(tmp, engine="h5netcdf")
    tmp.replace(path)
    return path


def read_housing_dataset(path) -> xr.Dataset:
    """The Dataset of a ``housing.h5`` (ResultFileError for anything else)."""
    try:
        with xr.open_dataset(path, engine="h5netcdf") as opened:
            data = opened.load()
    except (OSError, ValueError) as error:
        raise ResultFileError(f"{path}: not a readable housing response ({error})") from None
    missing = [name for name in REQUIRED if name not in data]
    if missing:
        raise ResultFileError(f"{path}: not a housing response (missing {', '.join(missing)})")
    return data


def read_housing_response(path) -> HousingResponse:
    """The :class:`HousingResponse` stored in a ``housing.h5``."""
    data = read_housing_dataset(path)
    return HousingResponse(
        time=jnp.asarray(data["time"].values),
        shell_disp=jnp.asarray(data["shell_disp"].transpose("time", "bearing", "axis").values),
        probe_disp=jnp.asarray(data["housing_disp"].transpose("time", "point",
                                                              "direction").values),
        clearance_outer=jnp.asarray(data["clearance_outer"].values),
        speed_hz=jnp.asarray(data["speed_hz"].values) if "speed_hz" in data else None,
        bearing_names=tuple(str(b) for b in data["bearing"].values),
        probe_names=tuple(str(p) for p in data["point"].values),
    )
