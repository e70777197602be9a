import tomllib
from pathlib import Path

import numpy as np
import pytest

import rotorjax  # noqa: F401
from rotorjax.io.config import (
    ConfigError,
    load_model,
    load_model_file,
    model_file_from_dict,
    model_from_dict,
)
from rotorjax.io.fe_import import housing_from_fe, read_fe_model, write_fe_model
from rotorjax.io.solid_housing import solid_housing_model
from rotorjax.model.housing_frame import (
    HousingFrameParams,
    build_housing_frame,
    passenger_car_housing,
)
from rotorjax.model.materials import Material
from rotorjax.presets import passenger_car
from rotorjax.reduction.housing import reduce_housing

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
    for mine, theirs in zip(from_file.bearings, preset.bearings):
        for film in ("inner", "outer"):
            for field in ("radius", "length", "clearance", "viscosity"):
                assert float(getattr(getattr(mine, film), field)) == pytest.approx(
                    float(getattr(getattr(theirs, film), field)), rel=1e-12), (film, field)
        assert float(mine.ring_mass) == float(theirs.ring_mass)
    assert from_file.probe_names == preset.probe_names


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda c: c.pop("bearings"), "missing key 'bearings'"),
        (lambda c: c["bearings"][0]["inner"].pop("clearance"), r"bearings\[0\].inner"),
        (lambda c: c["bearings"][1].update(node=99), r"node\(s\) \[99\]|bearings\[1\]\.node = 99"),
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


# --- [housing] ----------------------------------------------------------------------------

HOUSING_EXAMPLE = EXAMPLE.with_name("turbocharger_housing.toml")
FE_LAYERS = (2, 8, 8)  # node layers radially, around, along z: a 384-DOF tube
FE_HOUSING = {
    "fe_file": "housing.npz",
    "shells": {"compressor": "bore_compressor", "turbine": "bore_turbine"},
    "probes": {"compressor": "probe_compressor", "turbine": "probe_turbine"},
    "clamped": ["clamp"],
}


def with_housing(table):
    config = tomllib.loads(EXAMPLE.read_text())
    config["housing"] = table
    return config


def test_example_housing_file_is_the_preset_with_its_housing():
    from_file, preset = load_model_file(HOUSING_EXAMPLE), passenger_car(housing=True)
    assert from_file.model.bearing_names == preset.bearing_names
    np.testing.assert_allclose(from_file.model.housing.modes().frequencies_hz,
                               preset.housing.modes().frequencies_hz, rtol=1e-12)
    assert from_file.model.housing.modes().frequencies_hz[0] == pytest.approx(371.0, abs=0.5)
    np.testing.assert_allclose(from_file.housing.K, passenger_car_housing().K, rtol=1e-12)
    assert 4.0 < from_file.housing_mass_kg < 6.0  # "about 5 kg" (passenger_car_housing)


def test_builtin_housing_parameters_and_reduction_options():
    changes = {"neck_width_x": 0.03, "damping_ratio": 0.05, "shell_z": [0.051, 0.079],
               "compressor_material": {"E": 70e9, "nu": 0.33, "rho": 2700.0}}
    loaded = model_file_from_dict(with_housing(
        {"builtin": "passenger-car", "params": changes, "n_modes": 4}))
    params = HousingFrameParams(
        neck_width_x=0.03, damping_ratio=0.05, shell_z=(0.051, 0.079),
        compressor_material=Material(E=70e9, nu=0.33, rho=2700.0))
    expected = build_housing_frame(params)
    np.testing.assert_allclose(loaded.housing.K, expected.K, rtol=1e-12)
    np.testing.assert_allclose(loaded.housing.M, expected.M, rtol=1e-12)
    assert loaded.model.housing.n_dof == 4 + 4  # two shells (x, y) and four modes
    assert float(loaded.model.housing.damping_ratio) == pytest.approx(0.05)


@pytest.fixture(scope="module")
def fe_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fe")
    write_fe_model(solid_housing_model(*FE_LAYERS), folder / "housing.npz")
    return folder


