"""The closed-form short-bearing film against brute-force quadrature and its own identities.

The reference integrates the Ocvirk pressure p = (3 mu / h^3)(z^2 - L^2/4)(w dh/dth + 2 dh/dt),
h = C (1 - X cos th - Y sin th), clipped to p+ = max(p, 0), numerically over the film:
a dense periodic trapezoid rule in th and 3-point Gauss-Legendre in z (exact for the
quadratic axial profile). The force on the inner member is F = -R int int p+ n dth dz,
n = (cos th, sin th) the outward normal of the inner member (the pressure pushes it
inward). Torques come from the wall shear stress of the Couette + Poiseuille profile.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import rotorjax as rj
from rotorjax.model.films import (
    SATURATION_ECCENTRICITY,
    Film,
    film_state,
    short_bearing_force,
)

MU, R, L, C = 6e-3, 3.5e-3, 4.5e-3, 12e-6  # the turbocharger inner film (docs/physics.md starting set)
K = MU * R * L**3 / (4 * C**2)
N_THETA = 16384
THETA = np.arange(N_THETA) * (2 * np.pi / N_THETA)
D_THETA = 2 * np.pi / N_THETA
Z_GAUSS, W_GAUSS = np.polynomial.legendre.leggauss(3)
Z, W_Z = Z_GAUSS * L / 2, W_GAUSS * L / 2


def _quadrature(X, Y, Xd, Yd, w_a, w_b):
    """Force (n, 2) and torques T_a, T_b (n,) by brute-force integration over the film."""
    X, Y, Xd, Yd, w_a, w_b = (np.asarray(a, float)[:, None, None] for a in (X, Y, Xd, Yd, w_a, w_b))
    cos, sin = np.cos(THETA), np.sin(THETA)
    h = C * (1 - X * cos - Y * sin)
    dh_dtheta = C * (X * sin - Y * cos)
    dh_dt = -C * (Xd * cos + Yd * sin)
    z = Z[None, :, None]
    p = 3 * MU / h**3 * (z**2 - L**2 / 4) * ((w_a + w_b) * dh_dtheta + 2 * dh_dt)
    p_plus = np.maximum(p, 0.0)
    weights = W_Z[None, :, None] * D_THETA

    force = -R * np.stack([(p_plus * cos * weights).sum((1, 2)), (p_plus * sin * weights).sum((1, 2))], -1)
    # Wall shear on a (y = 0) and on b (y = h) of u(y) = U_a + (U_b - U_a) y/h + dp/dx (y^2 - y h)/(2 mu),
    # dx = R dth; Couette over the full 2 pi film (docs/physics.md), torque = R * shear * area R dth dz.
    dp_dx = (np.roll(p_plus, -1, axis=2) - np.roll(p_plus, 1, axis=2)) / (2 * D_THETA * R)
    couette = MU * R * (w_b - w_a) / h
    tau_a = couette - h / 2 * dp_dx
    tau_b = -couette - h / 2 * dp_dx
    torque_a = R**2 * (tau_a * weights).sum((1, 2))
    torque_b = R**2 * (tau_b * weights).sum((1, 2))
    return force, torque_a, torque_b


def _random_states(n, eps_max, seed):
    rng = np.random.default_rng(seed)
    eps = eps_max * np.sqrt(rng.uniform(0, 1, n))
    eps[:4] = [0.0, eps_max, 0.5, 0.95]
    angle = rng.uniform(0, 2 * np.pi, n)
    w_a = rng.choice([-1.0, 1.0], n) * rng.uniform(200.0, 20000.0, n)
    w_b = rng.uniform(-0.3, 0.3, n) * w_a
    w_a[4:8] = w_b[4:8] = 0.0  # pure squeeze
    squeeze = rng.normal(0.0, 1.0, (2, n)) * np.abs(w_a + w_b + 500.0) * rng.uniform(0, 0.5, n)
    return eps * np.cos(angle), eps * np.sin(angle), squeeze[0], squeeze[1], w_a, w_b


def test_closed_form_force_and_torques_match_quadrature_of_the_pressure_field():
    X, Y, Xd, Yd, w_a, w_b = _random_states(240, 0.95, seed=3)
    out = short_bearing_force(X, Y, Xd, Yd, w_a + w_b, K)
    force = np.stack([out.force_x, out.force_y], -1)
    film = Film(R, L, C, MU)
    result = jax.vmap(film_state, in_axes=(None, 0, 0, 0, None, None, 0))(
        film, np.stack([X, Y], -1) * C, np.stack([Xd, Yd], -1) * C, w_a, np.zeros(2), np.zeros(2), w_b
    )
    np.testing.assert_allclose(result.force, force, rtol=1e-12, atol=1e-12)
    errors, torque_errors = [], []
    for chunk in np.array_split(np.arange(240), 12):
        f_ref, ta_ref, tb_ref = _quadrature(X[chunk], Y[chunk], Xd[chunk], Yd[chunk], w_a[chunk], w_b[chunk])
        errors.append(np.linalg.norm(force[chunk] - f_ref, axis=1) / np.linalg.norm(f_ref, axis=1))
        scale = np.abs(ta_ref) + np.abs(tb_ref)
        torque_errors.append(np.abs(result.torque_a[chunk] - ta_ref) / scale)
        torque_errors.append(np.abs(result.torque_b[chunk] - tb_ref) / scale)
    assert np.max(np.concatenate(errors)) < 1e-4
    assert np.max(np.concatenate(torque_errors)) < 1e-4


@pytest.mark.parametrize("eps", [0.05, 0.3, 0.7, 0.95])
@pytest.mark.parametrize("w", [800.0, -1500.0])
def test_static_force_components_load_capacity_and_attitude_angle(eps, w):
    """Xd = Yd = 0: radial and tangential components in closed form (docs/physics.md, "Static case")."""
    beta = 0.7
    e_hat = np.array([np.cos(beta), np.sin(beta)])
    ahead = np.sign(w) * np.array([-np.sin(beta), np.cos(beta)])  # 90 deg ahead in the spin direction
    out = short_bearing_force(eps * e_hat[0], eps * e_hat[1], 0.0, 0.0, w, K)
    force = np.array([out.force_x, out.force_y])
    q = 1 - eps**2
    scale = MU * abs(w) * R * L**3 / C**2
    assert force @ e_hat == pytest.approx(-scale * eps**2 / q**2, rel=1e-12)
    assert force @ ahead == pytest.approx(np.pi * scale / 4 * eps / q**1.5, rel=1e-12)
    load = scale / 4 * eps * np.sqrt(np.pi**2 * q + 16 * eps**2) / q**2
    assert np.linalg.norm(force) == pytest.approx(load, rel=1e-12)
    attitude = np.arccos(-(force @ e_hat) / np.linalg.norm(force))  # angle between load (-F) and e
    assert np.tan(attitude) == pytest.approx(np.pi * np.sqrt(q) / (4 * eps), rel=1e-10)


def test_torque_identity_and_film_is_frame_independent():
    X, Y, Xd, Yd, w_a, w_b = _random_states(64, 0.97, seed=5)
    film = Film(R, L, C, MU)
    r_b = np.array([3e-6, -2e-6])
    r_a = r_b + C * np.stack([X, Y], -1)
    v_a = C * np.stack([Xd, Yd], -1)
    res = jax.vmap(film_state, in_axes=(None, 0, 0, 0, None, None, 0))(film, r_a, v_a, w_a, r_b, np.zeros(2), w_b)
    e = r_a - r_b
    e_cross_f = e[:, 0] * res.force[:, 1] - e[:, 1] * res.force[:, 0]
    np.testing.assert_allclose(res.torque_a + res.torque_b, -e_cross_f, rtol=1e-12, atol=1e-18)
    # Rotating the whole state about z rotates the force and leaves the torques unchanged.
    a = 1.1
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    res_rot = jax.vmap(film_state, in_axes=(None, 0, 0, 0, None, None, 0))(
        film, r_b + e @ rot.T, v_a @ rot.T, w_a, r_b, np.zeros(2), w_b
    )
    np.testing.assert_allclose(res_rot.force, res.force @ rot.T, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res_rot.torque_a, res.torque_a, rtol=1e-10, atol=1e-18)
    # The force depends on the spins only through w_a + w_b, and on the velocities only through e'.
    res_shift = jax.vmap(film_state, in_axes=(None, 0, 0, 0, None, None, 0))(
        film, r_a, v_a + 0.01, w_a + 700.0, r_b, np.full(2, 0.01), w_b - 700.0
    )
    np.testing.assert_allclose(res_shift.force, res.force, rtol=1e-12, atol=1e-12)


def test_spin_reversal_mirrors_the_force():
    """Reflection y -> -y turns a spin +w into -w: F(X, -Y, Xd, -Yd, -w) = (F_x, -F_y)(X, Y, Xd, Yd, w)."""
    X, Y, Xd, Yd, w_a, _ = _random_states(64, 0.95, seed=7)
    f = short_bearing_force(X, Y, Xd, Yd, w_a, K)
    g = short_bearing_force(X, -Y, Xd, -Yd, -w_a, K)
    np.testing.assert_allclose(g.force_x, f.force_x, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g.force_y, -f.force_y, rtol=1e-12, atol=1e-12)


def test_special_points_centre_standstill_and_half_frequency_whirl():
    grad = jax.jit(jax.jacfwd(lambda s: jnp.stack(short_bearing_force(*s, K)[:2]), argnums=0))
    # Centred, spinning, at rest: no force; pure squeeze at the centre: F = -2 pi k e'/C.
    assert np.allclose(short_bearing_force(0.0, 0.0, 0.0, 0.0, 1000.0, K)[:2], 0.0)
    f = short_bearing_force(0.0, 0.0, 3.0, -4.0, 1000.0, K)
    np.testing.assert_allclose([f.force_x, f.force_y], [-2 * np.pi * K * 3.0, 2 * np.pi * K * 4.0], rtol=1e-12)
    # Half-frequency circular whirl (u = v = 0): e' = (w/2) z x e gives exactly no force.
    X, Y, w = 0.4, 0.3, 1000.0
    state = jnp.array([X, Y, -w / 2 * Y, w / 2 * X, w])
    assert np.allclose(short_bearing_force(*state, K)[:2], 0.0, atol=1e-30)
    for s in (state, jnp.zeros(5), jnp.array([0.3, -0.2, 0.0, 0.0, 0.0])):
        assert np.all(np.isfinite(grad(s)))


def test_contact_saturation_is_finite_continuous_and_reports_true_eccentricity():
    film = Film(R, L, C, MU)
    force = jax.jit(lambda eps: film_state(film, jnp.array([0.0, -eps * C]), jnp.zeros(2), 2000.0, jnp.zeros(2), jnp.zeros(2), 0.0))
    eps_grid = np.array([0.9, 0.99, SATURATION_ECCENTRICITY, 0.999, 1.0, 1.5, 10.0, 1e4])
    loads = []
    for eps in eps_grid:
        res = force(eps)
        assert np.all(np.isfinite(res.force)) and np.isfinite(res.torque_a)
        assert float(res.eccentricity) == pytest.approx(eps, rel=1e-14)
        loads.append(np.linalg.norm(res.force))
        assert np.isfinite(jax.grad(lambda e: force(e).force[1])(eps))
    assert np.all(np.diff(loads) > 0)  # keeps pushing back harder: a contact penalty
    below = force(SATURATION_ECCENTRICITY - 1e-9).force
    above = force(SATURATION_ECCENTRICITY + 1e-9).force
    np.testing.assert_allclose(below, above, rtol=1e-6)


_force_and_grad = jax.jit(
    lambda s: (jnp.stack(short_bearing_force(*s, K)[:2]), jax.jacfwd(lambda t: jnp.stack(short_bearing_force(*t, K)[:2]))(s))
)


@settings(max_examples=150, deadline=None)
@given(
    eps=st.floats(0.0, 0.99),
    angle=st.floats(0.0, 2 * np.pi),
    w=st.one_of(st.just(0.0), st.floats(-3e4, 3e4)),
    squeeze=st.tuples(st.floats(-3e4, 3e4), st.floats(-3e4, 3e4)),
    half_whirl=st.booleans(),
)
def test_property_forces_and_gradients_are_finite(eps, angle, w, squeeze, half_whirl):
    X, Y = eps * np.cos(angle), eps * np.sin(angle)
    Xd, Yd = (-w / 2 * Y, w / 2 * X) if half_whirl else squeeze
    force, jac = _force_and_grad(jnp.array([X, Y, Xd, Yd, w]))
    assert np.all(np.isfinite(force)) and np.all(np.isfinite(jac))


def test_film_validates_fields_and_public_names():
    with pytest.raises(ValueError, match="Film.clearance"):
        rj.Film(radius=0.05, length=0.03, clearance=0.0, viscosity=0.1)
    with pytest.raises(ValueError, match="Film.viscosity"):
        rj.Film(radius=0.05, length=0.03, clearance=1e-4, viscosity=-1.0)
    assert rj.film_state is film_state and rj.short_bearing_force is short_bearing_force


def test_jit_vmap_over_batched_films_and_grad_against_finite_differences():
    r_a, v_a = jnp.array([2e-6, -6e-6]), jnp.array([1e-3, 2e-3])
    films = jax.vmap(Film)(jnp.full(5, R), jnp.full(5, L), jnp.linspace(10e-6, 14e-6, 5), jnp.linspace(4e-3, 8e-3, 5))

    def scalar(film):
        res = film_state(film, r_a, v_a, 3000.0, jnp.zeros(2), jnp.zeros(2), 600.0)
        return res.force[1] + 2e3 * res.torque_a

    batched = jax.jit(jax.vmap(scalar))(films)
    singles = [scalar(Film(R, L, films.clearance[i], films.viscosity[i])) for i in range(5)]
    np.testing.assert_allclose(batched, singles, rtol=1e-13)

    film = Film(R, L, C, MU)
    grads = jax.jit(jax.grad(scalar))(film)
    for name, step in (("viscosity", 1e-7), ("clearance", 1e-10)):
        plus = scalar(dataclasses.replace(film, **{name: getattr(film, name) + step}))
        minus = scalar(dataclasses.replace(film, **{name: getattr(film, name) - step}))
        assert float(getattr(grads, name)) == pytest.approx(float(plus - minus) / (2 * step), rel=1e-6)
