"""FloatingRingBearing: the two films in series, the ring torque, contact detection.

Parameters: the turbocharger bearing of docs/physics.md (the starting set of "Passenger-car parameter set").
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rotorjax as rj
from rotorjax.model.films import Film, film_state
from rotorjax.model.floating_ring import (
    ContactFlag,
    FilmContactError,
    FloatingRingBearing,
    check_contact,
    contact_message,
)

R_I, L_I, C_I, MU_I = 3.5e-3, 4.5e-3, 12e-6, 6e-3
R_O, L_O, C_O, MU_O = 5.75e-3, 5.5e-3, 29e-6, 10e-3
INNER, OUTER = Film(R_I, L_I, C_I, MU_I), Film(R_O, L_O, C_O, MU_O)
BEARING = FloatingRingBearing(node=6, inner=INNER, outer=OUTER, ring_mass=2.5e-3, ring_inertia=5.7e-8)
W_J = 2 * np.pi * 1500.0
# Ring speed ratio at vanishing eccentricity (docs/physics.md), from the raw parameters.
RSR = 1 / (1 + (MU_O / MU_I) * (L_O / L_I) * (R_O / R_I) ** 3 * (C_I / C_O))

STATE = dict(
    journal_pos=jnp.array([4e-6, -9e-6]), journal_vel=jnp.array([0.01, -0.02]), journal_spin=W_J,
    ring_pos=jnp.array([-3e-6, -12e-6]), ring_vel=jnp.array([-0.005, 0.004]), ring_spin=0.25 * W_J,
)


def test_forces_are_the_two_films_in_series_with_the_ring_between():
    f = BEARING.forces(**STATE)
    inner = film_state(INNER, STATE["journal_pos"], STATE["journal_vel"], W_J, STATE["ring_pos"], STATE["ring_vel"], 0.25 * W_J)
    outer = film_state(OUTER, STATE["ring_pos"], STATE["ring_vel"], 0.25 * W_J, np.zeros(2), np.zeros(2), 0.0)
    np.testing.assert_allclose(f.on_journal, inner.force, rtol=1e-14)
    np.testing.assert_allclose(f.on_ring, outer.force - inner.force, rtol=1e-14)
    np.testing.assert_allclose(f.on_shell, -outer.force, rtol=1e-14)
    # Newton's third law over the whole bearing: the film forces on journal, ring, shell cancel.
    np.testing.assert_allclose(f.on_journal + f.on_ring + f.on_shell, 0.0, atol=1e-12)
    assert float(f.ring_torque) == pytest.approx(float(inner.torque_b + outer.torque_a), rel=1e-14)
    assert float(f.eccentricity_inner) == pytest.approx(np.hypot(7e-6, 3e-6) / C_I, rel=1e-14)
    assert float(f.eccentricity_outer) == pytest.approx(np.hypot(3e-6, 12e-6) / C_O, rel=1e-14)


def test_inner_film_sees_the_spins_only_through_their_sum_and_shell_motion_is_relative():
    f = BEARING.forces(**STATE)
    g = BEARING.forces(**(STATE | dict(journal_spin=W_J + 900.0, ring_spin=0.25 * W_J - 900.0)))
    np.testing.assert_allclose(g.on_journal, f.on_journal, rtol=1e-13)
    # Moving ring, journal and shell together (flexible housing) changes no force.
    shift, drift = jnp.array([2e-6, -5e-6]), jnp.array([0.003, 0.001])
    h = BEARING.forces(
        STATE["journal_pos"] + shift, STATE["journal_vel"] + drift, W_J,
        STATE["ring_pos"] + shift, STATE["ring_vel"] + drift, 0.25 * W_J, shift, drift,
    )
    for a, b in ((h.on_journal, f.on_journal), (h.on_ring, f.on_ring), (h.on_shell, f.on_shell)):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-12)


def test_centred_ring_torque_is_inner_drag_minus_outer_brake_and_vanishes_at_rsr():
    zero = jnp.zeros(2)
    c_i = 2 * np.pi * MU_I * R_I**3 * L_I / C_I
    c_o = 2 * np.pi * MU_O * R_O**3 * L_O / C_O
    for ratio in (0.0, 0.1, 0.5):
        f = BEARING.forces(zero, zero, W_J, zero, zero, ratio * W_J)
        assert float(f.ring_torque) == pytest.approx(c_i * (1 - ratio) * W_J - c_o * ratio * W_J, rel=1e-13)
        assert float(f.journal_torque) == pytest.approx(-c_i * (1 - ratio) * W_J, rel=1e-13)
    assert abs(float(BEARING.forces(zero, zero, W_J, zero, zero, RSR * W_J).ring_torque)) < 1e-14
    assert float(BEARING.centred_ring_speed_ratio) == pytest.approx(RSR, rel=1e-14)


def test_ring_spin_up_simulation_settles_at_the_ring_speed_ratio():
    """I_R dw_R/dt = T_ring with journal and ring slightly off centre (eps 1e-3): w_R -> RSR w_J."""
    journal, ring = jnp.array([0.0, -1e-3 * C_I - 1e-3 * C_O]), jnp.array([0.0, -1e-3 * C_O])
    zero = jnp.zeros(2)

    def spin_rate(w_r):
        return BEARING.forces(journal, zero, W_J, ring, zero, w_r).ring_torque / BEARING.ring_inertia

    def rk4(w_r, _):
        dt = 2e-3
        k1 = spin_rate(w_r)
        k2 = spin_rate(w_r + dt / 2 * k1)
        k3 = spin_rate(w_r + dt / 2 * k2)
        k4 = spin_rate(w_r + dt * k3)
        return w_r + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), None

    w_final, _ = jax.lax.scan(rk4, jnp.array(0.0), None, length=300)  # 0.6 s, ~30 time constants
    assert float(w_final / W_J) == pytest.approx(RSR, rel=1e-5)


def test_semi_floating_ring_ignores_ring_spin():
    semi = dataclasses.replace(BEARING, semi_floating=True)
    f = semi.forces(**STATE)
    g = BEARING.forces(**(STATE | dict(ring_spin=0.0)))
    np.testing.assert_allclose(f.on_journal, g.on_journal, rtol=1e-14)
    np.testing.assert_allclose(f.on_ring, g.on_ring, rtol=1e-14)
    assert float(semi.centred_ring_speed_ratio) == 0.0


def test_contact_flags_message_and_no_nan_beyond_the_clearance():
    zero = jnp.zeros(2)
    f = BEARING.forces(jnp.array([0.0, -1.01 * C_I - 0.5 * C_O]), zero, W_J, jnp.array([0.0, -0.5 * C_O]), zero, 0.2 * W_J)
    assert np.all(np.isfinite(f.on_journal)) and np.isfinite(f.ring_torque)
    assert float(f.eccentricity_inner) == pytest.approx(1.01)
    flags = check_contact(f.eccentricity_inner, f.eccentricity_outer, BEARING.contact_threshold)
    assert ContactFlag(int(flags)) == ContactFlag.INNER
    np.testing.assert_array_equal(
        jax.jit(check_contact)(jnp.array([0.5, 0.99, 0.2, 0.99]), jnp.array([0.5, 0.1, 0.985, 0.981]), 0.98),
        [0, 1, 2, 3],
    )
    message = contact_message(
        BEARING, flags, time=1.25, speed_hz=437.5,
        eccentricity_inner=f.eccentricity_inner, eccentricity_outer=f.eccentricity_outer,
    )
    assert "inner film" in message and "node 6" in message and "1.25 s" in message and "437.5 Hz" in message
    assert "outer film" not in message and "1.0100" in message
    both = contact_message(BEARING, 3, time=2.0, speed_hz=900.0, eccentricity_inner=0.99,
                           eccentricity_outer=0.985, bearing_name="turbine-side bearing")
    assert "inner film" in both and "outer film" in both and "turbine-side bearing" in both
    assert issubclass(FilmContactError, RuntimeError)


def test_validation_names_the_field():
    with pytest.raises(ValueError, match="ring_mass"):
        FloatingRingBearing(node=6, inner=INNER, outer=OUTER, ring_mass=0.0, ring_inertia=5.7e-8)
    with pytest.raises(ValueError, match="ring_inertia"):
        FloatingRingBearing(node=6, inner=INNER, outer=OUTER, ring_mass=2.5e-3, ring_inertia=-1.0)
    with pytest.raises(ValueError, match="contact_threshold"):
        FloatingRingBearing(6, INNER, OUTER, 2.5e-3, 5.7e-8, contact_threshold=1.2)
    with pytest.raises(ValueError, match="node"):
        FloatingRingBearing(node=-1, inner=INNER, outer=OUTER, ring_mass=2.5e-3, ring_inertia=5.7e-8)
    assert rj.FloatingRingBearing is FloatingRingBearing


def _torque_and_forces(bearing, state):
    f = bearing.forces(state[0:2], state[2:4], W_J, state[4:6], state[6:8], state[8])
    return jnp.concatenate([f.on_journal, f.on_ring, f.ring_torque[None] * 1e3])


_bearing_jacobian = jax.jit(lambda s: (_torque_and_forces(BEARING, s), jax.jacfwd(lambda t: _torque_and_forces(BEARING, t))(s)))


@settings(max_examples=100, deadline=None)
@given(
    eps=st.tuples(st.floats(0.0, 0.99), st.floats(0.0, 0.99)),
    angles=st.tuples(st.floats(0, 2 * np.pi), st.floats(0, 2 * np.pi)),
    velocities=st.tuples(*[st.floats(-0.5, 0.5)] * 4),
    ratio=st.floats(-0.5, 1.0),
)
def test_property_bearing_forces_and_gradients_are_finite(eps, angles, velocities, ratio):
    ring = eps[1] * C_O * np.array([np.cos(angles[1]), np.sin(angles[1])])
    journal = ring + eps[0] * C_I * np.array([np.cos(angles[0]), np.sin(angles[0])])
    state = jnp.concatenate([journal, jnp.array(velocities[:2]), ring, jnp.array(velocities[2:]), jnp.array([ratio * W_J])])
    value, jac = _bearing_jacobian(state)
    assert np.all(np.isfinite(value)) and np.all(np.isfinite(jac))


def test_vmap_over_batched_bearings_jit_and_grad_against_finite_differences():
    def make(mu_i, c_o):
        return FloatingRingBearing(6, Film(R_I, L_I, C_I, mu_i), Film(R_O, L_O, c_o, MU_O), 2.5e-3, 5.7e-8)

    def ring_torque(bearing):
        return bearing.forces(**STATE).ring_torque

    mus, cs = jnp.linspace(4e-3, 8e-3, 4), jnp.linspace(26e-6, 32e-6, 4)
    batch = jax.vmap(make)(mus, cs)
    assert batch.inner.viscosity.shape == (4,) and batch.node == 6
    torques = jax.jit(jax.vmap(ring_torque))(batch)
    np.testing.assert_allclose(torques, [ring_torque(make(m, c)) for m, c in zip(mus, cs)], rtol=1e-13)

    grads = jax.jit(jax.grad(lambda m, c: ring_torque(make(m, c)), argnums=(0, 1)))(MU_I, C_O)
    fd_mu = (ring_torque(make(MU_I + 1e-7, C_O)) - ring_torque(make(MU_I - 1e-7, C_O))) / 2e-7
    fd_c = (ring_torque(make(MU_I, C_O + 1e-10)) - ring_torque(make(MU_I, C_O - 1e-10))) / 2e-10
    assert float(grads[0]) == pytest.approx(float(fd_mu), rel=1e-6)
    assert float(grads[1]) == pytest.approx(float(fd_c), rel=1e-6)
