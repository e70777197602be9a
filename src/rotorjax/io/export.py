"""Export a results folder to netCDF or zarr: every channel labelled, readable anywhere.

The run-up Dataset (docs/results.md) is written by xarray (``to_netcdf`` with the
``h5netcdf`` engine, or ``to_zarr``), with two attributes on every variable and
coordinate, ``units`` (SI, or ``"1"`` for a ratio) and ``long_name``, and the run's
metadata as global attributes: ``model``, ``solver``, ``run_info`` (JSON strings, as in
``runup.h5``), ``status``, ``coupling`` and ``rotorjax_version``. A decoupled folder's
housing response (``housing.h5``, :mod:`rotorjax.io.housing_file`) is added as the
variables ``housing_shell_disp`` and ``housing_point_disp`` on the run-up's time axis.
"""

import json
from pathlib import Path

import numpy as np
import xarray as xr

from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.recorder import CHANNELS

FORMATS = {"netcdf": ".nc", "zarr": ".zarr"}

CHANNEL_ATTRS = {
    "time": ("s", "sample time"),
    "bearing": ("", "bearing name"),
    "axis": ("", "lateral axis (x horizontal, y up)"),
    "probe": ("", "rotor probe name"),
    "housing_probe": ("", "housing measurement point (coupled runs)"),
    "housing_point": ("", "housing measurement point"),
    "direction": ("", "housing direction"),
    "state": ("", "index of the scaled ODE state"),
    **{name: (channel.units, channel.long_name) for name, channel in CHANNELS.items()},
    "clearance_inner": ("m", "inner film radial clearance C_i"),
    "clearance_outer": ("m", "outer film radial clearance C_o"),
    "final_state": ("1", "scaled ODE state at the last sample"),
    "housing_shell_disp": ("m", "bearing shell displacement of the decoupled housing response"),
    "housing_point_disp": ("m", "housing measurement point displacement (decoupled response)"),
}
"""``(units, long_name)`` of each variable and coordinate (docs/results.md)."""


class ExportError(ValueError):
    """A folder or format that cannot be exported (one line for the CLI)."""


def labelled(data: xr.Dataset) -> xr.Dataset:
    """``data`` with ``units`` and ``long_name`` on every variable and coordinate it knows
    (:data:`CHANNEL_ATTRS`); names it does not know keep their attributes."""
    data = data.copy()
    for name in [*data.data_vars, *data.coords]:
        if name in CHANNEL_ATTRS:
            units, long_name = CHANNEL_ATTRS[name]
            attrs = {"long_name": long_name} | ({"units": units} if units else {})
            data[name].attrs = {**data[name].attrs, **attrs}
    return data


def with_housing(data: xr.Dataset, housing: xr.Dataset) -> xr.Dataset:
    """The run-up ``data`` with a decoupled housing response (``HousingResponse.to_dataset``)
    on the same time axis, as ``housing_shell_disp`` and ``housing_point_disp``."""
    if housing.sizes["time"] != data.sizes["time"] or not np.allclose(
            housing["time"].values, data["time"].values, rtol=0, atol=1e-12):
        raise ExportError("housing.h5: its time axis is not the run-up's (a response of "
                          "another run?)")
    extra = xr.Dataset(
        {"housing_shell_disp": (("time", "bearing", "axis"), housing["shell_disp"].values),
         "housing_point_disp": (("time", "housing_point", "direction"),
                                housing["housing_disp"].values)},
        coords={"housing_point": [str(p) for p in housing["point"].values]})
    return data.assign(extra.data_vars).assign_coords(extra.coords)


def export_dataset(result, housing: xr.Dataset | None = None) -> xr.Dataset:
    """The Dataset written by :func:`export_results`: ``result`` (a ``RunUpResult``),
    labelled, with its metadata as global attributes and the optional housing response."""
    data = result.data.copy()
    if housing is not None:
        data = with_housing(data, housing)
        data.attrs["housing_response"] = "decoupled (housing.h5: the recorded shell forces " \
            "drive the housing)"
    # netCDF attributes are strings and numbers: anything else as JSON, as in runup.h5
    attrs = {key: value if isinstance(value, str | int | float | np.number)
             else json.dumps(value, default=str) for key, value in data.attrs.items()}
    attrs.setdefault("coupling", Coupling.RIGID.value)
    attrs["title"] = "rotorjax run-up result"
    attrs["source"] = f"rotorjax {attrs.get('rotorjax_version', '')}".strip()
    data.attrs = attrs
    # the empty housing_probe axis of rigid runs: one netCDF dimension of length 0 is
    # legal but trips some readers; leave the empty channel out
    if data.sizes.get("housing_probe", 0) == 0 and "housing_probe_disp" in data:
        data = data.drop_vars(["housing_probe_disp", "housing_probe"])
    return labelled(data)


def default_path(folder: Path, fmt: str) -> Path:
    """``<folder>/runup.nc`` or ``<folder>/runup.zarr``."""
    return Path(folder) / f"runup{FORMATS[fmt]}"


def write_dataset(data: xr.Dataset, path, fmt: str) -> Path:
    """Write ``data`` as netCDF-4 (h5netcdf engine) or zarr; returns the path."""
    if fmt not in FORMATS:
        raise ExportError(f"format: {fmt!r}, choose from {', '.join(FORMATS)}")
    path = Path(path)
    if fmt == "netcdf":
        data.to_netcdf(path, engine="h5netcdf", invalid_netcdf=False)
    else:
        try:
            import zarr  # noqa: F401
        except ImportError:
            raise ExportError("format zarr: the zarr package is not installed "
                              "(pip install 'rotorjax[export]')") from None
        # zarr format 2 with consolidated metadata: read by every zarr implementation
        # (format 3 has no specification yet for the fixed-length strings of the labels)
        data.to_zarr(path, mode="w", zarr_format=2, consolidated=True)
    return path


def export_results(folder, fmt: str = "netcdf", out=None) -> Path:
    """Export the results folder ``folder`` (its ``runup.h5`` and, where there, its
    ``housing.h5``) to ``out`` (default :func:`default_path`); returns the path written.
    Raises :class:`ExportError` for a folder without a readable result."""
    from rotorjax.io.housing_file import HOUSING_FILE, read_housing_dataset
    from rotorjax.io.results import ResultFileError, RunUpResult

    folder = Path(folder)
    if fmt not in FORMATS:
        raise ExportError(f"format: {fmt!r}, choose from {', '.join(FORMATS)}")
    if not (folder / "runup.h5").is_file():
        raise ExportError(f"{folder}: no runup.h5 (not a results folder)")
    try:
        result = RunUpResult.load(folder / "runup.h5")
        housing = (read_housing_dataset(folder / HOUSING_FILE)
                   if (folder / HOUSING_FILE).is_file() else None)
    except ResultFileError as error:
        raise ExportError(str(error)) from None
    return write_dataset(export_dataset(result, housing), out or default_path(folder, fmt), fmt)
