"""The catalogue of bad input (issue 10): model files, FE files, command-line flags and
result files. Every case ends in one line ``Error: ...`` and exit code 2, never a
traceback. Each case is cheap: everything is checked before a run-up is compiled.
"""

import copy
import json
import tomllib
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

import rotorjax as rj
from rotorjax.cli import LOCK_FILE, app
from rotorjax.io.lock import OutputLock
from rotorjax.io.results import ResultWriter

runner = CliRunner()
EXAMPLE = Path(__file__).parents[1] / "examples" / "turbocharger.toml"
BASE = tomllib.loads(EXAMPLE.read_text())
FE_HOUSING = {"fe_file": "housing.npz",
              "shells": {"compressor": "bore_compressor", "turbine": "bore_turbine"},
              "probes": {"compressor": "probe_compressor", "turbine": "probe_turbine"}}


def dump_toml(config: dict) -> str:
    """``config`` as TOML: top-level tables, arrays of tables, inline values."""
    def value(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        if isinstance(v, list):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, float) and not np.isfinite(v):
            return "nan" if np.isnan(v) else ("inf" if v > 0 else "-inf")
        return json.dumps(v) if isinstance(v, str) else repr(v)

    lines = []
    for name, table in config.items():
        if isinstance(table, list) and all(isinstance(t, dict) for t in table) and table:
            for item in table:
                lines += [f"[[{name}]]", *(f"{k} = {value(v)}" for k, v in item.items())]
        elif isinstance(table, dict):
            lines += [f"[{name}]", *(f"{k} = {value(v)}" for k, v in table.items())]
        else:
            lines.insert(0, f"{name} = {value(table)}")
    return "\n".join(lines) + "\n"


def _set(path, value):
    def edit(c):
        *keys, last = path
        target = c
        for k in keys:
            target = target[k]
        target[last] = value
    return edit


def _drop(*path):
    def edit(c):
        *keys, last = path
        target = c
        for k in keys:
            target = target[k]
        del target[last]
    return edit


