"""Gradients through the run-up dynamics (issue 12, part 4): forward mode (jax.jvp with
diffrax ForwardMode) and reverse mode (jax.grad, RecursiveCheckpointAdjoint) of a window
quantity with respect to film, ring and rotor parameters, against central differences.

One small model (test_runup.small_turbocharger), one short window from rest at a
constant 300 Hz, all seven parameters in one vector of log scale factors: three
compiled programs in all (the batched values, the forward and the reverse pass).
"""

import jax
import jax.numpy as jnp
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


@pytest.fixture(scope="module")
def derivatives():
    n = len(PARAMETERS)
    x0 = jnp.zeros(n)
    shifts = STEP * np.eye(n)
    points = jnp.concatenate([x0[None], x0 + shifts, x0 - shifts])
    values = jax.jit(jax.vmap(quantity))(points)  # vmap: the batched solve
    central = (values[1:n + 1] - values[n + 1:]) / (2 * STEP)
    forward = jax.jit(jax.vmap(lambda d: jax.jvp(lambda x: quantity(x, "forward"),
                                                 (x0,), (d,))[1]))(jnp.eye(n))
    reverse = jax.jit(jax.grad(quantity))(x0)
    return values[0], np.asarray(central), np.asarray(forward), np.asarray(reverse)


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
