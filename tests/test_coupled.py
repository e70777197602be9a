"""Coupled run-up: rotor, rings and housing modes in one ODE (paper Sec. 3.2)."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from shared_models import SETTINGS, small_turbocharger

import rotorjax as rj
from rotorjax.analysis.housing_summary import coupled_housing_response
from rotorjax.reduction.housing import reduce_housing

PROFILE = rj.LinearRamp(60.0, 60.0, 0.1)


@pytest.fixture(scope="module")
def housing():
    return reduce_housing(rj.passenger_car_housing(), n_modes=6)


def _with_housing(housing, stiffness_factor=1.0):
    model = small_turbocharger(wheel_masses=(0.1, 0.03))
    stiff = eqx.tree_at(lambda h: h.model.K, housing, housing.model.K * stiffness_factor)
    return eqx.tree_at(lambda m: m.housing, model, stiff, is_leaf=lambda x: x is None)


def test_stiff_housing_reproduces_the_rigid_shell_run_up(housing):
    model = _with_housing(housing, stiffness_factor=1e4)
    rigid = rj.run_up(model, PROFILE, settings=SETTINGS, progress=False)
    coupled = rj.run_up(model, PROFILE, settings=SETTINGS, coupling="coupled", progress=False)
    assert rigid.status == coupled.status == "ok"
    clearance = model.bearings[0].inner.clearance
    np.testing.assert_allclose(coupled["journal_disp"].values, rigid["journal_disp"].values,
                               atol=2e-3 * clearance)
    assert np.abs(coupled["shell_disp"].values).max() < 1e-3 * clearance
    assert np.abs(rigid["shell_disp"].values).max() == 0.0
    assert rigid.data.sizes["housing_probe"] == 0


def test_flexible_housing_deflects_quasi_statically_under_the_shell_forces(housing):
    model = _with_housing(housing)
    coupled = rj.run_up(model, PROFILE, settings=SETTINGS, coupling="coupled", progress=False)
    assert coupled.status == "ok"
    end = coupled.data.isel(time=-1)
    S = np.asarray(housing.shell_map).reshape(4, -1)
    compliance = S @ np.linalg.solve(np.asarray(housing.K), S.T)
    expected = compliance @ end["shell_force"].values.reshape(-1)
    np.testing.assert_allclose(end["shell_disp"].values.reshape(-1), expected,
                               atol=0.02 * np.abs(expected).max())
    # The shell carries the weight of the rotor and rings: it sags (y < 0).
    assert np.all(end["shell_disp"].sel(axis="y").values < 0)
    # The housing measurement points follow the same static compliance.
    P = np.asarray(housing.probe_map).reshape(3 * len(housing.probe_names), -1)
    expected_probe = P @ np.linalg.solve(np.asarray(housing.K), S.T) @ (
        end["shell_force"].values.reshape(-1))
    assert list(coupled["housing_probe"].values) == list(housing.probe_names)
    np.testing.assert_allclose(end["housing_probe_disp"].values.reshape(-1), expected_probe,
                               atol=0.02 * np.abs(expected_probe).max())
    response = coupled_housing_response(coupled)
    assert response.probe_names == housing.probe_names
    np.testing.assert_array_equal(np.asarray(response.probe_disp),
                                  coupled["housing_probe_disp"].values)


def test_coupling_needs_a_housing():
    with pytest.raises(ValueError, match="needs a model with a housing"):
        rj.build_system(small_turbocharger(), coupling="coupled")
    with pytest.raises(ValueError, match="coupling: choose from rigid, decoupled, coupled"):
        rj.build_system(small_turbocharger(), coupling="loose")


def test_a_decoupled_system_is_the_rigid_shell_one(housing):
    """Decoupled = the rigid-shell dynamics (its housing is driven afterwards): the
    housing of the model is no state, as with rigid."""
    model = _with_housing(housing)
    for coupling in ("decoupled", rj.Coupling.DECOUPLED, rj.Coupling.RIGID):
        assert rj.build_system(model, coupling).layout.n_housing == 0
    assert rj.build_system(model, rj.Coupling.COUPLED).layout.n_housing == housing.M.shape[0]


def test_coupled_system_state_includes_the_housing_modes(housing):
    system = rj.build_system(_with_housing(housing), coupling="coupled")
    assert system.layout.n_housing == housing.M.shape[0]
    x = system.initial_state()
    assert system.vector_field(0.0, x, PROFILE).shape == x.shape
    assert jnp.all(jnp.isfinite(system.vector_field(0.0, x, PROFILE)))