B0, IN, OUT = ("bearings", 0), ("bearings", 0, "inner"), ("bearings", 1, "outer")
MODEL_EDITS = {  # name: (edit of the example model, words the error must contain)
    "unknown table": (_set(("housng",), {}), "unknown table 'housng'; did you mean 'housing'"),
    "unknown rotor key": (_set(("rotor", "unbalance"), 1e-7), "did you mean 'unbalances'"),
    "unknown bearing key": (_set((*B0, "semi_float"), True), "did you mean 'semi_floating'"),
    "unknown model key": (_set(("model", "n_mode"), 4), "model: unknown key 'n_mode'"),
    "unknown film key": (_set((*IN, "clearence"), 1e-5), "did you mean 'clearance'"),
    "unknown material key": (_set(("rotor", "material", "nu"), 0.3), "rotor.material: unknown"),
    "unknown disk key": (_set(("rotor", "disks", 0, "Iz"), 1.0), "rotor.disks[0]: unknown"),
    "unknown unbalance key": (_set(("rotor", "unbalances", 0, "angle"), 1.0), "unknown key"),
    "missing rotor": (_drop("rotor"), "missing key 'rotor'"),
    "missing bearings": (_drop("bearings"), "missing key 'bearings'"),
    "missing probes": (_drop("probes"), "missing key 'probes'"),
    "missing nodes": (_drop("rotor", "nodes"), "missing key 'nodes'"),
    "missing material": (_drop("rotor", "material"), "missing key 'material'"),
    "missing E": (_drop("rotor", "material", "E"), "missing key 'E'"),
    "missing clearance": (_drop(*IN, "clearance"), "bearings[0].inner: missing key"),
    "missing inner": (_drop(*B0, "inner"), "missing key 'inner'"),
    "missing ring mass": (_drop(*B0, "ring_mass"), "missing key 'ring_mass'"),
    "missing disk mass": (_drop("rotor", "disks", 0, "mass"), "missing key 'mass'"),
    "rotor = 5": (_set(("rotor",), 5), "rotor: must be a table"),
    "probes = 5": (_set(("probes",), 5), "probes: must be a table"),
    "model = 5": (_set(("model",), 5), "model: must be a table"),
    "bearings as a table": (_set(("bearings",), {"node": 10}), "must be an array of tables"),
    "bearings = 5": (_set(("bearings",), 5), "must be an array of tables"),
    "disks as a table": (_set(("rotor", "disks"), {"node": 3}), "rotor.disks: must be an arr"),
    "material = 5": (_set(("rotor", "material"), 5), "rotor.material: must be a table"),
    "inner = 5": (_set((*IN[:2], "inner"), 5), "bearings[0].inner: must be a table"),
    "nodes = 5": (_set(("rotor", "nodes"), 5), "rotor.nodes: must be a list"),
    "nodes empty": (_set(("rotor", "nodes"), []), "rotor.nodes: must be a list"),
    "node string in nodes": (_set(("rotor", "nodes", 1), "x"), "rotor.nodes[1]: must be a num"),
    "clearance = true": (_set((*IN, "clearance"), True), "clearance: must be a number, got Tr"),
    "clearance string": (_set((*IN, "clearance"), "13um"), "clearance: must be a number"),
    "clearance 13 m": (_set((*IN, "clearance"), 13.0), "not smaller than the film radius"),
    "clearance > radius": (_set((*OUT, "clearance"), 0.006), "not smaller than the film radius"),
    "clearance inf": (_set((*IN, "clearance"), float("inf")), "inner.clearance: must be > 0"),
    "clearance nan": (_set((*IN, "clearance"), float("nan")), "inner.clearance: must be > 0"),
    "clearance negative": (_set((*IN, "clearance"), -1e-5), "inner.clearance: must be > 0"),
    "clearance zero": (_set((*IN, "clearance"), 0.0), "inner.clearance: must be > 0"),
    "viscosity inf": (_set((*IN, "viscosity"), float("inf")), "viscosity: must be > 0"),
    "viscosity zero": (_set((*OUT, "viscosity"), 0.0), "viscosity: must be > 0"),
    "radius huge": (_set((*IN, "radius"), 50.0), "radius: must be > 0 and <= 10"),
    "length negative": (_set((*IN, "length"), -0.004), "length: must be > 0"),
    "ring mass 1e300": (_set((*B0, "ring_mass"), 1e300), "ring_mass: must be > 0 and <= 1"),
    "ring mass inf": (_set((*B0, "ring_mass"), float("inf")), "ring_mass: must be > 0"),
    "ring mass bool": (_set((*B0, "ring_mass"), False), "ring_mass: must be a number"),
    "ring inertia negative": (_set((*B0, "ring_inertia"), -1.0), "ring_inertia: must be > 0"),
    "bearing node 25.9": (_set((*B0, "node"), 25.9), "bearings[0].node: must be an integer"),
    "bearing node string": (_set((*B0, "node"), "10"), "bearings[0].node: must be an integer"),
    "bearing node negative": (_set((*B0, "node"), -1), "bearings[0].node: must be >= 0"),
    "bearing node 99": (_set(("bearings", 1, "node"), 99), "bearings[1].node = 99"),
    "bearing name number": (_set((*B0, "name"), 5), "bearings[0].name: must be a string"),
    "semi_floating string": (_set((*B0, "semi_floating"), "yes"), "must be true or false"),
    "contact threshold 2": (_set((*B0, "contact_threshold"), 2.0), "contact_threshold: must be"),
    "probe node 25.9": (_set(("probes", "compressor_nose"), 25.9), "probes.compressor_nose"),
    "probe node string": (_set(("probes", "compressor_nose"), "0"), "must be an integer"),
    "probe node 99": (_set(("probes", "turbine_end"), 99), "99"),
    "n_modes 2.9": (_set(("model", "n_modes"), 2.9), "model.n_modes: must be an integer"),
    "n_modes eight": (_set(("model", "n_modes"), "eight"), "model.n_modes: must be an integer"),
    "n_modes 500": (_set(("model", "n_modes"), 500), "n_modes must be in"),
    "n_modes 0": (_set(("model", "n_modes"), 0), "model.n_modes: must be >= 1"),
    "gravity string": (_set(("model", "gravity"), "9.81"), "model.gravity: must be a number"),
    "gravity inf": (_set(("model", "gravity"), float("inf")), "model.gravity: must be"),
    "E negative": (_set(("rotor", "material", "E"), -2e11), "rotor.material.E: must be > 0"),
    "rho inf": (_set(("rotor", "material", "rho"), float("inf")), "rotor.material.rho"),
    "diameter negative": (_set(("rotor", "outer_diameters", 0), -1.0), "outer_diameters[0]"),
    "diameters too few": (lambda c: c["rotor"]["outer_diameters"].pop(), "diameter"),
    "disk node 99": (_set(("rotor", "disks", 0, "node"), 99), "not a node of a shaft"),
    "disk node 3.5": (_set(("rotor", "disks", 0, "node"), 3.5), "disks[0].node: must be an int"),
    "disk mass inf": (_set(("rotor", "disks", 0, "mass"), float("inf")), "disks[0].mass"),
    "unbalance node 99": (_set(("rotor", "unbalances", 0, "node"), 99), "not a node of a sh"),
    "unbalance string": (_set(("rotor", "unbalances", 0, "mass_radius"), "1e-7"), "mass_radi"),
    "housing unknown key": (_set(("housing",), {"builtin": "passenger-car", "modes": 4}),
                            "housing: unknown key 'modes'"),
    "housing = 5": (_set(("housing",), 5), "housing: must be a table"),
    "housing both forms": (_set(("housing",), {"builtin": "passenger-car", "fe_file": "a"}),
                           "exactly one of"),
    "housing unknown builtin": (_set(("housing",), {"builtin": "truck"}), "unknown housing"),
}


