import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

import rotorjax  # noqa: F401  (enables float64)
from rotorjax.dynamics.speed import ConstantSpeed, LinearRamp, TabulatedSpeed


def test_linear_ramp_matches_paper_rate_and_integrates_to_angle():
    ramp = LinearRamp()
    assert ramp.rate_hz_per_s == pytest.approx(350.0)
    assert float(ramp.speed_hz(10.0)) == pytest.approx(3500.0)
    assert float(ramp.speed_hz(1.4)) == pytest.approx(490.0)
    for t in (0.3, 5.4, 10.0, 11.0):
        expected, _ = quad(lambda s: float(ramp.omega(s)), 0.0, t, limit=200)
        assert float(ramp.angle(t)) == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize(
    "profile",
    [
        LinearRamp(speed_hz_start=10.0, speed_hz_end=500.0, duration=2.0),
        TabulatedSpeed([0.0, 0.5, 1.0, 2.0], [0.0, 100.0, 100.0, 400.0]),
        ConstantSpeed(speed_hz_value=250.0, duration=1.0),
    ],
)
def test_domega_and_angle_are_derivative_and_integral_of_omega(profile):
    ts = jnp.array([0.1, 0.7, 1.3, 1.9])
    d_omega_ad = jax.vmap(jax.grad(profile.omega))(ts)
    np.testing.assert_allclose(jax.vmap(profile.domega)(ts), d_omega_ad, rtol=1e-10, atol=1e-9)
    d_angle_ad = jax.vmap(jax.grad(profile.angle))(ts)
    np.testing.assert_allclose(d_angle_ad, jax.vmap(profile.omega)(ts), rtol=1e-10)


def test_profiles_work_under_jit_and_grad_of_parameter():
    def top_angle(end_hz):
        return LinearRamp(0.0, end_hz, 10.0).angle(10.0)

    # angle(T) = 2 pi * end_hz * T / 2  ->  d/d(end_hz) = pi T
    assert float(jax.jit(jax.grad(top_angle))(3500.0)) == pytest.approx(np.pi * 10.0)


def test_tabulated_speed_rejects_bad_tables():
    with pytest.raises(ValueError, match="increasing"):
        TabulatedSpeed([0.0, 1.0, 1.0], [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="start at 0"):
        TabulatedSpeed([0.5, 1.0], [0.0, 1.0])
    with pytest.raises(ValueError, match="equal length"):
        TabulatedSpeed([0.0, 1.0], [0.0])
    with pytest.raises(ValueError, match="duration"):
        LinearRamp(duration=0.0)


def test_profiles_at_other_speeds_reuse_the_compiled_function():
    """Profile parameters are traced leaves, also for equinox.filter_jit (which makes
    Python floats static): a second speed, ramp or duration does not trace again, and a
    batch of speeds vmaps."""
    import equinox as eqx

    traces = []

    @eqx.filter_jit
    def angle_at(profile, t):
        traces.append(type(profile).__name__)
        return profile.angle(t)

    # (times as arrays too: filter_jit makes a Python float argument static)
    assert float(angle_at(ConstantSpeed(100.0), 0.5)) == pytest.approx(2 * np.pi * 50.0)
    assert float(angle_at(ConstantSpeed(300.0, duration=2.0), 0.5)) == pytest.approx(
        2 * np.pi * 150.0)
    assert float(angle_at(LinearRamp(0.0, 3500.0, 10.0), jnp.asarray(10.0))) == pytest.approx(
        np.pi * 35000.0)
    assert float(angle_at(LinearRamp(100.0, 200.0, 2.0), jnp.asarray(2.0))) == pytest.approx(
        2 * np.pi * 300.0)
    assert traces == ["ConstantSpeed", "LinearRamp"]
    assert isinstance(LinearRamp().t_end, float) and LinearRamp().t_end == 10.0
    speeds = jnp.array([100.0, 200.0])
    angles = jax.vmap(lambda s: ConstantSpeed(s).angle(0.25))(speeds)
    np.testing.assert_allclose(angles, 2 * np.pi * 0.25 * speeds, rtol=1e-14)
