"""The run-up right-hand side in its folded form (rotorjax.dynamics.system, film_bank).

The folded form (matrices taken at build time, all films as one batch) must equal the
readable equations (``RunUpSystem.assemble`` with each bearing's ``forces``) to rounding,
and ``linearise`` must equal forward-mode derivatives of that readable form, for rigid
and coupled systems and semi-floating rings, under jit, vmap and grad.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from shared_models import small_turbocharger

from rotorjax.dynamics.speed import LinearRamp
from rotorjax.dynamics.system import OMEGA_REF, build_system, unbalance_coefficients

PROFILE = LinearRamp(0.0, 3500.0, 10.0)
T = 2.3


def readable_rhs(system, t, x):
    """The equations as written: each bearing's film forces, then ``assemble``."""
    _, forces = system.bearing_forces(t, x, PROFILE)
    outputs = jnp.concatenate([forces.on_journal, forces.on_ring,
                               forces.ring_torque[:, None], forces.on_shell], axis=1)
    omega, domega = PROFILE.omega(t), PROFILE.domega(t)
    return system.assemble(x, outputs, omega, domega,
                           unbalance_coefficients(omega, domega, PROFILE.angle(t)))


def random_state(system, seed=0, size=0.3):
    x = size * np.random.default_rng(seed).standard_normal(system.layout.size)
    x[system.layout.slices()["w_ring"]] = 2.0  # rings spinning at ~2 kHz
    return jnp.asarray(x)


def assert_structural_rows(system):
    """``A_1``, ``A_2`` and ``F_u`` vanish off the speed rows, ``Q`` off the force rows, and
    the kinematic rows of ``A_0`` are ``omega_ref e_v``: the products of ``linearise`` and
    the right-hand side skip or shortcut those rows."""
    n = system.layout.size
    off_speed = np.ones(n, bool)
    off_speed[system._speed_rows()] = False
    off_force = np.ones(n, bool)
    off_force[system._force_rows()] = False
    assert off_speed.sum() > 0 and off_force.sum() > 0
    for matrix in (system.linear_matrices[1], system.linear_matrices[2],
                   system.unbalance_forcing):
        assert np.all(np.asarray(matrix)[off_speed] == 0.0)
        assert np.any(np.asarray(matrix)[~off_speed] != 0.0)
    assert np.all(np.asarray(system.kernel_output_map)[off_force] == 0.0)
    # A_0's kinematic rows are exactly omega_ref at the velocity (taken as omega_ref x_v)
    z, v = system.layout.kinematic_pairs()
    expected = np.zeros((len(z), n))
    expected[np.arange(len(z)), v] = OMEGA_REF
    np.testing.assert_array_equal(np.asarray(system.linear_matrices[0])[list(z)], expected)


def semi_floating(model):
    bearing = model.bearings[1]
    locked = type(bearing)(node=bearing.node, inner=bearing.inner, outer=bearing.outer,
                           ring_mass=bearing.ring_mass, ring_inertia=bearing.ring_inertia,
                           semi_floating=True)
    return eqx.tree_at(lambda m: m.bearings, model, (model.bearings[0], locked))


@pytest.mark.parametrize("variant", ["floating", "semi_floating"])
def test_folded_field_and_linearisation_equal_the_readable_equations(variant):
    model = small_turbocharger(unbalance=3e-7)
    model = semi_floating(model) if variant == "semi_floating" else model
    system = build_system(model)
    x = random_state(system)
    reference = jax.jit(lambda y: readable_rhs(system, T, y))(x)
    scale = float(jnp.max(jnp.abs(reference)))
    np.testing.assert_allclose(jax.jit(lambda y: system.vector_field(T, y, PROFILE))(x),
                               reference, atol=1e-12 * scale)
    f, jac, dfdt = jax.jit(lambda x: system.linearise(T, x, PROFILE))(x)
    jac_ref = jax.jit(jax.jacfwd(lambda y: readable_rhs(system, T, y)))(x)
    dfdt_ref = jax.jit(jax.jacfwd(lambda t: readable_rhs(system, t, x)))(T)
    np.testing.assert_allclose(f, reference, atol=1e-12 * scale)
    np.testing.assert_allclose(jac, jac_ref, atol=1e-11 * float(jnp.max(jnp.abs(jac_ref))))
    np.testing.assert_allclose(dfdt, dfdt_ref, atol=1e-11 * float(jnp.max(jnp.abs(dfdt_ref))))
    assert float(jnp.max(jnp.abs(dfdt))) > 0
    # The position rows are exactly kinematic (the Rosenbrock solvers eliminate them).
    z, v = system.layout.kinematic_pairs()
    expected = np.zeros((len(z), system.layout.size))
    expected[np.arange(len(z)), v] = OMEGA_REF
    np.testing.assert_array_equal(np.asarray(jac)[list(z)], expected)
    assert_structural_rows(system)
    ecc_inner, ecc_outer = system.eccentricities(x)
    _, forces = system.bearing_forces(T, x, PROFILE)
    np.testing.assert_allclose(ecc_inner, forces.eccentricity_inner, rtol=1e-12)
    np.testing.assert_allclose(ecc_outer, forces.eccentricity_outer, rtol=1e-12)