def _expect_one_line_error(result, *words):
    assert result.exit_code == 2, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        repr(result.exception)
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert "Traceback" not in result.output
    assert lines and lines[-1].startswith("Error: "), result.output
    assert sum(line.startswith("Error: ") for line in lines) == 1, result.output
    for word in words:
        assert word in lines[-1], (word, lines[-1])


@pytest.mark.parametrize("name", list(MODEL_EDITS))
def test_bad_model_file(name, tmp_path):
    edit, words = MODEL_EDITS[name]
    config = copy.deepcopy(BASE)
    edit(config)
    path = tmp_path / "model.toml"
    path.write_text(dump_toml(config))
    result = runner.invoke(app, ["run-up", "--config", str(path), "--out", str(tmp_path / "o"),
                                 "--t-end", "0.01", "--no-progress"])
    _expect_one_line_error(result, "--config", words)


def test_every_error_of_a_file_is_reported_at_once(tmp_path):
    config = copy.deepcopy(BASE)
    config["rotor"]["unbalance"] = 1e-7
    config["bearings"][0]["inner"]["clearance"] = True
    config["model"]["n_modes"] = 2.9
    config["probes"]["turbine_end"] = "26"
    path = tmp_path / "model.toml"
    path.write_text(dump_toml(config))
    result = runner.invoke(app, ["run-up", "--config", str(path), "--out", str(tmp_path)])
    _expect_one_line_error(result, "4 errors", "unbalance", "clearance", "n_modes",
                           "probes.turbine_end")


