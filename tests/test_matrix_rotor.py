"""Rotors given by their matrices (issue 16): unbalances over DOF names, gravity, the run-up
system of a Jeffcott rotor in one floating ring bearing, clear errors, jit and grad."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.dynamics.system import OMEGA_REF
from rotorjax.presets import (
    JEFFCOTT_DOF_NAMES,
    JEFFCOTT_FLOATING_RING,
    jeffcott_floating_ring,
    jeffcott_matrices,
)

P = JEFFCOTT_FLOATING_RING
RAMP = rj.LinearRamp(100.0, 2000.0, 10.0)  # 190 Hz/s from 100 Hz


def _jeffcott(**changes):
    """The issue-16 Jeffcott model with some parameters changed."""
    return jeffcott_floating_ring(P._replace(**changes))


def accelerations_at_rest(model, times):
    """Physical (journal, disk) accelerations [m/s^2] of ``vector_field`` at the centred
    state at rest, one (2, 2) array per time: no film force there, so only unbalance
    and gravity act."""
    system = rj.build_system(model)

    @jax.jit
    def at(t):
        dv = system.layout.split(system.vector_field(t, system.initial_state(), RAMP))["v_rotor"]
        return OMEGA_REF * (system.probe_map @ dv).reshape(2, 2)

    return [np.asarray(at(t)) for t in times]


def test_from_matrices_places_unbalances_on_the_named_dofs_of_any_layout():
    # 3 DOFs on node 0 (x, y, an axial z), 4 on node 5 in a shuffled order
    names = ("x0", "y0", "z0", "ry5", "y5", "rx5", "x5")
    M, K = np.diag(np.arange(1.0, 8.0)), np.diag(np.arange(10.0, 17.0))
    U, phase = 2e-5, 0.7
    rotor = rj.Rotor.from_matrices(M, K, dof_names=names,
                                   unbalances=[rj.Unbalance(node=5, mass_radius=U, phase=phase)])
    angle, omega, omega_dot = 1.1, 300.0, 40.0
    f = np.asarray(rotor.unbalance_force(angle, omega, omega_dot))
    a = angle + phase
    expected = np.zeros(7)
    expected[6] = U * (omega**2 * np.cos(a) + omega_dot * np.sin(a))
    expected[4] = U * (omega**2 * np.sin(a) - omega_dot * np.cos(a))
    np.testing.assert_allclose(f, expected, rtol=1e-14)
    # the same force as the FE rotor's for the same unbalance (one shared implementation)
    shaft = rj.Shaft(nodes=np.linspace(0.0, 0.1, 6), outer_diameters=np.full(5, 0.01),
                     material=rj.Material(E=211e9, G=81.2e9, rho=7810.0))
    fe = rj.Rotor(shaft=shaft, unbalances=[rj.Unbalance(node=5, mass_radius=U, phase=phase)])
    f_fe = np.asarray(fe.unbalance_force(angle, omega, omega_dot))
    np.testing.assert_allclose(f_fe[[20, 21]], expected[[6, 4]], rtol=1e-14)
    assert rj.Rotor.from_matrices(M, K, dof_names=names).unbalance_force(1.0, 2.0, 3.0).shape == (7,)
    np.testing.assert_array_equal(rj.Rotor.from_matrices(M, K, dof_names=names)
                                  .unbalance_force(1.0, 2.0, 3.0), 0.0)


def test_jeffcott_system_accelerates_the_disk_by_the_unbalance_force_over_its_mass():
    """The run-up RHS at rest: disk acceleration = minus U/m_disk times the acceleration of
    a point on the spinning disk (differentiated twice with JAX), journal at rest."""
    phase = 0.4
    model = _jeffcott(gravity=0.0, unbalance_phase=phase)

    def unbalance_position(tau):  # per unit radius, on the disk spinning with the ramp
        a = RAMP.angle(tau) + phase
        return jnp.array([jnp.cos(a), jnp.sin(a)])

    times = (0.3, 1.3, 7.9)  # inside the ramp (at its ends the clip halves d/dt)
    for t, acc in zip(times, accelerations_at_rest(model, times)):
        acc_point = jax.jacfwd(jax.jacfwd(unbalance_position))(t)
        expected_disk = -P.unbalance / P.disk_mass * np.asarray(acc_point)
        np.testing.assert_allclose(acc[1], expected_disk, rtol=1e-9)
        np.testing.assert_allclose(acc[0], 0.0, atol=1e-9 * np.abs(expected_disk).max())


def test_gravity_acts_through_a_mass_matrix_without_rotations():
    (acc,) = accelerations_at_rest(_jeffcott(unbalance=0.0), [0.0])
    np.testing.assert_allclose(acc, [[0.0, -P.gravity], [0.0, -P.gravity]], rtol=1e-12,
                               atol=1e-12)


def test_jeffcott_reduction_keeps_the_disk_exactly():
    """n_modes = 2 keeps all four DOFs: the reduced natural frequencies on rigid supports
    are the Jeffcott disk mode sqrt(k / m_disk) (and the journal is clamped)."""
    rotor = jeffcott_floating_ring().rotor
    reduced = rj.craig_bampton(rotor, ["x0", "y0"], 2)
    np.testing.assert_allclose(reduced.fixed_interface_frequencies_hz,
                               np.sqrt(P.shaft_stiffness / P.disk_mass) / (2 * np.pi), rtol=1e-12)
    M, K, _ = jeffcott_matrices()
    T = np.asarray(reduced.T)
    np.testing.assert_allclose(T @ np.linalg.solve(T.T @ M @ T, T.T @ K @ T) @ np.linalg.inv(T),
                               np.linalg.solve(M, K), rtol=1e-9, atol=1e-3)


def test_jit_and_grad_through_the_run_up_system():
    """d(disk acceleration)/dU and /d(disk mass) through build_system, exact and under jit."""
    t = 2.0
    omega, omega_dot, angle = (float(f(t)) for f in (RAMP.omega, RAMP.domega, RAMP.angle))
    M, K, C = jeffcott_matrices()

    def disk_acc_x(U, disk_mass):
        M_m = jnp.asarray(M).at[2, 2].set(disk_mass).at[3, 3].set(disk_mass)
        rotor = rj.Rotor.from_matrices(M_m, K, C=C, dof_names=JEFFCOTT_DOF_NAMES,
                                       unbalances=[rj.Unbalance(node=1, mass_radius=U)])
        model = rj.Turbocharger(rotor=rotor, bearings=_jeffcott().bearings, probe_nodes=(1,),
                                probe_names=("disk",), bearing_names=("bearing",), n_modes=2,
                                gravity=0.0)
        system = rj.build_system(model)
        dv = system.layout.split(system.vector_field(t, system.initial_state(), RAMP))["v_rotor"]
        return OMEGA_REF * (system.probe_map @ dv)[0]

    force_per_U = omega**2 * np.cos(angle) + omega_dot * np.sin(angle)
    U, m = 3e-5, 3.0
    assert float(jax.jit(disk_acc_x)(U, m)) == pytest.approx(U * force_per_U / m, rel=1e-9)
    dU, dm = jax.grad(disk_acc_x, argnums=(0, 1))(U, m)
    assert float(dU) == pytest.approx(force_per_U / m, rel=1e-9)
    assert float(dm) == pytest.approx(-U * force_per_U / m**2, rel=1e-7)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: rj.Rotor.from_matrices(np.eye(4), np.eye(4), dof_names=JEFFCOTT_DOF_NAMES,
                                        unbalances=[rj.Unbalance(node=2, mass_radius=1e-6)]),
         r"LinearStructure.unbalances\[0\].node = 2"),
        (lambda: rj.Rotor.from_matrices(np.eye(3), np.eye(3), dof_names=("x0", "y0", "x1"),
                                        unbalances=[rj.Unbalance(node=1, mass_radius=1e-6)]),
         r"LinearStructure.unbalances\[0\].node = 1.*\['y1'\]"),
        (lambda: rj.Rotor.from_matrices(np.eye(4), np.eye(3), dof_names=JEFFCOTT_DOF_NAMES),
         "LinearStructure.K"),
        (lambda: rj.Rotor.from_matrices(np.eye(4), np.eye(4), dof_names=("x0", "y0", "x1")),
         "LinearStructure.M"),
        (lambda: rj.Rotor.from_matrices(np.eye(4), np.eye(4), dof_names=("x0", "y0", "x0", "y1")),
         "LinearStructure.dof_names"),
        (lambda: rj.Rotor.from_matrices(np.ones(4), np.eye(4)), "LinearStructure.M"),
        (lambda: rj.Rotor.from_matrices(np.eye(2), np.eye(2), unbalances=[0.1]),
         r"LinearStructure.unbalances\[0\]"),
    ],
)
def test_bad_matrix_rotors_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def _turbocharger(rotor, node=0, probe=1, n_modes=2):
    bearing = jeffcott_floating_ring().bearings[0]
    return rj.Turbocharger(rotor=rotor, bearings=(type(bearing)(
        node=node, inner=bearing.inner, outer=bearing.outer, ring_mass=bearing.ring_mass,
        ring_inertia=bearing.ring_inertia),), bearing_names=("bearing",), probe_nodes=(probe,),
        probe_names=("probe",), n_modes=n_modes)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(node=2), r"Turbocharger.bearings\[0\].node = 2"),
        (dict(probe=3), r"Turbocharger.probe_nodes\[0\] = 3"),
        (dict(n_modes=3), r"Turbocharger.n_modes must be in \[0, 2\]"),
    ],
)
def test_turbocharger_on_a_matrix_rotor_names_the_bad_field(kwargs, field):
    rotor = jeffcott_floating_ring().rotor
    _turbocharger(rotor)  # the good one builds
    with pytest.raises(ValueError, match=field):
        _turbocharger(rotor, **kwargs)


def test_bearing_node_without_y_dof_is_refused():
    rotor = rj.Rotor.from_matrices(np.eye(3), np.eye(3), dof_names=("x0", "x1", "y1"))
    with pytest.raises(ValueError, match=r"Turbocharger.bearings\[0\].node = 0.*\['y0'\]"):
        _turbocharger(rotor, n_modes=0)
