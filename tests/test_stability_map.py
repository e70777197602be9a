"""Linear stability map and Hopf points (rotorjax.analysis.stability_map).

The check case: a rigid rotor (a point mass, 2 DOFs) in a floating ring bearing whose
ring is held nearly fixed (an outer film 50 times tighter and 5 times longer than the
inner one: ring speed ratio 4e-4, outer-film stiffness ~1000 times the inner film's).
Its Hopf point is then the classical stability threshold of a rigid rotor in a plain
short bearing (Lund 1966; Childs 1993, ch. 3): the speed where the 4 x 4 system
``m e'' + C e' + K e = 0`` with the film's linearised coefficients at its static
equilibrium under the rotor's weight (``rj.static_equilibrium`` and ``rj.linearise`` of
the inner film alone, at the inner film's speed W (1 + ring speed ratio)) has a pair on
the imaginary axis; found here with SciPy's brentq, independently of the run-up system.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq

import rotorjax as rj
from rotorjax.analysis.stability_map import (
    _linear_stability_batch,
    hopf_speed,
    linear_stability,
    stability_map,
)

MASS = 1.0
GRAVITY = 9.81


def _bearing(inner_viscosity=0.01):
    inner = rj.Film(radius=0.01, length=0.01, clearance=50e-6, viscosity=inner_viscosity)
    outer = rj.Film(radius=0.01, length=0.05, clearance=1e-6, viscosity=0.1)
    return rj.FloatingRingBearing(node=0, inner=inner, outer=outer, ring_mass=0.01,
                                  ring_inertia=1e-3)


def _model(bearing):
    rotor = rj.Rotor.from_matrices(MASS * np.eye(2), np.zeros((2, 2)), dof_names=("x0", "y0"))
    return rj.Turbocharger(rotor=rotor, bearings=(bearing,), bearing_names=("bearing",),
                           probe_nodes=(0,), probe_names=("journal",), n_modes=0,
                           gravity=GRAVITY)


@eqx.filter_jit
def _inner_film_coefficients(bearing, speed_hz):
    ratio = rj.static_equilibrium(bearing, MASS * GRAVITY, speed_hz,
                                  gravity=GRAVITY).ring_speed_ratio
    eq = rj.static_equilibrium(bearing.inner, MASS * GRAVITY, speed_hz * (1.0 + ratio))
    return tuple(rj.linearise(bearing.inner, eq))


def _lund_growth(bearing, speed_hz):
    """Largest eigenvalue of the rigid rotor on the inner film's linearised coefficients."""
    K, C = (np.asarray(a) for a in _inner_film_coefficients(bearing, jnp.asarray(speed_hz)))
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K / MASS, -C / MASS]])
    lam = np.linalg.eigvals(A)
    return lam[np.argmax(lam.real)]


def _lund_threshold(bearing):
    speed = brentq(lambda s: _lund_growth(bearing, s).real, 20.0, 2000.0, xtol=1e-9)
    return speed, _lund_growth(bearing, speed).imag / (2 * np.pi)


@pytest.fixture(scope="module")
def system():
    return rj.build_system(_model(_bearing()))


@pytest.fixture(scope="module")
def smap(system):
    return stability_map(system, speed_range_hz=(20.0, 2000.0), n_speeds=24)


def test_equilibrium_is_the_bearings_static_equilibrium_and_a_rest_point(system, smap):
    # the map's compiled batch (jit + vmap over the speed), here in reverse order
    k = 10
    speed = float(smap.speeds_hz[k])
    batch = _linear_stability_batch(system, jnp.asarray(smap.speeds_hz[::-1]))
    np.testing.assert_allclose(np.sort_complex(np.asarray(batch.eigenvalues[::-1][k])),
                               np.sort_complex(smap.eigenvalues[k]), rtol=1e-9, atol=1e-9)
    eq = jax.tree_util.tree_map(lambda a: a[::-1][k], batch.equilibrium)
    reference = rj.static_equilibrium(_bearing(), MASS * GRAVITY, speed, gravity=GRAVITY)
    p = system.physical(eq.state)
    np.testing.assert_allclose(p["journal_pos"][0], reference.journal_position, rtol=1e-7,
                               atol=1e-13)
    np.testing.assert_allclose(p["ring_pos"][0], reference.ring_position, rtol=1e-7, atol=1e-14)
    assert float(eq.ring_speed_ratio[0]) == pytest.approx(float(reference.ring_speed_ratio),
                                                          rel=1e-7)
    # a rest point of the run-up's own right-hand side at constant speed
    rate = system.vector_field(0.0, eq.state, rj.ConstantSpeed(speed))
    assert float(jnp.max(jnp.abs(rate))) < 1e-6


def test_hopf_point_is_the_rigid_rotor_threshold(smap):
    speed, whirl = _lund_threshold(_bearing())
    assert len(smap.hopf_points) == 1, smap.table()
    hopf = smap.hopf_points[0]
    assert hopf.speed_hz == pytest.approx(speed, rel=1e-4)
    assert hopf.frequency_hz == pytest.approx(whirl, rel=1e-4)
    assert hopf.destabilising and hopf.forward
    assert hopf.regime == "sub2"  # one bearing: cylindrical; the inner film whirls
    # the grid: stable below, an unstable forward inner-film mode above
    below, above = smap.speeds_hz < speed, smap.speeds_hz > speed
    unstable = smap.unstable("sub2")
    assert not unstable[below].any() and unstable[above].all()


@pytest.mark.slow
def test_hopf_speed_gradient_matches_the_independent_threshold(system, smap):
    """d(Hopf speed)/d(inner viscosity) by the implicit function theorem, against a
    central difference of the independent threshold."""
    hopf = smap.hopf_points[0]
    at = linear_stability(system, hopf.speed_hz)
    values = np.asarray(at.eigenvalues)
    lam = values[np.argmin(np.abs(values - 2j * np.pi * hopf.frequency_hz))]
    slope = jnp.asarray(0j)

    def speed_of(scale):
        bank = system.film_bank
        factor = jnp.stack([scale, 1.0])
        scaled = eqx.tree_at(lambda s: (s.film_bank.force_coefficient,
                                        s.film_bank.couette_coefficient),
                             system, (bank.force_coefficient * factor,
                                      bank.couette_coefficient * factor))
        return hopf_speed(scaled, hopf.speed_hz, lam, slope)[0]

    value, grad = jax.jit(jax.value_and_grad(speed_of))(1.0)
    assert float(value) == pytest.approx(hopf.speed_hz, rel=1e-5)
    h = 1e-4
    fd = (_lund_threshold(_bearing(0.01 * (1 + h)))[0]
          - _lund_threshold(_bearing(0.01 * (1 - h)))[0]) / (2 * h)
    assert float(grad) == pytest.approx(fd, rel=2e-3)
