import json

from typer.testing import CliRunner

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


def test_unknown_preset_is_rejected(tmp_path):
    result = runner.invoke(app, ["modal", "--preset", "truck", "--out", str(tmp_path)])
    assert result.exit_code != 0
    assert "unknown preset" in result.output
