"""The names as types: ``rotorjax.Regime`` (Sub 1/2/3) and ``rotorjax.Coupling``
(rigid / decoupled / coupled). Both parse either spelling, reject anything else with the
valid names, and equal the strings that files store; the modules that name a regime or
a coupling build their names from the types (no string literal of their own)."""

import ast
import inspect
import json
import pathlib
import re

import pytest
from shared_models import SETTINGS, small_turbocharger

import rotorjax as rj
from rotorjax import Coupling, Regime

SOURCE = pathlib.Path(rj.__file__).parent


@pytest.mark.parametrize("regime", list(Regime))
def test_a_regime_round_trips_both_spellings(regime):
    n = regime.code
    assert regime.value == f"sub{n}" and regime.label == f"Sub {n}" and regime.row == n - 1
    for name in (regime, regime.value, regime.label, f"SUB{n}", f" sub_{n} ", f"sub-{n}"):
        assert Regime.parse(name) is regime
    assert Regime.parse(regime.label).value == regime.value  # label -> key
    assert Regime.parse(regime.value).label == regime.label  # key -> label
    assert Regime.from_code(n) is regime
    assert regime == regime.value and f"{regime}" == regime.value
    assert regime.value in {regime} and {regime: 1}[regime.value] == 1
    assert json.dumps({regime: regime}) == json.dumps({regime.value: regime.value})


@pytest.mark.parametrize("bad", ["sub4", "Sub 0", "sub", "Sub 1 2", "", "other", None, 2])
def test_a_bad_regime_name_is_a_clear_error(bad):
    with pytest.raises(ValueError, match=r"^where: unknown regime .*; choose from sub1, "
                                         r"sub2, sub3 \(or Sub 1, Sub 2, Sub 3\)$"):
        Regime.parse(bad, "where")


def test_regime_taking_functions_take_either_spelling():
    from rotorjax.analysis.design import excitation_band
    from rotorjax.analysis.regimes import parse_regimes

    assert parse_regimes("Sub 2") == (Regime.SUB2,)
    assert parse_regimes(["sub1", "Sub 3"]) == (Regime.SUB1, Regime.SUB3)

    class Track:  # the one thing excitation_band reads
        freq_hz = [[1.0, 2.0], [10.0, 30.0], [float("nan"), 5.0]]

    assert excitation_band(Track, "Sub 2") == excitation_band(Track, ("sub2",)) == (10.0, 30.0)
    assert excitation_band(Track, (Regime.SUB2, "sub3")) == (5.0, 30.0)
    with pytest.raises(ValueError, match="regimes: unknown regime 'sub5'"):
        excitation_band(Track, ("sub5",))


def test_the_regime_constants_are_built_from_the_type():
    from rotorjax.analysis import (
        design,
        operating_points,
        order_tracks,
        resonance,
        stability_map,
        subsync,
        sweep_summary,
        whirl_branches,
    )
    from rotorjax.plots import orders, sweep

    assert subsync.REGIMES == tuple(Regime)
    assert all(type(r) is Regime for r in subsync.REGIMES)
    assert [type(v) for v in stability_map.REGIME_NAMES.values()] == [str, *[Regime] * 3]
    assert resonance.SUBSYNC_NAMES == order_tracks.LINES[1:] == tuple(r.label for r in Regime)
    assert set(orders.LINE_COLOURS) == set(order_tracks.LINES)
    assert sweep.REGIME_CATEGORIES[1:4] == resonance.SUBSYNC_NAMES
    assert operating_points.INNER_REGIMES == (Regime.SUB1, Regime.SUB2)
    assert sweep_summary.SUB2_FREQ == f"{Regime.SUB2.value}_freq_hz"
    defaults = {
        "whirl_branches": inspect.signature(whirl_branches.whirl_branches)
        .parameters["regimes"].default,
        "excitation_band": inspect.signature(design.excitation_band)
        .parameters["regimes"].default,
        "line_amplitude": (inspect.signature(design.line_amplitude)
                           .parameters["regime"].default,),
    }
    for name, default in defaults.items():
        assert all(type(r) is Regime for r in default), name


def _string_constants(path):
    """The string constants of a module's code, docstrings left out."""
    tree = ast.parse(path.read_text())
    docstrings = {id(node.body[0].value) for node in ast.walk(tree)
                  if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef)
                  and node.body and isinstance(node.body[0], ast.Expr)
                  and isinstance(node.body[0].value, ast.Constant)}
    return [node.value for node in ast.walk(tree) if isinstance(node, ast.Constant)
            and isinstance(node.value, str) and id(node) not in docstrings]


REGIME_MODULES = ["analysis/subsync.py", "analysis/stability_map.py",
                  "analysis/whirl_branches.py", "analysis/sweep_summary.py", "io/sweeps.py",
                  "analysis/design/band.py", "analysis/design/line_check.py", "analysis/resonance.py", "analysis/order_tracks.py",
                  "analysis/operating_points.py", "analysis/summary.py", "plots/orders.py",
                  "plots/sweep.py", "plots/subsync.py"]
COUPLING_MODULES = ["dynamics/system.py", "dynamics/runup.py", "dynamics/sweep.py",
                    "io/runs.py", "io/sweeps.py", "io/audio.py", "io/export.py",
                    "analysis/housing_summary.py", "analysis/orbit_stability.py",
                    "analysis/stability_map.py", "analysis/whirl_branches.py",
                    "analysis/summary.py", *(f"cli/{p.name}" for p in (SOURCE / "cli").glob("*.py"))]


@pytest.mark.parametrize("module", REGIME_MODULES)
def test_no_module_spells_a_regime_itself(module):
    spelled = [s for s in _string_constants(SOURCE / module)
               if re.fullmatch(r"sub\s?[123]", s, flags=re.IGNORECASE)]
    assert not spelled, f"{module}: {spelled} (use rotorjax.Regime)"


@pytest.mark.parametrize("module", COUPLING_MODULES)
def test_no_module_spells_a_coupling_itself(module):
    spelled = [s for s in _string_constants(SOURCE / module) if s in set(Coupling)]
    assert not spelled, f"{module}: {spelled} (use rotorjax.Coupling)"


def test_the_coupling_names_and_the_coupling_of_the_ode():
    assert [c.value for c in Coupling] == ["rigid", "decoupled", "coupled"]
    assert [c.dynamics for c in Coupling] == [Coupling.RIGID, Coupling.RIGID, Coupling.COUPLED]
    assert [c.uses_housing for c in Coupling] == [False, True, True]
    for coupling in Coupling:
        for name in (coupling, coupling.value, coupling.value.upper(), f" {coupling.value}"):
            assert Coupling.parse(name) is coupling
    for bad in ("loose", "rigid shells", "", None, 1):
        with pytest.raises(ValueError, match=r"^--coupling: choose from rigid, decoupled, "
                                             r"coupled, got "):
            Coupling.parse(bad, "--coupling")


def test_result_files_record_the_coupling_of_the_ode():
    from rotorjax.dynamics.runup import run_meta

    model, profile = small_turbocharger(), rj.LinearRamp(0.0, 100.0, 1.0)
    for coupling, recorded in (("rigid", "rigid"), (Coupling.RIGID, "rigid"),
                               ("decoupled", "rigid"), (Coupling.DECOUPLED, "rigid")):
        stored = run_meta(model, profile, SETTINGS, coupling, 0.1).attrs["coupling"]
        assert stored == recorded and type(stored) is str
    with pytest.raises(ValueError, match="coupling: choose from"):
        run_meta(model, profile, SETTINGS, "loose", 0.1)
