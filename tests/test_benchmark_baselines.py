"""The benchmark's SciPy baselines integrate rotorjax's equations: the NumPy and the numba
right-hand sides of benchmarks/runup.py equal ``RunUpSystem.vector_field`` at a generic
state (rings off centre and spinning, every film loaded, unbalanced rotor). A baseline
that drifted from the model would make every speed ratio meaningless."""

import importlib.util
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest
from shared_models import small_turbocharger

import rotorjax as rj
from rotorjax.dynamics.system import build_system

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def runup_benchmark():
    spec = importlib.util.spec_from_file_location("runup_benchmark", BENCHMARKS / "runup.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("kind", ["numpy", "numba"])
def test_baseline_rhs_equals_the_rotorjax_rhs(runup_benchmark, kind):
    model = small_turbocharger(unbalance=2e-7)
    profile = rj.LinearRamp(speed_hz_start=0.0, speed_hz_end=2000.0, duration=2.0)
    system = build_system(model)
    constants = runup_benchmark.NumpyConstants.from_system(system, profile)
    rhs = (runup_benchmark.numpy_rhs if kind == "numpy" else runup_benchmark.numba_rhs)(
        constants)
    start = np.asarray(system.initial_state())
    rng = np.random.default_rng(3)
    for t in (0.3, 1.2):
        state = start + 0.3 * rng.standard_normal(start.size)
        want = np.asarray(system.vector_field(t, jnp.asarray(state), profile))
        got = rhs(t, state)
        assert np.abs(want).max() > 1.0  # a loaded, moving state
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-10 * np.abs(want).max())
