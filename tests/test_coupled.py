"""Coupled run-up: rotor, rings and housing modes in one ODE (paper Sec. 3.2)."""

import equinox as eqx
import jax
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


class _OwnCoordinates(eqx.Module):
    """The reduced housing without its modal form (no ``modes``): the coupled system keeps
    its Craig-Bampton coordinates, dense ``M, K, C``."""

    M: jnp.ndarray
    K: jnp.ndarray
    C: jnp.ndarray
    shell_map: jnp.ndarray
    probe_map: jnp.ndarray


def test_the_modal_housing_is_a_diagonal_plus_the_shell_forces_in_the_jacobian(housing):
    """The coupled system takes the housing in its modal coordinates, where the housing's
    velocity rows of the Jacobian are the modal damping and stiffness diagonals plus the
    shell-force input columns times the film slopes (what the linear solves assume,
    rotorjax.dynamics.rosenbrock.DiagonalSubsystem): checked at a generic state, every
    film loaded and moving; the Craig-Bampton form has no such structure."""
    system = rj.build_system(_with_housing(housing), coupling="coupled")
    assert system.housing_modal
    U, d_v, d_z = (np.asarray(a) for a in system.housing_structure())
    x = system.initial_state() + 0.3 * jax.random.normal(jax.random.key(3), (system.layout.size,))
    _, jac, _ = system.linearise(0.004, x, PROFILE)
    sl = system.layout.slices()
    rows = np.asarray(jac)[sl["v_housing"]]
    outside_inputs = np.eye(U.shape[0]) - U @ np.linalg.pinv(U)
    for columns, diagonal in ((sl["v_housing"], d_v), (sl["z_housing"], d_z)):
        film_part = rows[:, columns] - np.diag(diagonal)
        assert np.abs(film_part).max() > 1e-3 * np.abs(diagonal).max()  # the films are there
        assert np.abs(outside_inputs @ film_part).max() < 1e-12 * np.abs(rows).max()
    own = rj.build_system(_with_own_coordinates(housing), coupling="coupled")
    assert not own.housing_modal and own.housing_structure() is None


def _with_own_coordinates(housing):
    model = _with_housing(housing)
    h = model.housing
    return eqx.tree_at(lambda m: m.housing, model,
                       _OwnCoordinates(h.M, h.K, h.C, h.shell_map, h.probe_map))


def test_modal_and_craig_bampton_housing_coordinates_give_the_same_coupled_solve(housing):
    """The same coupled equations in the housing's modal coordinates (the default, solved
    with the structured inverse) and in its Craig-Bampton ones (dense block inverse): the
    same journal, shell and housing-probe motion over a window from rest."""
    settings = rj.SolverSettings(rtol=1e-9, atol=1e-11)
    ts = jnp.linspace(0.002, 0.02, 10)
    solves = {}
    for name, model in (("modal", _with_housing(housing)), ("own", _with_own_coordinates(housing))):
        system = rj.build_system(model, coupling="coupled")
        solves[name] = rj.solve_window(system, PROFILE, system.initial_state(), 0.0, 0.02, ts,
                                       settings)
    clearance = float(system.length_scale)  # the smallest film clearance
    for channel in ("journal_disp", "shell_disp", "ring_disp"):
        np.testing.assert_allclose(solves["modal"].channels[channel],
                                   solves["own"].channels[channel], rtol=0,
                                   atol=1e-6 * clearance)
    probe = np.asarray(solves["own"].channels["housing_probe_disp"])
    np.testing.assert_allclose(solves["modal"].channels["housing_probe_disp"], probe,
                               rtol=0, atol=1e-6 * np.abs(probe).max())
    assert np.abs(np.asarray(solves["own"].channels["shell_disp"])).max() > 5e-4 * clearance



def test_a_coupled_solve_differentiates_through_the_modal_housing(housing):
    """Forward mode through the coupled solve with respect to the housing stiffness: its
    modes (rotorjax.linalg.eigen's own derivative), the modal form and the structured
    solves, against central differences."""
    import diffrax as dfx

    settings = rj.SolverSettings(rtol=1e-10, atol=1e-12)
    ts = jnp.linspace(0.001, 0.005, 5)

    def shell_motion(scale):
        model = _with_housing(housing, stiffness_factor=scale)
        system = rj.build_system(model, "coupled")
        window = rj.solve_window(system, PROFILE, system.initial_state(), 0.0, 0.005, ts,
                                 settings, adjoint=dfx.ForwardMode())
        return jnp.sum(window.channels["shell_disp"][-1] ** 2) * 1e18  # [um^2]

    _, derivative = jax.jvp(shell_motion, (1.0,), (1.0,))
    step = 1e-4
    central = (shell_motion(1.0 + step) - shell_motion(1.0 - step)) / (2 * step)
    assert abs(float(central)) > 1.0  # the shells move with the housing's stiffness
    np.testing.assert_allclose(float(derivative), float(central), rtol=1e-5)