@pytest.mark.parametrize("housing, words", [
    ({"builtin": "truck", "modes": 4, "cutoff_hz": -1.0,
      "params": {"wall": 3, "compressor_material": "aluminium"}},
     ("5 errors", "unknown key 'modes'", "cutoff_hz", "unknown housing 'truck'",
      "housing.params: unknown key 'wall'", "compressor_material: must be a table")),
    ({**FE_HOUSING, "max_modes": 2.5, "damping_ratio": -0.1, "clamped": 3,
      "mounts": {"a": {"node": 1.5, "stiffness": 0.0}}},
     ("6 errors", "max_modes", "damping_ratio", "clamped", "mounts.a.node",
      "mounts.a.stiffness", "housing.fe_file: cannot read")),
])
def test_every_error_of_the_housing_table_is_reported_at_once(housing, words, tmp_path):
    path = tmp_path / "model.toml"
    path.write_text(dump_toml(BASE | {"housing": housing}))
    result = runner.invoke(app, ["run-up", "--config", str(path), "--out", str(tmp_path / "o"),
                                 "--coupling", "decoupled"])
    _expect_one_line_error(result, *words)


def test_implausible_values_warn_and_load(recwarn):
    from rotorjax.io.config import ConfigWarning, model_from_dict

    config = copy.deepcopy(BASE)
    config["bearings"][0]["inner"]["clearance"] = 2e-3  # 2 mm: possible, not plausible
    model = model_from_dict(config)
    assert float(model.bearings[0].inner.clearance) == 2e-3
    assert any(issubclass(w.category, ConfigWarning) and "implausibly large" in str(w.message)
               for w in recwarn)


def test_semi_floating_is_read_not_dropped():
    from rotorjax.io.config import model_from_dict

    config = copy.deepcopy(BASE)
    config["bearings"][0]["semi_floating"] = True
    model = model_from_dict(config)
    assert model.bearings[0].semi_floating and not model.bearings[1].semi_floating


RAW_FILES = {
    "binary": (bytes(range(256)) * 4, "not a UTF-8 text file"),
    "latin-1": ("# Lager f\u00fcr den Rotor\n".encode("latin-1"), "not a UTF-8 text file"),
    "invalid TOML": (b"[rotor\nnodes = 1", "not valid TOML"),
    "empty": (b"", "missing key 'rotor'"),
    "duplicate key": (b"[model]\nn_modes = 4\nn_modes = 5\n", "not valid TOML"),
    "top-level value": (b"rotor = 5\nbearings = []\nprobes = {}\n", "rotor: must be a table"),
    "bearings table": (EXAMPLE.read_bytes().replace(b"[[bearings]]", b"[bearings]", 1)
                       .split(b"[[bearings]]")[0], "must be an array of tables"),
}


@pytest.mark.parametrize("name", list(RAW_FILES))
def test_bad_model_file_bytes(name, tmp_path):
    content, words = RAW_FILES[name]
    path = tmp_path / "model.toml"
    path.write_bytes(content)
    result = runner.invoke(app, ["run-up", "--config", str(path), "--out", str(tmp_path / "o")])
    _expect_one_line_error(result, words)


def _npz_bytes(**arrays):
    import io

    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


FE_FILES = {  # housing.npz contents
    "empty": (b"", "housing.fe_file: cannot read"),
    "garbage": (b"not a zip file at all" * 10, "housing.fe_file: cannot read"),
    "npy named npz": (None, "housing.fe_file: cannot read"),
    "truncated npz": (_npz_bytes(M=np.eye(3), K=np.eye(3))[:150], "housing.fe_file"),
    "npz without K": (_npz_bytes(M=np.eye(3)), "housing.fe_file: cannot read"),
    "pickled objects": (_npz_bytes(M=np.array([{"a": 1}], dtype=object)), "housing.fe_file"),
}


@pytest.mark.parametrize("name", [*FE_FILES, "missing file"])
def test_bad_fe_file(name, tmp_path):
    import io

    if name != "missing file":
        content, words = FE_FILES[name]
        if content is None:
            buffer = io.BytesIO()
            np.save(buffer, np.eye(4))
            content = buffer.getvalue()
        (tmp_path / "housing.npz").write_bytes(content)
    else:
        words = "housing.fe_file: cannot read"
    path = tmp_path / "model.toml"
    path.write_text(dump_toml(BASE | {"housing": FE_HOUSING}))
    result = runner.invoke(app, ["run-up", "--config", str(path), "--out", str(tmp_path / "o"),
                                 "--coupling", "coupled"])
    _expect_one_line_error(result, "--config", words)


