"""Fitting model parameters to whirl targets (rotorjax.analysis.whirl_calibration).

Check case: the rigid rotor of tests/test_whirl_branches.py (a 1 kg point mass in a
floating ring bearing whose ring is held nearly fixed; one bearing, so its inner-film
whirl is Sub 2). Checks that could fail:

- identifiability: a target computed on a model with a known parameter change (the whirl
  amplitude on its own branch, continued independently) is met by the fit, which
  recovers the change;
- the fit's derivatives (forward mode through the cycle's implicit function theorem,
  Hill's Floquet exponents and the linearised equilibrium's eigenvalues) match central
  differences or, where differences cannot resolve them, JAX's own eigenvalue
  derivative; the equilibrium's eigenvalues differentiate in reverse mode too;
- the bounded parameterisation keeps every factor inside its range;
- a bad range, a bad path or a target the branch does not reach is a clear error.
"""

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from test_whirl_branches import _model as _rigid_rotor

import rotorjax as rj
from rotorjax.analysis.stability_map import linearised
from rotorjax.analysis.whirl_branches import whirl_branches
from rotorjax.analysis.whirl_calibration import (
    CalibrationError,
    FitParameter,
    WhirlTargets,
    _anchors,
    _log_factors,
    _unconstrained_start,
    calibrate_whirl,
    fitted_model,
    predicted,
)
from rotorjax.model.parameter_paths import ParameterPathError, set_parameters

VISCOSITY = FitParameter("inner viscosity", ("bearings.inner.viscosity",), 0.5, 2.0)
SPEED_HZ = 189.5  # on both branches (the cycles grow steeply above the Hopf point)


def _model(inner_viscosity=0.01):
    """The rigid rotor of tests/test_whirl_branches.py with the given inner viscosity."""
    return set_parameters(_rigid_rotor(9.81), ["bearings.inner.viscosity"], [inner_viscosity])


MAP = {"speed_range_hz": (20.0, 2000.0), "n_speeds": 24}  # the tests' stability map


def _branch_amplitude(model, speed_hz):
    branch = whirl_branches(model, step=0.5, max_points=60, stability=False, **MAP).branches[0]
    return branch.interpolate("inner_amplitude", speed_hz)[0][0]


def test_the_fit_recovers_a_known_viscosity_change():
    factor = 1.15
    # the whirl amplitude at a speed just above the Hopf point depends on the viscosity
    # (the Hopf point moves), the whirl frequency hardly (a nearly fixed ring: ~0.51x)
    truth = _branch_amplitude(_model(0.01 * factor), SPEED_HZ)
    targets = WhirlTargets(sub2_frequency_hz=(), sub2_amplitude=((SPEED_HZ, truth),),
                           sub3_onset_hz=None)
    cal = calibrate_whirl(_model(), (VISCOSITY,), targets, steps=80, learning_rate=0.3, decay=0.95,
                          tolerance=1e-14, branch_step=0.5, max_points=60, progress=False,
                          **MAP)
    start = float(cal.history[0].values["sub2_amplitude"][0])
    assert abs(start - truth) > 0.1 * truth  # the change is visible
    assert cal.factors[0] == pytest.approx(factor, rel=2e-3)
    assert cal.values[0] == pytest.approx(0.01 * factor, rel=2e-3)
    assert cal.best.loss < 1e-8
    assert float(cal.model.bearings[0].inner.viscosity) == pytest.approx(cal.values[0])
    assert "inner viscosity" in cal.table()


def _growth_by_jax_eigvals(log_viscosity, speed_hz=300.0):
    """Largest growth rate of the linearised equilibrium, through JAX's own ``eigvals``
    derivative (an implementation independent of rotorjax.linalg.eigen.eig)."""
    model = fitted_model(_model(), (VISCOSITY,), jnp.atleast_1d(log_viscosity))
    _, J = linearised(rj.build_system(model), speed_hz)
    return jnp.max(jnp.real(jnp.linalg.eigvals(J)))


@functools.cache
def _independent_growth():
    """``_growth_by_jax_eigvals`` at the start and its derivative, from one (eager) jvp,
    shared by the two tests that check against them (the eager pass takes seconds)."""
    value, slope = jax.jvp(_growth_by_jax_eigvals, (0.0,), (1.0,))
    return float(value), float(slope)


