import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import rotorjax
from rotorjax.cli import app

runner = CliRunner()


def test_modal_command_writes_campbell_and_json(tmp_path):
    out = tmp_path / "results"
    result = runner.invoke(app, ["modal", "--preset", "passenger-car", "--out", str(out),
                                 "--n-speeds", "6"])
    assert result.exit_code == 0, result.output
    assert (out / "campbell.png").stat().st_size > 10_000
    summary = json.loads((out / "modal.json").read_text())
    assert [m["speed_hz"] for m in summary["modes"]] == [0.0, 1000.0, 2000.0, 3500.0]
    first = summary["modes"][0]
    assert len(first["frequencies_hz"]) == 8 and first["frequencies_hz"] == sorted(
        first["frequencies_hz"])
    assert set(summary["modes"][-1]["whirl"]) == {"forward", "backward"}
    assert abs(summary["rotor"]["mass_kg"] - 0.2) < 0.01
    assert summary["critical_speeds_hz"] and "critical speeds" in result.output


def test_every_command_is_registered_in_order():
    """The commands, each in its module of rotorjax.cli, in the order --help lists them."""
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0, result.output
    names = ["run-up", "modal", "compare", "export", "listen", "sweep"]
    listed = [line.split()[0] for line in result.output.splitlines()
              if line.startswith("  ") and line.split() and line.split()[0] in names]
    assert listed == names


