import tomllib
from pathlib import Path

import numpy as np
import pytest

import rotorjax  # noqa: F401
from rotorjax.io.config import ConfigError, load_model, model_from_dict
from rotorjax.presets import passenger_car

EXAMPLE = Path(__file__).parents[1] / "examples" / "turbocharger.toml"


def test_example_file_is_the_passenger_car_preset():
    from_file, preset = load_model(EXAMPLE), passenger_car()
    for name in ("M", "K", "G"):
        expected = np.asarray(getattr(preset.rotor, name))
        np.testing.assert_allclose(getattr(from_file.rotor, name), expected, rtol=0,
                                   atol=1e-5 * np.abs(expected).max())
    assert from_file.bearing_names == ("compressor", "turbine")
    assert [b.node for b in from_file.bearings] == [b.node for b in preset.bearings]
    assert float(from_file.bearings[1].outer.clearance) == pytest.approx(29e-6)
    assert from_file.probe_names == preset.probe_names


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda c: c.pop("bearings"), "missing key 'bearings'"),
        (lambda c: c["bearings"][0]["inner"].pop("clearance"), r"bearings\[0\].inner"),
        (lambda c: c["bearings"][1].update(node=99), r"node\(s\) \[99\]"),
        (lambda c: c["rotor"]["outer_diameters"].__setitem__(0, -1.0), "diameter"),
        (lambda c: c["bearings"][0]["outer"].update(viscosity=0.0), "viscosity"),
    ],
)
def test_bad_model_files_name_the_key(edit, message):
    config = tomllib.loads(EXAMPLE.read_text())
    edit(config)
    with pytest.raises(ConfigError, match=message):
        model_from_dict(config)


def test_invalid_toml_is_reported(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[rotor\nnodes = 1")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_model(path)
