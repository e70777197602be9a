"""Static equilibrium of a film and of a floating ring bearing.

Checks: Friswell et al. Ex. 5.5.1 (eps = 0.2663), the closed-form load capacity and attitude
angle, force balance with the nonlinear film kernel (an independent check of the solve),
the ring speed ratio formula of docs/physics.md at a vanishing load, and the transforms.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.analysis.bearing_equilibrium import (
    FilmEquilibrium,
    FloatingRingEquilibrium,
    static_equilibrium,
)
from rotorjax.model.films import Film, film_state
from rotorjax.model.floating_ring import FloatingRingBearing
from rotorjax.model.turbocharger import GRAVITY

FRISWELL = Film(radius=0.05, length=0.03, clearance=1e-4, viscosity=0.1)
R_I, L_I, C_I, MU_I = 3.5e-3, 4.5e-3, 12e-6, 6e-3
R_O, L_O, C_O, MU_O = 5.75e-3, 5.5e-3, 29e-6, 10e-3
BEARING = FloatingRingBearing(6, Film(R_I, L_I, C_I, MU_I), Film(R_O, L_O, C_O, MU_O), 2.5e-3, 5.7e-8)
ZERO = jnp.zeros(2)


def _film_force(film, eq):
    return film_state(film, eq.position, ZERO, eq.omega, ZERO, ZERO, 0.0).force


def test_friswell_example_eccentricity_and_force_balance():
    eq = rj.static_equilibrium(FRISWELL, load=525.0, speed_hz=25.0)
    assert isinstance(eq, FilmEquilibrium)
    assert float(eq.eccentricity) == pytest.approx(0.2663, abs=5e-5)
    q = 1 - eq.eccentricity**2
    assert float(np.tan(eq.attitude_angle)) == pytest.approx(float(np.pi * np.sqrt(q) / (4 * eq.eccentricity)), rel=1e-12)
    np.testing.assert_allclose(_film_force(FRISWELL, eq), [0.0, 525.0], atol=1e-9)
    # Spin about +z, load down: the journal moves down and ahead (+x) of the load line.
    assert eq.position[0] > 0 > eq.position[1]
    assert float(jnp.hypot(*eq.position)) == pytest.approx(float(eq.eccentricity) * 1e-4, rel=1e-12)


@pytest.mark.parametrize("eps", [0.01, 0.2663, 0.6, 0.9, 0.98])
def test_load_capacity_inverts_the_closed_form(eps):
    k = 0.1 * 0.05 * 0.03**3 / (4 * 1e-8)
    w = 2 * np.pi * 25.0
    load = k * w * eps * np.sqrt(np.pi**2 * (1 - eps**2) + 16 * eps**2) / (1 - eps**2) ** 2
    eq = static_equilibrium(FRISWELL, load, 25.0)
    assert float(eq.eccentricity) == pytest.approx(eps, rel=1e-10)
    assert float(eq.attitude_angle) == pytest.approx(np.arctan(np.pi * np.sqrt(1 - eps**2) / (4 * eps)), rel=1e-10)
    np.testing.assert_allclose(_film_force(FRISWELL, eq), [0.0, load], rtol=1e-9, atol=1e-9 * load)


def test_reversed_spin_mirrors_and_upward_load_flips_the_equilibrium():
    base = static_equilibrium(FRISWELL, 525.0, 25.0)
    reverse = static_equilibrium(FRISWELL, 525.0, -25.0)
    up = static_equilibrium(FRISWELL, -525.0, 25.0)
    np.testing.assert_allclose(reverse.position, base.position * np.array([-1.0, 1.0]), rtol=1e-12)
    np.testing.assert_allclose(up.position, -base.position, rtol=1e-12)
    np.testing.assert_allclose(_film_force(FRISWELL, up), [0.0, -525.0], atol=1e-9)
    centred = static_equilibrium(FRISWELL, 0.0, 25.0)
    assert float(centred.eccentricity) == 0.0 and float(centred.attitude_angle) == pytest.approx(np.pi / 2)
    with pytest.raises(ValueError, match="zero speed"):
        static_equilibrium(FRISWELL, 525.0, 0.0)


_ring_equilibrium = jax.jit(lambda bearing, load, speed_hz, gravity: static_equilibrium(bearing, load, speed_hz, gravity=gravity))


@pytest.mark.parametrize("load, speed_hz", [(1.0, 200.0), (10.0, 20.0), (5.0, 3500.0)])
def test_floating_ring_equilibrium_balances_forces_and_ring_torque(load, speed_hz):
    eq = _ring_equilibrium(BEARING, load, speed_hz, GRAVITY)
    assert isinstance(eq, FloatingRingEquilibrium)
    f = BEARING.forces(eq.journal_position, ZERO, eq.journal_omega, eq.ring_position, ZERO, eq.ring_omega)
    ring_weight = 2.5e-3 * GRAVITY
    np.testing.assert_allclose(f.on_journal, [0.0, load], atol=1e-10 * load)  # carries the journal load
    np.testing.assert_allclose(f.on_ring, [0.0, ring_weight], atol=1e-10 * load)  # and the ring weight
    np.testing.assert_allclose(f.on_shell, [0.0, -load - ring_weight], atol=1e-10 * load)
    assert abs(float(f.ring_torque)) < 1e-10 * 2 * np.pi * MU_I * R_I**3 * L_I / C_I * float(eq.journal_omega)
    assert float(f.eccentricity_inner) == pytest.approx(float(eq.eccentricity_inner), rel=1e-12)
    assert float(f.eccentricity_outer) == pytest.approx(float(eq.eccentricity_outer), rel=1e-12)
    for eps, phi in ((eq.eccentricity_inner, eq.attitude_angle_inner), (eq.eccentricity_outer, eq.attitude_angle_outer)):
        assert float(np.tan(phi)) == pytest.approx(float(np.pi * np.sqrt(1 - eps**2) / (4 * eps)), rel=1e-10)
    assert 0.0 < float(eq.ring_speed_ratio) < 0.25


def test_ring_speed_ratio_at_vanishing_load_equals_the_formula():
    rsr = 1 / (1 + (MU_O / MU_I) * (L_O / L_I) * (R_O / R_I) ** 3 * (C_I / C_O))
    eq = _ring_equilibrium(BEARING, 1e-7, 1000.0, 0.0)
    assert float(eq.eccentricity_inner) < 1e-8 and float(eq.eccentricity_outer) < 1e-6
    assert float(eq.ring_speed_ratio) == pytest.approx(rsr, rel=1e-9)
    # Heavier loads raise both eccentricities and slow the ring (larger outer-film brake).
    heavy = _ring_equilibrium(BEARING, 10.0, 1000.0, 0.0)
    assert float(heavy.ring_speed_ratio) < float(eq.ring_speed_ratio)


def test_unsolvable_cases_fail_loudly():
    semi = FloatingRingBearing(6, BEARING.inner, BEARING.outer, 2.5e-3, 5.7e-8, semi_floating=True)
    with pytest.raises(ValueError, match="semi-floating"):
        static_equilibrium(semi, 1.0, 100.0)
    with pytest.raises(Exception, match="cannot drive the ring"):
        _ring_equilibrium(BEARING, 100.0, 5.0, GRAVITY).ring_speed_ratio.block_until_ready()
    with pytest.raises(TypeError):
        static_equilibrium("film", 1.0, 100.0)


def test_vmap_over_films_and_implicit_gradients():
    # One batch holds the base point and the central finite-difference neighbours.
    h = 1e-6
    mus = 0.1 * jnp.array([1.0, 1 + h, 1 - h, 1.0, 1.0])
    clearances = 1e-4 * jnp.array([1.0, 1.0, 1.0, 1 + h, 1 - h])

    def eccentricity(mu, c):
        return static_equilibrium(Film(0.05, 0.03, c, mu), 525.0, 25.0).eccentricity

    films = jax.vmap(Film)(jnp.full(5, 0.05), jnp.full(5, 0.03), clearances, mus)
    eps = jax.jit(jax.vmap(lambda f: static_equilibrium(f, 525.0, 25.0).eccentricity))(films)
    assert float(eps[0]) == pytest.approx(float(eccentricity(0.1, 1e-4)), rel=1e-12)
    g_mu, g_c = jax.jit(jax.grad(eccentricity, argnums=(0, 1)))(0.1, 1e-4)
    assert float(g_mu) == pytest.approx(float(eps[1] - eps[2]) / (0.2 * h), rel=1e-6)
    assert float(g_c) == pytest.approx(float(eps[3] - eps[4]) / (2e-4 * h), rel=1e-6)


def test_vmap_over_bearings_and_implicit_gradient_of_the_ring_speed_ratio():
    h = 1e-5
    mus = MU_O * jnp.array([1.0, 1 + h, 1 - h, 1.0, 1.0])
    clearances = C_O * jnp.array([1.0, 1.0, 1.0, 1 + h, 1 - h])

    def bearing(mu_o, c_o):
        return FloatingRingBearing(6, BEARING.inner, Film(R_O, L_O, c_o, mu_o), 2.5e-3, 5.7e-8)

    def ratio(mu_o, c_o):
        return _ring_equilibrium(bearing(mu_o, c_o), 1.0, 500.0, GRAVITY).ring_speed_ratio

    batch = jax.vmap(bearing)(mus, clearances)
    assert batch.outer.viscosity.shape == (5,)
    ratios = jax.vmap(lambda b: _ring_equilibrium(b, 1.0, 500.0, GRAVITY).ring_speed_ratio)(batch)
    assert float(ratios[0]) == pytest.approx(float(ratio(MU_O, C_O)), rel=1e-10)
    g_mu, g_c = jax.jit(jax.grad(ratio, argnums=(0, 1)))(MU_O, C_O)
    assert float(g_mu) == pytest.approx(float(ratios[1] - ratios[2]) / (2 * h * MU_O), rel=1e-5)
    assert float(g_c) == pytest.approx(float(ratios[3] - ratios[4]) / (2 * h * C_O), rel=1e-5)