@pytest.mark.slow
def test_fit_derivatives_match_central_differences():
    model = _model()
    targets = WhirlTargets(sub2_frequency_hz=((SPEED_HZ, 96.0),), sub3_onset_hz=None,
                           sub2_until_hz=300.0)
    anchors, phase_index, _ = _anchors(model, targets, step=0.5, max_points=60, **MAP)
    # the stability term on the same cycle (this model's cycles keep their stability, so
    # the fit's own start would refuse an onset target; the derivative is what is tested)
    anchors = eqx.tree_at(lambda a: a.onset_cycle, anchors, anchors.cycles[0])
    targets = WhirlTargets(sub2_frequency_hz=((SPEED_HZ, 96.0),), sub3_onset_hz=SPEED_HZ,
                           sub2_until_hz=300.0)
    params = (VISCOSITY,)

    @eqx.filter_jit
    def values(log_factors):
        out, _ = predicted(fitted_model(model, params, log_factors), targets, anchors,
                           phase_index)
        return jnp.stack([out["sub2_frequency_hz"][0], out["sub3_onset_growth"],
                          out["until_growth"]])

    # forward mode (one parameter: jacfwd's one tangent) and the values for the central
    # differences from one compiled jvp: its primal outputs are the values themselves
    # (the Newton solves and eigenvalues as in a plain call; the tangents do not feed
    # back), one compile instead of a jvp and a plain program (11 s of this test's 66 s)
    value_and_slope = jax.jit(lambda x: jax.jvp(values, (x,), (jnp.ones(1),)))
    jac = np.asarray(value_and_slope(jnp.zeros(1))[1])[:, None]
    assert np.all(np.abs(jac) > 0)
    # cycle frequency and Floquet growth rate against central differences; the ring's
    # stiff outer film puts eigenvalues of -2e13 1/s into the Jacobian, so a growth rate
    # of the equilibrium (~100 1/s) is not resolved by differences: it is checked
    # against JAX's own eigenvalue derivative instead
    h = 1e-3
    e = np.array([h])
    fd = (np.asarray(value_and_slope(jnp.asarray(e))[0])
          - np.asarray(value_and_slope(jnp.asarray(-e))[0])) / (2 * h)
    np.testing.assert_allclose(jac[:2, 0], fd[:2], rtol=5e-3)
    assert jac[2, 0] == pytest.approx(_independent_growth()[1], rel=1e-4)  # rounding: see above


def test_equilibrium_eigenvalues_differentiate_in_reverse_mode():
    def growth(log_viscosity):
        model = fitted_model(_model(), (VISCOSITY,), jnp.atleast_1d(log_viscosity))
        lin = rj.linear_stability(rj.build_system(model), 300.0)
        return jnp.max(jnp.real(lin.eigenvalues))

    g = jax.jit(jax.grad(growth))(0.0)
    value, slope = _independent_growth()
    assert float(growth(0.0)) == pytest.approx(value, rel=1e-10)
    assert float(g) == pytest.approx(slope, rel=1e-4)


def test_bounded_factors_stay_in_range():
    params = (VISCOSITY, FitParameter("x", ("bearings.inner.clearance",), 0.9, 1.2))
    z0 = _unconstrained_start(params)
    np.testing.assert_allclose(np.asarray(_log_factors(z0, params)), 0.0, atol=1e-12)
    for z in (jnp.array([-50.0, 50.0]), jnp.array([50.0, -50.0])):
        f = np.exp(np.asarray(_log_factors(z, params)))
        assert 0.5 - 1e-12 <= f[0] <= 2.0 + 1e-12 and 0.9 - 1e-12 <= f[1] <= 1.2 + 1e-12


def test_bad_inputs_are_clear_errors():
    with pytest.raises(ValueError, match="lower < 1 < upper"):
        FitParameter("v", ("bearings.inner.viscosity",), 1.1, 2.0)
    with pytest.raises(ParameterPathError):
        calibrate_whirl(_model(), (FitParameter("v", ("bearings.inner.viscosty",), 0.5, 2.0),),
                        progress=False)
    with pytest.raises(ValueError, match="at least one"):
        calibrate_whirl(_model(), (), progress=False)
    far = WhirlTargets(sub2_frequency_hz=((1.0e5, 4.0e4),), sub3_onset_hz=None)
    with pytest.raises(CalibrationError, match="does not pass"):
        calibrate_whirl(_model(), (VISCOSITY,), far, branch_step=0.5, max_points=20,
                        progress=False, **MAP)


def test_the_calibration_example_starts_from_the_previous_preset():
    import importlib.util
    from pathlib import Path

    from rotorjax.presets import JOURNAL_DIAMETER, JOURNAL_ELEMENTS, passenger_car

    path = Path(__file__).parents[1] / "examples" / "calibrate_preset.py"
    spec = importlib.util.spec_from_file_location("calibrate_preset", path)
    example = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(example)
    start = example.starting_model()
    d = np.asarray(start.rotor.shaft.outer_diameters)
    np.testing.assert_allclose(d[list(JOURNAL_ELEMENTS)], 7e-3)
    assert float(start.bearings[0].outer.length) == pytest.approx(5.9e-3)
    # the preset is the start with the fitted factors on the example's parameters
    params = (example.JOURNAL, example.OUTER_LENGTH)
    factors = jnp.log(jnp.array([JOURNAL_DIAMETER / 7e-3, 5.8 / 5.9]))
    moved = fitted_model(start, params, factors)
    preset = passenger_car()
    np.testing.assert_allclose(np.asarray(moved.rotor.shaft.outer_diameters),
                               np.asarray(preset.rotor.shaft.outer_diameters), rtol=1e-12)
    for bearing, ref in zip(moved.bearings, preset.bearings, strict=True):
        assert float(bearing.outer.length) == pytest.approx(float(ref.outer.length), rel=1e-12)