FLAGS = {
    "rtol -1": (["--rtol", "-1"], "--rtol"), "rtol 0": (["--rtol", "0"], "--rtol"),
    "rtol nan": (["--rtol", "nan"], "--rtol"), "rtol inf": (["--rtol", "inf"], "--rtol"),
    "rtol abc": (["--rtol", "abc"], "--rtol"), "atol 0": (["--atol", "0"], "--atol"),
    "atol -1e-8": (["--atol", "-1e-8"], "--atol"), "atol nan": (["--atol", "nan"], "--atol"),
    "t-end 0": (["--t-end", "0"], "--t-end"), "t-end inf": (["--t-end", "inf"], "--t-end"),
    "t-end nan": (["--t-end", "nan"], "--t-end"), "t-end -1": (["--t-end", "-1"], "--t-end"),
    "t-end abc": (["--t-end", "abc"], "--t-end"),
    "speed-max inf": (["--speed-max", "inf"], "--speed-max"),
    "speed-max nan": (["--speed-max", "nan"], "--speed-max"),
    "speed-max 0": (["--speed-max", "0"], "--speed-max"),
    "ramp-rate inf": (["--ramp-rate", "inf"], "--ramp-rate"),
    "ramp-rate 0": (["--ramp-rate", "0"], "--ramp-rate"),
    "solver unknown": (["--solver", "Euler4"], "--solver"),
    "coupling unknown": (["--coupling", "loose"], "--coupling"),
    "preset unknown": (["--preset", "truck"], "--preset"),
    "config missing": (["--config", "/nonexistent/model.toml"], "--config"),
    "config a folder": (["--config", "/tmp"], "--config"),
    "out a file": (["--out", str(EXAMPLE)], "--out"),
    "out read-only": (["--out", "/proc/rotorjax-out"], "--out"),
    "out under a file": (["--out", str(EXAMPLE / "run")], "--out"),
    "unknown flag": (["--speed", "3"], "--speed"),
    "resume nothing": (["--resume", "--out", "{tmp}/empty"], "nothing to resume"),
}


@pytest.mark.parametrize("name", list(FLAGS))
def test_bad_flag(name, tmp_path):
    args, words = FLAGS[name]
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    if "--out" not in args:
        args += ["--out", str(tmp_path / "o")]
    result = runner.invoke(app, ["run-up", *args, "--no-progress"])
    _expect_one_line_error(result, words)


MODAL_FLAGS = {"n-speeds 1": ["--n-speeds", "1"], "max-speed 0": ["--max-speed-hz", "0"],
               "out a file": ["--out", str(EXAMPLE)], "preset unknown": ["--preset", "truck"]}


@pytest.mark.parametrize("name", list(MODAL_FLAGS))
def test_bad_modal_flag(name):
    _expect_one_line_error(runner.invoke(app, ["modal", *MODAL_FLAGS[name]]))


def _write_result(path, model, t_end=0.2, status="running", solver="Rodas5P", message=""):
    """A result file of the CLI's run of ``model`` (profile and solver of its defaults)."""
    from rotorjax.dynamics.recorder import CHANNEL_DIMS
    from rotorjax.dynamics.runup import run_meta

    profile = rj.LinearRamp(0.0, 3500.0, 10.0)
    meta = run_meta(model, profile, rj.SolverSettings(solver=solver), "rigid", t_end)
    writer = ResultWriter(path, probes=meta.probes, bearings=meta.bearings,
                          clearance_inner=meta.clearance_inner,
                          clearance_outer=meta.clearance_outer, attrs=meta.attrs)
    sizes = {"probe": len(meta.probes), "bearing": 2, "axis": 2, "housing_probe": 0,
             "direction": 3}
    channels = {n: np.zeros((1, *(sizes[d] for d in dims))) for n, dims in CHANNEL_DIMS.items()}
    writer.append(np.zeros(1), channels, {"segment": -1, "state": np.zeros(3),
                                          "num_steps": 0, "num_rejected": 0})
    writer.finish(status, {"run_info": {"message": message}})


