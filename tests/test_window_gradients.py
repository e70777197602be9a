"""Gradients through the run-up dynamics (issue 12, part 4): forward mode (jax.jvp with
diffrax ForwardMode) and reverse mode (jax.grad, RecursiveCheckpointAdjoint) of a window
quantity with respect to film, ring and rotor parameters, against central differences.

One small model (test_runup.small_turbocharger), one short window from rest at a
constant 300 Hz, all seven parameters in one vector of log scale factors: two
compiled programs in all (the forward pass, batched over the base point and the
central-difference shifts, whose primal outputs are the values; the reverse pass).
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_runup import small_turbocharger

import rotorjax as rj
from rotorjax.analysis.window_quantity import GRADIENT_PARAMETERS

PARAMETERS = list(GRADIENT_PARAMETERS.values())  # every bearing / unbalance together
BASE = small_turbocharger(unbalance=2e-7, wheel_masses=(0.1, 0.03))
STEP = 1e-4  # central differences in log scale


def scaled_model(log_scale):
    """BASE with parameter k multiplied by exp(log_scale[k])."""
    return rj.scale_parameters(BASE, PARAMETERS, log_scale)


def quantity(log_scale, adjoint="reverse"):
    """RMS inner eccentricity over 1-2 ms from rest at 300 Hz (the journals lift off)."""
    return rj.window_quantity(scaled_model(log_scale), "rms_inner_eccentricity",
                              speed_hz=300.0, t_start=1e-3, t_end=2e-3, n_samples=5,
                              adjoint=adjoint)


CHILD = Path(__file__).parent / "_window_gradients_child.py"
TIMEOUT_S = 900  # the two programs compile and run in about a minute


@pytest.fixture(scope="module")
def derivatives(tmp_path_factory):
    """Values, central differences, forward and reverse derivatives, from a child process
    (tests/_window_gradients_child.py says why)."""
    out = tmp_path_factory.mktemp("window_gradients") / "derivatives.npz"
    try:
        subprocess.run([sys.executable, str(CHILD), str(out)], check=True,
                       timeout=TIMEOUT_S, cwd=CHILD.parent)
    except subprocess.TimeoutExpired:
        pytest.fail(f"the window derivatives did not finish in {TIMEOUT_S} s (XLA:CPU "
                    "deadlock of the batched solve?)")
    data = np.load(out)
    return float(data["value"]), data["central"], data["forward"], data["reverse"]


@pytest.mark.slow
def test_forward_mode_matches_central_differences(derivatives):
    value, central, forward, _ = derivatives
    assert 0.01 < float(value) < 1.0
    np.testing.assert_allclose(forward, central, rtol=1e-5, atol=1e-7)
    # every parameter moves the eccentricity (a dropped path would give zero)
    assert np.all(np.abs(central) > 1e-5)


@pytest.mark.slow
def test_reverse_mode_matches_forward_mode_and_central_differences(derivatives):
    _, central, forward, reverse = derivatives
    np.testing.assert_allclose(reverse, forward, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(reverse, central, rtol=1e-5, atol=1e-7)


def test_window_quantity_rejects_bad_input():
    with pytest.raises(ValueError, match="quantity"):
        rj.window_quantity(BASE, "peak", speed_hz=300.0, t_end=1e-3)
    with pytest.raises(ValueError, match="probe"):
        rj.window_quantity(BASE, "orbit_amplitude", probe="turbine_nose", speed_hz=300.0,
                           t_end=1e-3)
    with pytest.raises(ValueError, match="window"):
        rj.window_quantity(BASE, speed_hz=300.0, t_start=2e-3, t_end=1e-3)
    with pytest.raises(ValueError, match="adjoint"):
        rj.window_quantity(BASE, speed_hz=300.0, t_end=1e-3, adjoint="backwards")