def test_folded_field_of_a_coupled_system():
    from rotorjax.model.housing_frame import passenger_car_housing
    from rotorjax.reduction.housing import reduce_housing

    model = eqx.tree_at(lambda m: m.housing, small_turbocharger(unbalance=3e-7),
                        reduce_housing(passenger_car_housing(), n_modes=6),
                        is_leaf=lambda leaf: leaf is None)
    system = build_system(model, coupling="coupled")
    x = random_state(system, seed=1, size=0.1)
    reference = jax.jit(lambda y: readable_rhs(system, T, y))(x)
    scale = float(jnp.max(jnp.abs(reference)))
    f, jac, dfdt = jax.jit(lambda y: system.linearise(T, y, PROFILE))(x)
    np.testing.assert_allclose(jax.jit(lambda y: system.vector_field(T, y, PROFILE))(x),
                               reference, atol=1e-11 * scale)
    np.testing.assert_allclose(f, reference, atol=1e-11 * scale)
    jac_ref = jax.jit(jax.jacfwd(lambda y: readable_rhs(system, T, y)))(x)
    np.testing.assert_allclose(jac, jac_ref, atol=1e-10 * float(jnp.max(jnp.abs(jac_ref))))
    dfdt_ref = jax.jit(jax.jacfwd(lambda t: readable_rhs(system, t, x)))(T)
    np.testing.assert_allclose(dfdt, dfdt_ref, atol=1e-10 * float(jnp.max(jnp.abs(dfdt_ref))))
    assert_structural_rows(system)


def test_folded_field_under_vmap_and_grad_over_a_film_parameter():
    def field(viscosity):
        model = small_turbocharger(unbalance=3e-7)
        bearing = model.bearings[0]
        model = eqx.tree_at(lambda m: m.bearings[0].inner.viscosity, model,
                            bearing.inner.viscosity * viscosity)
        system = build_system(model)
        return system.vector_field(T, random_state(system), PROFILE)

    scales = jnp.array([0.9, 1.0, 1.1])
    batched = jax.jit(jax.vmap(field))(scales)
    single = jax.jit(field)
    for k, s in enumerate(scales):
        np.testing.assert_allclose(batched[k], single(s), rtol=1e-10, atol=1e-10)
    # The films are linear in the viscosity: d f / d scale = (f(1.1) - f(0.9)) / 0.2.
    grad = jax.jit(jax.jacfwd(field))(1.0)
    np.testing.assert_allclose(grad, (batched[2] - batched[0]) / 0.2,
                               atol=1e-8 * float(jnp.max(jnp.abs(grad))))
    reverse = jax.jit(jax.grad(lambda s: field(s)[14]))(1.0)
    np.testing.assert_allclose(reverse, grad[14], rtol=1e-8)


def test_linearisation_under_vmap_and_grad_over_a_film_parameter():
    """The row-restricted products of ``linearise`` batch and differentiate like the
    field: a vmapped build gives each member's Jacobian, and d(J)/d(viscosity scale) is
    the Jacobian's own difference quotient (the films are linear in the viscosity)."""
    def jacobian(viscosity):
        model = small_turbocharger(unbalance=3e-7)
        model = eqx.tree_at(lambda m: m.bearings[0].inner.viscosity, model,
                            model.bearings[0].inner.viscosity * viscosity)
        system = build_system(model)
        return system.linearise(T, random_state(system), PROFILE)[1]

    scales = jnp.array([0.9, 1.1])
    batched = jax.jit(jax.vmap(jacobian))(scales)
    np.testing.assert_allclose(batched[1], jax.jit(jacobian)(scales[1]), rtol=1e-10,
                               atol=1e-10 * float(jnp.max(jnp.abs(batched[1]))))
    derivative = jax.jit(jax.jacfwd(jacobian))(1.0)
    np.testing.assert_allclose(derivative, (batched[1] - batched[0]) / 0.2,
                               atol=1e-8 * float(jnp.max(jnp.abs(derivative))))
    row, column = np.unravel_index(np.argmax(np.abs(np.asarray(derivative))), derivative.shape)
    reverse = jax.jit(jax.grad(lambda s: jacobian(s)[row, column]))(1.0)
    assert abs(float(derivative[row, column])) > 0
    np.testing.assert_allclose(reverse, derivative[row, column], rtol=1e-8)