def _resume_case(kind, folder):
    from rotorjax.io.config import load_model

    folder.mkdir()
    path = folder / "runup.h5"
    model = load_model(EXAMPLE)
    if kind == "garbage":
        path.write_bytes(b"garbage" * 100)
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "truncated":
        _write_result(path, model)
        path.write_bytes(path.read_bytes()[:800])
    elif kind == "no samples":
        with h5py.File(path, "w") as f:
            f.attrs["status"] = "running"
    elif kind == "another model":
        _write_result(path, rj.presets.passenger_car(n_modes=6))
    elif kind == "another t-end":
        _write_result(path, model, t_end=0.3)
    elif kind == "another solver":
        _write_result(path, model, solver="Kvaerno5")
    elif kind == "stopped by contact":
        _write_result(path, model, status="contact",
                      message="run-up stopped by film contact: at t = 0.1 s")
    elif kind == "max steps":
        _write_result(path, model, status="max_steps")
    elif kind == "non-finite":
        _write_result(path, model, status="non_finite")
    elif kind == "a folder":
        path.mkdir()
    return {"garbage": "not a readable run-up result", "empty": "not a readable",
            "truncated": "not a readable", "no samples": "not a run-up result file",
            "another model": "model differs", "another t-end": "t_end differs",
            "another solver": "solver differs",
            "stopped by contact": "stopped early and stays stopped (run-up stopped by film",
            "max steps": "status max_steps", "non-finite": "status non_finite",
            "a folder": "nothing to resume"}[kind]


RESUMES = ["garbage", "empty", "truncated", "no samples", "another model", "another t-end",
           "another solver", "stopped by contact", "max steps", "non-finite", "a folder"]


@pytest.mark.parametrize("kind", RESUMES)
def test_bad_resume(kind, tmp_path):
    words = _resume_case(kind, tmp_path / "run")
    result = runner.invoke(app, ["run-up", "--config", str(EXAMPLE), "--out",
                                 str(tmp_path / "run"), "--t-end", "0.2", "--resume",
                                 "--no-progress"])
    _expect_one_line_error(result, "--resume", words)


def test_a_second_run_into_a_locked_folder_names_the_holder(tmp_path):
    import os

    with OutputLock(tmp_path / LOCK_FILE):
        result = runner.invoke(app, ["run-up", "--config", str(EXAMPLE), "--out",
                                     str(tmp_path), "--t-end", "0.2", "--no-progress"])
    _expect_one_line_error(result, "--out", f"process {os.getpid()}", "in use by another run")


COMPARE = {
    "missing": None, "not JSON": b"{not json", "binary": bytes(range(256)),
    "a list": b"[1, 2]", "no resonances": json.dumps({"coupling": "coupled"}).encode(),
    "bad peak": json.dumps({"coupling": "x", "housing_resonances": [{"speed_hz": 1}]}).encode(),
    "resonances a number": json.dumps({"housing_resonances": 5}).encode(),
}


@pytest.mark.parametrize("name", list(COMPARE))
def test_bad_compare_input(name, tmp_path):
    good = {"coupling": "coupled", "housing_resonances": []}
    (tmp_path / "good.json").write_text(json.dumps(good))
    bad = tmp_path / "bad"
    bad.mkdir()
    if COMPARE[name] is not None:
        (bad / "summary.json").write_bytes(COMPARE[name])
    result = runner.invoke(app, ["compare", str(bad), str(tmp_path / "good.json")])
    _expect_one_line_error(result, "DECOUPLED" if name in ("missing", "not JSON", "binary",
                                                           "a list") else "cannot compare")


def test_the_catalogue_has_at_least_100_kinds():
    n = (len(MODEL_EDITS) + len(RAW_FILES) + len(FE_FILES) + 1 + len(FLAGS) + len(MODAL_FLAGS)
         + len(RESUMES) + 1 + len(COMPARE))
    assert n >= 100, n
