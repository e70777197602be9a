"""``rotorjax sweep``: the command, its files, its errors."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import rotorjax as rj
from rotorjax.cli import app

runner = CliRunner()
T_END = "0.02"  # one segment of the passenger-car run-up (0 -> 7 Hz)


@pytest.mark.slow
def test_sweep_command_member_with_the_preset_values_equals_the_run_up_command(tmp_path):
    out = tmp_path / "sweep"
    # --batch-size 1: each member in a batch of its own, the compiled batch of the
    # decoupled sweep's one run-up below (the same rigid passenger car, one segment);
    # members batched together are checked against their single run-ups in test_sweep
    result = runner.invoke(app, ["sweep", "--preset", "passenger-car", "--param",
                                 "bearings.inner.clearance=13e-6:14e-6:2", "--t-end", T_END,
                                 "--batch-size", "1", "--out", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "2 members (2 ok)" in result.output
    summary = json.loads((out / "summary.json").read_text())
    members = summary["members"]
    assert [m["parameters"] for m in members] == [{"bearings.inner.clearance": 13e-6},
                                                  {"bearings.inner.clearance": 14e-6}]
    assert {"status", "sub1_onset_hz", "sub1_to_sub2_hz", "sub3_onset_hz",
            "sub2_freq_at_630hz", "max_eccentricity_inner", "max_eccentricity_outer",
            "n_steps"} <= set(members[0])
    for name in ("stability_map.png", "onsets.png", "sub2_band.png"):
        assert (out / name).stat().st_size > 5_000, name
    loaded = rj.SweepResult.load(out)
    assert loaded.status == ["ok", "ok"]
    assert loaded.stability["sub1"].dims == ("member", "speed_hz")

    single = tmp_path / "single"
    ran = runner.invoke(app, ["run-up", "--preset", "passenger-car", "--t-end", T_END,
                              "--out", str(single), "--no-progress"])
    assert ran.exit_code == 0, ran.output
    reference = rj.RunUpResult.load(single / "runup.h5")
    member = rj.RunUpResult.load(out / "members" / "member_00000.h5")
    np.testing.assert_array_equal(member["time"].values, reference["time"].values)
    for name in ("journal_disp", "ring_disp", "probe_disp", "ring_speed_hz"):
        scale = np.max(np.abs(reference[name].values))
        np.testing.assert_allclose(member[name].values, reference[name].values, rtol=1e-7,
                                   atol=1e-7 * scale, err_msg=name)
    other = rj.RunUpResult.load(out / "members" / "member_00001.h5")
    assert float(other.data["clearance_inner"][0]) == 14e-6
    run_summary = json.loads((single / "summary.json").read_text())
    assert members[0]["n_steps"] == run_summary["n_steps"]


@pytest.mark.parametrize("args, message", [
    (["--param", "bearings.inner.clearence=1e-5:2e-5:2"],
     "Error: --param: unknown parameter path 'bearings.inner.clearence'; nearest valid: "
     "bearings.inner.clearance"),
    (["--param", "bearings.inner.clearance=1e-5:2e-5"], "Error: --param bearings.inner."
     "clearance: cannot read '1e-5:2e-5'"),
    (["--param", "bearings.inner.clearance"], "Error: --param: expected PATH=START:STOP:N"),
    (["--param", "bearings.inner.clearance=1e-5,-1e-5"], "must be > 0"),
    (["--param", "model.gravity=0,9.81", "--workers", "2", "--scheduler", "tcp://x:1"],
     "Error: --workers/--scheduler: give one of them"),
    ([], "Error: --param: give at least one"),
    (["--param", "housing.params.neck_width_x=0.02,0.03"], "Error: --param: housing.params."
     "neck_width_x: a housing design field in a rigid sweep, which has no housing to compute"),
    (["--coupling", "decoupled", "--param", "housing.params.neck_widht_x=0.02,0.03"],
     "nearest valid: housing.params.neck_width_x"),
    (["--coupling", "coupled", "--param", "housing.params.neck_widht_x=0.02,0.03"],
     "nearest valid: housing.params.neck_width_x"),
    (["--coupling", "loose", "--param", "model.gravity=0,9.81"],
     "Error: --coupling: choose from rigid, decoupled, coupled"),
])
def test_sweep_command_bad_input_is_one_line_and_exit_2(tmp_path, args, message):
    result = runner.invoke(app, ["sweep", "--out", str(tmp_path / "o"), *args])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output


def test_sweep_file_reads_lists_and_ranges(tmp_path):
    from rotorjax.cli.sweep import read_sweep_file

    file = tmp_path / "sweep.toml"
    file.write_text('grid = false\n[parameters]\n"bearings[0].inner.clearance" = [1e-5, 2e-5]\n'
                    '"bearings.outer.clearance" = "2e-5:3e-5:2"\n')
    parameters, grid = read_sweep_file(file)
    assert grid is False
    assert parameters == {"bearings[0].inner.clearance": [1e-5, 2e-5],
                          "bearings.outer.clearance": [2e-5, 3e-5]}
    file.write_text('[parameters]\nbearings.inner.clearance = [1e-5]\n')  # unquoted dots
    result = runner.invoke(app, ["sweep", "--sweep-file", str(file), "--out",
                                 str(tmp_path / "o")])
    assert result.exit_code == 2 and "quote a path with dots" in result.output


@pytest.mark.slow
def test_sweep_command_decoupled_over_a_housing_field_runs_the_run_up_once(tmp_path):
    out = tmp_path / "housing"
    result = runner.invoke(app, ["sweep", "--coupling", "decoupled", "--param",
                                 "housing.params.neck_width_x=0.02:0.026:2", "--t-end", T_END,
                                 "--out", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "2 members (2 ok, 1 run-ups)" in result.output
    assert sorted(p.name for p in (out / "runups").glob("*.h5")) == ["runup_00000.h5"]
    members = json.loads((out / "summary.json").read_text())["members"]
    assert [m["parameters"] for m in members] == [{"housing.params.neck_width_x": 0.02},
                                                  {"housing.params.neck_width_x": 0.026}]
    assert [m["runup"] for m in members] == [0, 0]
    assert members[0]["n_steps"] == members[1]["n_steps"]
    # one segment (0 -> 7 Hz) is shorter than one STFT window: the entry says so
    assert all("housing_error" in m or "housing_peaks" in m for m in members)
    assert json.loads((out / "sweep.json").read_text())["coupling"] == "decoupled"


def test_sweep_command_decoupled_needs_a_housing_in_the_model_file(tmp_path):
    from pathlib import Path

    example = Path(__file__).parents[1] / "examples" / "turbocharger.toml"  # no [housing]
    result = runner.invoke(app, ["sweep", "--config", str(example), "--coupling", "decoupled",
                                 "--param", "housing.params.neck_width_x=0.02,0.03", "--out",
                                 str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert "Error: --coupling: no housing in turbocharger.toml" in result.output


@pytest.mark.slow
def test_sweep_command_coupled_over_a_housing_field_base_member_equals_the_run_up(tmp_path):
    from rotorjax.reduction.housing import source_mode_count

    out = tmp_path / "coupled"
    base = float(rj.HousingFrameParams().neck_width_x)
    result = runner.invoke(app, ["sweep", "--coupling", "coupled", "--param",
                                 f"housing.params.neck_width_x={base},0.03", "--t-end", T_END,
                                 "--out", str(out), "--no-progress"])
    assert result.exit_code == 0, result.output
    assert "2 members (2 ok)" in result.output
    spec = json.loads((out / "sweep.json").read_text())
    retained = source_mode_count(rj.HousingSource(params=rj.HousingFrameParams()))
    assert spec["coupling"] == "coupled" and spec["housing"]["retained_modes"] == retained
    members = json.loads((out / "summary.json").read_text())["members"]
    assert [m["housing_retained_modes"] for m in members] == [retained, retained]
    single = tmp_path / "single"
    ran = runner.invoke(app, ["run-up", "--coupling", "coupled", "--t-end", T_END, "--out",
                              str(single), "--no-progress"])
    assert ran.exit_code == 0, ran.output
    reference = rj.RunUpResult.load(single / "runup.h5")
    member = rj.RunUpResult.load(out / "members" / "member_00000.h5")
    np.testing.assert_array_equal(member["time"].values, reference["time"].values)
    for name in ("journal_disp", "ring_disp", "shell_disp", "housing_probe_disp"):
        scale = np.max(np.abs(reference[name].values))
        np.testing.assert_allclose(member[name].values, reference[name].values, rtol=1e-7,
                                   atol=1e-7 * scale, err_msg=name)
    wide = rj.RunUpResult.load(out / "members" / "member_00001.h5")
    assert not np.allclose(wide["shell_disp"].values, member["shell_disp"].values, rtol=1e-3,
                           atol=0.0)  # the sag differs (the shells move 1e-9 m here)
