"""netCDF / zarr export of a results folder: the round trip keeps values and attributes."""

import json

import numpy as np
import pytest
import xarray as xr
from runup_synthetic import Whirl, synthetic_runup
from typer.testing import CliRunner

import rotorjax as rj
from rotorjax.cli import app
from rotorjax.io.export import CHANNEL_ATTRS

runner = CliRunner()
MODEL = {"rotor": {"n_nodes": 3}, "note": "synthetic"}


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    data = synthetic_runup([Whirl("inner", "cylindrical", lambda s: 0.45 * s, (200, 800), 0.3)],
                           duration_s=0.5, sample_rate_hz=4000.0)
    data.attrs |= {"model": json.dumps(MODEL), "run_info": json.dumps({"num_steps": 12})}
    out = tmp_path_factory.mktemp("export")
    rj.RunUpResult(data).save(out / "runup.h5")
    return out


def _check_round_trip(folder, read):
    original = rj.RunUpResult.load(folder / "runup.h5").data
    for name in ("probe_disp", "journal_disp", "shell_force", "speed_hz", "clearance_inner"):
        np.testing.assert_array_equal(read[name].values, original[name].values)
        units, long_name = CHANNEL_ATTRS[name]
        assert read[name].attrs["units"] == units and read[name].attrs["long_name"] == long_name
    np.testing.assert_array_equal(read["time"].values, original["time"].values)
    assert read["time"].attrs["units"] == "s"
    assert list(read["probe"].values) == ["compressor_nose"]
    assert list(read["bearing"].values) == ["compressor", "turbine"]
    assert json.loads(read.attrs["model"]) == MODEL
    assert json.loads(read.attrs["run_info"])["num_steps"] == 12
    assert read.attrs["status"] == "ok" and read.attrs["coupling"] == "rigid"


def test_netcdf_round_trip_through_the_cli(folder):
    result = runner.invoke(app, ["export", str(folder), "--format", "netcdf"])
    assert result.exit_code == 0, result.output
    # read back by the netCDF library's HDF5 reader, not by rotorjax
    with xr.open_dataset(folder / "runup.nc", engine="h5netcdf") as read:
        _check_round_trip(folder, read.load())


def test_zarr_round_trip(folder, tmp_path):
    path = tmp_path / "x.zarr"
    result = runner.invoke(app, ["export", str(folder), "--format", "zarr", "--out", str(path)])
    assert result.exit_code == 0, result.output
    _check_round_trip(folder, xr.open_zarr(path).load())
    # the store as the zarr library itself reads it (format 2, no xarray)
    import zarr

    group = zarr.open_group(path, mode="r")
    assert group["probe_disp"].attrs["units"] == "m"
    assert group["probe_disp"].shape == (2000, 1, 2)


def test_netcdf_file_as_plain_hdf5(folder):
    """The netCDF-4 file read with h5py (no netCDF library): the variables and attributes."""
    import h5py

    path = rj.export_results(folder, "netcdf")
    with h5py.File(path, "r") as f:
        assert "_NCProperties" in f.attrs  # written as netCDF-4
        units = f["shell_force"].attrs["units"]
        assert (units.decode() if isinstance(units, bytes) else units) == "N"
        assert f["journal_disp"].shape == (2000, 2, 2)


def test_decoupled_housing_response_is_exported(folder, tmp_path):
    from rotorjax.io.housing_file import read_housing_response, write_housing_response

    data = rj.RunUpResult.load(folder / "runup.h5").data
    n = data.sizes["time"]
    rng = np.random.default_rng(1)
    response = rj.HousingResponse(
        time=data["time"].values, shell_disp=rng.standard_normal((n, 2, 2)) * 1e-6,
        probe_disp=rng.standard_normal((n, 1, 3)) * 1e-6, clearance_outer=np.array([3e-5, 3e-5]),
        speed_hz=data["speed_hz"].values, bearing_names=("compressor", "turbine"),
        probe_names=("top",))
    copy = tmp_path / "dec"
    copy.mkdir()
    rj.RunUpResult(data).save(copy / "runup.h5")
    write_housing_response(response, copy / "housing.h5")
    back = read_housing_response(copy / "housing.h5")
    np.testing.assert_array_equal(back.probe_disp, response.probe_disp)
    assert back.probe_names == ("top",) and back.bearing_names == ("compressor", "turbine")
    path = rj.export_results(copy, "netcdf")
    with xr.open_dataset(path, engine="h5netcdf") as read:
        np.testing.assert_array_equal(read["housing_point_disp"].values, response.probe_disp)
        np.testing.assert_array_equal(read["housing_shell_disp"].values, response.shell_disp)
        assert read["housing_point_disp"].attrs["units"] == "m"
        assert list(read["housing_point"].values) == ["top"]
        assert read.attrs["housing_response"].startswith("decoupled")


def test_bad_folder_and_format_are_one_line_errors(tmp_path):
    result = runner.invoke(app, ["export", str(tmp_path)])
    assert result.exit_code == 2 and "Error: " in result.output and "no runup.h5" in result.output
    result = runner.invoke(app, ["export", str(tmp_path), "--format", "csv"])
    assert result.exit_code == 2 and "choose from netcdf, zarr" in result.output
    (tmp_path / "runup.h5").write_text("garbage")
    result = runner.invoke(app, ["export", str(tmp_path)])
    assert result.exit_code == 2 and "not a readable run-up result" in result.output


def test_quiet_prints_nothing_but_errors(folder, tmp_path):
    result = runner.invoke(app, ["export", str(folder), "--out", str(tmp_path / "a.nc")])
    assert result.exit_code == 0 and f"wrote {tmp_path / 'a.nc'}" in result.output
    result = runner.invoke(app, ["--quiet", "export", str(folder), "--out", str(tmp_path / "b.nc")])
    assert result.exit_code == 0 and result.output == "" and (tmp_path / "b.nc").is_file()
    result = runner.invoke(app, ["-q", "export", str(tmp_path)])
    assert result.exit_code == 2 and result.output.startswith("Error: ")