def test_a_bad_coupling_lists_the_valid_ones(tmp_path):
    result = runner.invoke(app, ["run-up", "--coupling", "Loose", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "Error: --coupling: choose from rigid, decoupled, coupled, got 'Loose'" in (
        result.output)
    assert not any(tmp_path.iterdir())  # refused before anything was written


def test_unknown_preset_is_rejected(tmp_path):
    result = runner.invoke(app, ["modal", "--preset", "truck", "--out", str(tmp_path)])
    assert result.exit_code != 0
    assert "unknown preset" in result.output


def test_run_up_command_writes_result_figures_and_summary(tmp_path):
    out = tmp_path / "run"
    example = Path(__file__).parents[1] / "examples" / "turbocharger.toml"
    result = runner.invoke(app, ["run-up", "--config", str(example), "--out", str(out),
                                 "--t-end", "0.2", "--no-progress"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    required = {"rotorjax_version", "speed_hz_max", "wall_time_s", "n_steps", "status",
                "sub1_onset_hz", "sub1_to_sub2_hz", "sub3_onset_hz", "sub2_freq_at_630hz",
                "sub2_freq_at_2170hz", "max_eccentricity_inner", "max_eccentricity_outer",
                "ring_speed_ratio_at_1000hz"}
    assert required <= set(summary)
    assert summary["status"] == "ok" and summary["n_steps"] > 0
    assert summary["speed_hz_max"] == pytest.approx(70.0, rel=1e-6)  # 350 Hz/s for 0.2 s
    assert summary["sub2_freq_at_2170hz"] is None  # the run never got there
    assert 0.0 < summary["max_eccentricity_inner"] < 1.0
    assert (out / "runup.png").stat().st_size > 10_000
    assert (out / "subsynchronous.png").stat().st_size > 5_000
    assert (out / "orders.png").stat().st_size > 10_000
    # the long steps say what they do
    for step in ("compiles the solver", "analysis: waterfalls", "figures: runup.png"):
        assert step in result.output
    tracks = summary["order_tracks"]
    assert len(tracks["speed_hz"]) == len(tracks["line_hz"]["1x"]) > 0
    assert "probe_disp[compressor_nose]" in tracks["amplitude_m"]
    loaded = rotorjax.RunUpResult.load(out / "runup.h5")
    assert loaded.status == "ok" and loaded.data.sizes["time"] > 10


def test_run_up_command_rejects_bad_config(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[rotor]\nnodes = [0.0, 0.1]\n")
    result = runner.invoke(app, ["run-up", "--config", str(bad), "--out", str(tmp_path)])
    assert result.exit_code != 0
    assert "missing key" in result.output


def test_run_up_command_decoupled_adds_housing_response_and_resonance_table(tmp_path):
    out = tmp_path / "dec"
    # 0.2 s as the other run-ups of this module: the same compiled segment solve
    result = runner.invoke(app, ["run-up", "--preset", "passenger-car", "--coupling", "decoupled",
                                 "--out", str(out), "--t-end", "0.2", "--no-progress"])
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["coupling"] == "decoupled"
    assert isinstance(summary["housing_resonances"], list)
    deformation = summary["max_shell_deformation_percent"]
    assert set(deformation) == {"compressor", "turbine"}
    # The shells carry the rotor weight: a small static deformation, far below C_o.
    assert all(0.0 < v < 20.0 for v in deformation.values())
    assert (out / "housing_shells.png").stat().st_size > 10_000
    assert (out / "housing_probes.png").stat().st_size > 10_000
    # the response is kept (housing.h5) and can be listened to without recomputing
    housing = rotorjax.read_housing_response(out / "housing.h5")
    assert housing.probe_names == ("compressor", "turbine")
    assert "housing_disp[compressor].x" in summary["order_tracks"]["amplitude_m"]
    result = runner.invoke(app, ["listen", str(out), "--out", str(out / "tone.wav")])
    assert result.exit_code == 0, result.output
    assert (out / "tone.wav").stat().st_size > 2 * 44100 * 0.15  # most of the 0.2 s


def test_model_files_cannot_run_coupled_yet(tmp_path):
    example = Path(__file__).parents[1] / "examples" / "turbocharger.toml"
    result = runner.invoke(app, ["run-up", "--config", str(example), "--coupling", "coupled",
                                 "--out", str(tmp_path)])
    assert result.exit_code != 0
    assert "no housing" in result.output


HOUSING_EXAMPLE = Path(__file__).parents[1] / "examples" / "turbocharger_housing.toml"


def test_modal_command_writes_the_housing_modes_of_the_preset(tmp_path):
    out = tmp_path / "modal"
    result = runner.invoke(app, ["modal", "--preset", "passenger-car", "--out", str(out),
                                 "--n-speeds", "2", "--max-speed-hz", "500"])
    assert result.exit_code == 0, result.output
    assert (out / "housing_modes.png").stat().st_size > 20_000
    housing = json.loads((out / "modal.json").read_text())["housing"]
    modes = {m["name"]: m for m in housing["modes"]}
    assert {"Mode-in I", "Mode-in II", "Mode-out I"} <= set(modes)
    frequencies = [m["frequency_hz"] for m in housing["modes"]]
    assert frequencies == sorted(frequencies) and len(frequencies) == 8
    # the tuned frequencies of passenger_car_housing (paper Sec. 2.2), 2 % damping
    assert modes["Mode-in I"]["frequency_hz"] == pytest.approx(371.0, abs=1.0)
    assert modes["Mode-in II"]["frequency_hz"] == pytest.approx(526.0, abs=1.0)
    assert modes["Mode-out I"]["frequency_hz"] == pytest.approx(917.0, abs=1.0)
    assert modes["Mode-in I"]["phase"] == "in" and modes["Mode-out I"]["phase"] == "out"
    assert modes["Mode-in I"]["moving_most"] == "compressor"
    assert 4.0 < housing["mass_kg"] < 6.0 and housing["damping_ratio"] == pytest.approx(0.02)
    assert "Mode-in I 371" in result.output


def test_modal_command_reads_the_rotor_from_a_model_file(tmp_path):
    example = Path(__file__).parents[1] / "examples" / "turbocharger.toml"
    args = ["--n-speeds", "3", "--max-speed-hz", "1000"]
    from_file = runner.invoke(app, ["modal", "--config", str(example), "--out",
                                    str(tmp_path / "file"), *args])
    assert from_file.exit_code == 0, from_file.output
    summary = json.loads((tmp_path / "file" / "modal.json").read_text())
    assert summary["preset"] is None and "housing" not in summary  # the file has none
    assert not (tmp_path / "file" / "housing_modes.png").exists()
    assert summary["bearings"]["nodes"] == [10, 16]
    # the same rotor as the preset's, so the same modes
    preset = rotorjax.campbell(rotorjax.reference_rotor(), [0.0, 1000.0], [
        rotorjax.LinearBearing(node=k, kxx=1e6, kyy=1e6, cxx=30.0, cyy=30.0) for k in (10, 16)])
    for row, expected in zip(summary["modes"], preset.frequencies_hz, strict=True):
        assert row["frequencies_hz"] == pytest.approx(np.asarray(expected[:8]), rel=1e-5)


def test_run_up_command_decoupled_from_a_model_file_with_a_housing(tmp_path):
    out = tmp_path / "dec"
    common = ["--config", str(HOUSING_EXAMPLE), "--out", str(out), "--t-end", "0.2",
              "--no-progress"]
    result = runner.invoke(app, ["run-up", *common])
    assert result.exit_code == 0, result.output
    rigid = json.loads((out / "summary.json").read_text())
    n_samples = rotorjax.RunUpResult.load(out / "runup.h5").data.sizes["time"]
    # The decoupled housing response reuses the finished rigid run in --out.
    result = runner.invoke(app, ["run-up", *common, "--coupling", "decoupled", "--resume"])
    assert result.exit_code == 0, result.output
    assert rotorjax.RunUpResult.load(out / "runup.h5").data.sizes["time"] == n_samples
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_steps"] == rigid["n_steps"]
    assert summary["max_eccentricity_inner"] == rigid["max_eccentricity_inner"]
    assert summary["coupling"] == "decoupled" and summary["preset"] is None
    assert summary["speed_hz_max"] == pytest.approx(70.0, rel=1e-6)  # 350 Hz/s for 0.2 s
    deformation = summary["max_shell_deformation_percent"]
    assert set(deformation) == {"compressor", "turbine"}
    assert all(0.0 < v < 20.0 for v in deformation.values())
    assert (out / "housing_shells.png").stat().st_size > 10_000


def test_run_up_command_coupled_records_the_housing_and_compares_with_decoupled(tmp_path):
    out = tmp_path / "coupled"
    result = runner.invoke(app, ["run-up", "--preset", "passenger-car", "--coupling", "coupled",
                                 "--out", str(out), "--t-end", "0.2", "--no-progress"])
    assert result.exit_code == 0, result.output
    coupled = json.loads((out / "summary.json").read_text())
    assert coupled["coupling"] == "coupled"
    assert (out / "housing_probes.png").stat().st_size > 10_000  # Fig. 8 from the coupled run
    assert all(0.0 < v < 20.0 for v in coupled["max_shell_deformation_percent"].values())
    assert "housing_disp[turbine].z" in coupled["order_tracks"]["amplitude_m"]
    # a coupled run is listened to from runup.h5 itself (no housing.h5)
    assert not (out / "housing.h5").exists()
    result = runner.invoke(app, ["listen", str(out), "--channel", "shell:turbine:y",
                                 "--rate", "48000"])
    assert result.exit_code == 0, result.output
    assert (out / "runup.wav").stat().st_size > 2 * 48000 * 0.15

    peak = {"speed_hz": 630.0, "time_s": 1.8, "order": "Sub 2", "mode": "Mode-in I",
            "frequency_hz": 371.0, "mode_frequency_hz": 371.0, "amplitude_C_o": 0.1,
            "shell_deformation_percent": {"compressor": 10.0, "turbine": 5.0}}
    decoupled = dict(coupled, coupling="decoupled", housing_resonances=[peak])
    (tmp_path / "dec.json").write_text(json.dumps(decoupled))
    result = runner.invoke(app, ["compare", str(tmp_path / "dec.json"), str(out),
                                 "--out", str(tmp_path / "cmp")])
    assert result.exit_code == 0, result.output
    assert "| Sub 2 x Mode-in I | 630 | - |" in result.output
    comparison = json.loads((tmp_path / "cmp" / "comparison.json").read_text())
    assert (comparison["rotor"]["max_eccentricity_inner"]["coupled"]
            == coupled["max_eccentricity_inner"])
    assert (tmp_path / "cmp" / "comparison.md").read_text() in result.output

    result = runner.invoke(app, ["compare", str(tmp_path / "nowhere"), str(out)])
    assert result.exit_code != 0 and "no summary.json" in result.output


def test_run_up_command_contact_exits_3_with_the_message_and_a_summary(tmp_path):
    """Film contact under --no-progress: the stop message, summary.json, exit 3; a resume
    of the stopped run is refused (exit 2)."""
    model = tmp_path / "heavy.toml"
    model.write_text((Path(__file__).parents[1] / "examples" / "turbocharger.toml")
                     .read_text().replace("gravity = 9.81", "gravity = 3000.0"))
    out = tmp_path / "contact"
    args = ["run-up", "--config", str(model), "--out", str(out), "--t-end", "0.2",
            "--no-progress"]
    result = runner.invoke(app, args)
    assert result.exit_code == 3, result.output
    assert "run-up stopped by film contact" in result.output and "bearing" in result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "contact" and "film contact" in summary["message"]
    resumed = runner.invoke(app, [*args, "--resume"])
    assert resumed.exit_code == 2, resumed.output
    assert "stopped early and stays stopped" in resumed.output.splitlines()[-1]
    assert rotorjax.RunUpResult.load(out / "runup.h5").status == "contact"


def test_run_up_command_interrupted_exits_130_then_resume_completes(tmp_path, monkeypatch):
    from rotorjax.dynamics import runup as runup_module

    original, calls = runup_module.solve_window, {"n": 0}

    def interrupted(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(*args, **kwargs)

    example = Path(__file__).parents[1] / "examples" / "turbocharger.toml"
    out = tmp_path / "run"
    args = ["run-up", "--config", str(example), "--out", str(out), "--t-end", "0.2",
            "--no-progress"]
    monkeypatch.setattr(runup_module, "solve_window", interrupted)
    result = runner.invoke(app, args)
    assert result.exit_code == 130, result.output
    assert "run-up interrupted at t = 0.100000 s" in result.output
    assert "--resume" in result.output
    assert rotorjax.RunUpResult.load(out / "runup.h5").status == "interrupted"
    monkeypatch.setattr(runup_module, "solve_window", original)
    result = runner.invoke(app, [*args, "--resume"])
    assert result.exit_code == 0, result.output
    assert json.loads((out / "summary.json").read_text())["status"] == "ok"


def test_a_run_stopped_before_its_first_segment_still_gets_a_summary(tmp_path):
    """Only the t = 0 sample (a stop inside the first segment): no analysis crash, the
    summary of what exists."""
    from rotorjax.cli import _summary_and_figures
    from rotorjax.dynamics.recorder import CHANNEL_DIMS

    sizes = {"probe": 1, "bearing": 2, "axis": 2, "housing_probe": 0, "direction": 3}
    channels = {n: np.zeros((1, *(sizes[d] for d in dims))) for n, dims in CHANNEL_DIMS.items()}
    result = rotorjax.RunUpResult.from_arrays(
        np.zeros(1), channels, probes=["nose"], bearings=["compressor", "turbine"],
        clearance_inner=[1e-5, 1e-5], clearance_outer=[3e-5, 3e-5],
        attrs={"status": "contact", "run_info": {"message": "run-up stopped by film contact",
                                                 "num_steps": 3, "num_rejected": 1}})
    summary = _summary_and_figures(result, tmp_path, "rigid", None, None)
    assert summary["status"] == "contact" and summary["message"].startswith("run-up stopped")
    assert summary["n_samples"] == 1 and summary["n_steps"] == 3
    assert "analysis_error" in summary
    json.dumps(summary)  # writable as summary.json
