"""The layers of docs/architecture.md, checked on the source: module-level imports point
one way, linalg -> model -> reduction -> dynamics -> analysis -> the faces (io, plots,
cli); presets build models only. Imports inside functions (lazy delegates such as a
result's ``.plot()``) are allowed and not checked. Nothing cites the design notes that
are not part of the repository."""

import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).parents[1]
SOURCE = ROOT / "src" / "rotorjax"
LAYERS = ("linalg", "model", "presets", "reduction", "dynamics", "analysis", "face")
FACES = ("io", "plots", "cli", "__main__")
BELOW_EVERYTHING = ("_runtime", "_version")


def _layer(module: str):
    parts = module.split(".")
    if parts[0] != "rotorjax" or len(parts) == 1:
        return None
    top = parts[1]
    if top in FACES:
        return "face"
    if top in BELOW_EVERYTHING:
        return "base"
    return top


def _modules():
    for path in sorted(SOURCE.rglob("*.py")):
        parts = path.relative_to(SOURCE).with_suffix("").parts
        name = ".".join(("rotorjax", *parts)).removesuffix(".__init__")
        yield name, path


def _module_level_imports(path):
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module


@pytest.mark.parametrize("name, path", list(_modules()), ids=lambda v: str(v))
def test_module_level_imports_point_down_the_layers(name, path):
    mine = _layer(name)
    if mine in (None, "base") or name == "rotorjax":
        return  # the package itself re-exports every layer
    assert mine in LAYERS, f"{name}: in no layer of docs/architecture.md"
    for imported in _module_level_imports(path):
        theirs = _layer(imported)
        if theirs in (None, "base"):
            continue
        assert theirs in LAYERS, f"{name} imports {imported}: in no layer"
        assert LAYERS.index(theirs) <= LAYERS.index(mine), (
            f"{name} ({mine}) imports {imported} ({theirs}), a layer above it")


def test_nothing_cites_notes_outside_the_repository():
    cited = ("PHYSICS.md", "NUMERICS.md", "TARGETS.md", "ARCHITECTURE.md", "STYLE.md",
             "../shared", "shared/design", "shared/seed")
    files = [*SOURCE.rglob("*.py"), *(ROOT / "docs").glob("*.md"), ROOT / "README.md",
             *(ROOT / "tests").glob("*.py"), *(ROOT / "examples").glob("*"),
             *(ROOT / "benchmarks").glob("*.py")]
    this = pathlib.Path(__file__)
    found = [f"{path.relative_to(ROOT)}: {word}" for path in files if path != this
             and path.is_file() for word in cited if word in path.read_text(errors="ignore")]
    assert not found, found


def test_the_documented_channel_schema_is_the_code_s():
    from rotorjax.dynamics.recorder import CHANNELS

    text = (ROOT / "docs" / "results.md").read_text()
    for name, channel in CHANNELS.items():
        dims = ", ".join(("time", *channel.dims))
        unit = "-" if channel.units == "1" else channel.units
        assert f"| `{name}` | {dims} | {unit} |" in text, name