def test_imported_housing_from_fe_matrices(fe_folder, tmp_path, monkeypatch):
    fe = read_fe_model(fe_folder / "housing.npz")
    mount_node = int(np.argmin(np.abs(fe.nodes[:, 2] - 0.065)))  # a node between the bores
    table = FE_HOUSING | {"mounts": {"oil_feed": {"node": mount_node, "stiffness": 2e8}},
                          "damping_ratio": 0.03, "cutoff_hz": 40_000.0}
    (fe_folder / "model.toml").write_text(
        EXAMPLE.read_text() + "\n[housing]\n" + "\n".join(
            f"{key} = {toml_value(value)}" for key, value in table.items()))
    monkeypatch.chdir(tmp_path)  # fe_file is relative to the TOML file, not the cwd
    loaded = load_model_file(fe_folder / "model.toml")

    direct = housing_from_fe(fe, shells=FE_HOUSING["shells"], probes=FE_HOUSING["probes"],
                             clamped=("clamp",), mounts={"oil_feed": (mount_node, 2e8)},
                             damping_ratio=0.03, cutoff_hz=40_000.0)
    expected = reduce_housing(direct, cutoff_hz=40_000.0)
    np.testing.assert_allclose(loaded.model.housing.modes().frequencies_hz,
                               expected.modes().frequencies_hz, rtol=1e-10)
    np.testing.assert_allclose(loaded.housing.mount_stiffness, [2e8] * 3)
    assert float(loaded.model.housing.damping_ratio) == pytest.approx(0.03)
    assert loaded.model.housing.probe_names == ("compressor", "turbine")
    # Mass of the tube meshed with flat faces: an octagonal annulus times the length.
    n_around, bore, outer, length, rho = FE_LAYERS[1], 0.012, 0.030, 0.130, 7200.0
    area = 0.5 * n_around * np.sin(2 * np.pi / n_around) * (outer**2 - bore**2)
    assert loaded.housing_mass_kg == pytest.approx(rho * area * length, rel=1e-10)


def toml_value(value):
    """``value`` written as TOML (strings, numbers, lists and inline tables)."""
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return f'"{value}"' if isinstance(value, str) else repr(value)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"builtin": "passenger-car", "modes": 4}, "housing: unknown key 'modes'"),
        ({"builtin": "passenger-car", "params": {"neck_width": 0.03}},
         "housing.params: unknown key 'neck_width'"),
        ({"builtin": "passenger-car", "params": {"neck_width_x": -0.03}}, "neck_width_x"),
        ({"builtin": "passenger-car", "params": {"shell_z": [0.05]}}, r"housing.params.shell_z"),
        ({"builtin": "passenger-car", "params": {"clamped": 1}}, "housing.params.clamped"),
        ({"builtin": "passenger-car", "params": {"turbine_material": {"E": 1e9}}},
         "housing.params.turbine_material"),
        ({"builtin": "truck"}, "housing.builtin: unknown housing 'truck'"),
        ({"builtin": "passenger-car", "n_modes": -1}, "housing.n_modes"),
        ({"builtin": "passenger-car", "cutoff_hz": 0.0}, "housing.cutoff_hz"),
        ({"builtin": "passenger-car", "fe_file": "housing.npz"}, "exactly one of"),
        ({}, "exactly one of"),
        (FE_HOUSING | {"params": {}}, "housing: unknown key 'params'"),
        (FE_HOUSING | {"shells": {"compressor": "bore_compressor"}},
         r"housing.shells: no interface for the bearings \['turbine'\]"),
        (FE_HOUSING | {"shells": FE_HOUSING["shells"] | {"middle": 3}},
         "housing.shells: unknown key 'middle'"),
        (FE_HOUSING | {"shells": {"compressor": 1.5, "turbine": 2}}, "housing.shells.compressor"),
        (FE_HOUSING | {"mounts": {"feet": {"node": 3}}}, "housing.mounts.feet: missing key"),
        (FE_HOUSING | {"mounts": {"feet": {"node": 3, "stiffness": -1.0}}},
         "housing.mounts.feet.stiffness"),
        (FE_HOUSING | {"probes": {"a": 0, "b": 1}}, "housing.sections: no sections"),
        (FE_HOUSING | {"sections": {"compressor": ["nose"]}}, "housing.sections.compressor"),
        (FE_HOUSING | {"damping_ratio": -0.1}, "housing.damping_ratio"),
        (FE_HOUSING | {"fe_file": "missing.npz"}, "housing.fe_file: cannot read"),
    ],
)
def test_bad_housing_tables_name_the_key(table, message, tmp_path):
    with pytest.raises(ConfigError, match=message):
        model_from_dict(with_housing(table), tmp_path)


def test_builtin_housing_needs_its_bearing_names_and_tables_are_known():
    config = with_housing({"builtin": "passenger-car"})
    config["bearings"][0]["name"] = "front"
    with pytest.raises(ConfigError, match="housing.builtin: its shells carry the bearings"):
        model_from_dict(config)
    with pytest.raises(ConfigError, match="unknown table 'housng'"):
        model_from_dict(tomllib.loads(EXAMPLE.read_text()) | {"housng": {}})


def test_imported_housing_node_set_errors_name_the_key(fe_folder):
    table = FE_HOUSING | {"shells": {"compressor": "bore_front", "turbine": "bore_turbine"}}
    with pytest.raises(ConfigError, match=r"housing: shells\['compressor'\]: no node set"):
        model_from_dict(with_housing(table), fe_folder)
