"""Film stiffness and damping from the Jacobian of the nonlinear force, against published values.

Frames. Friswell et al., *Dynamics of Rotating Machines*, Ex. 5.5.1 (short bearing) use x
horizontal, y vertical with the load on -y, h = C - x cos th - y sin th and the shaft
spinning from x toward y: exactly our lab frame and spin sense, so their K and C compare
entry by entry with no remapping. The dimensionless table of docs/physics.md uses xi along the
static load (here -y) and eta = xi turned +90 degrees in the spin direction (here +x for a
positive spin, -x for a negative one), with K = (W/C) k and D = (W/(C |w|)) c.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.analysis.bearing_equilibrium import static_equilibrium
from rotorjax.analysis.linearise import FilmCoefficients, FloatingRingCoefficients, linearise
from rotorjax.model.films import Film
from rotorjax.model.floating_ring import FloatingRingBearing
from rotorjax.model.turbocharger import GRAVITY

FRISWELL = Film(radius=0.05, length=0.03, clearance=1e-4, viscosity=0.1)

#            eps  k_xixi  k_xieta  k_etaxi  k_etaeta  c_xixi  c_xieta  c_etaeta  phi [deg]
TABLE = np.array([
    [0.1, 1.328, 10.381, -9.758, 2.531, 20.487, 2.532, 19.790, 82.7],
    [0.3, 1.795, 4.482, -2.625, 2.413, 8.153, 2.427, 6.061, 68.2],
    [0.5, 2.923, 3.977, -0.858, 2.210, 6.615, 2.245, 3.054, 53.7],
    [0.7, 5.659, 4.535, 0.173, 1.970, 7.099, 2.027, 1.624, 38.7],
    [0.9, 19.096, 7.264, 1.421, 1.729, 10.998, 1.806, 0.687, 20.8],
])


def _analytical(eps):
    """Short-bearing coefficients (docs/physics.md): [[k_xixi, k_xieta], [k_etaxi, k_etaeta]], c likewise."""
    q = 1 - eps**2
    h0 = (np.pi**2 * q + 16 * eps**2) ** -1.5
    k = np.array([
        [4 * h0 * (np.pi**2 * (1 + 2 * eps**2) + 32 * eps**2 * (1 + eps**2) / q),
         np.pi * h0 * (np.pi**2 * q * (1 + 2 * eps**2) + 32 * eps**2 * (1 + eps**2)) / (eps * np.sqrt(q))],
        [-np.pi * h0 * (np.pi**2 * q**2 - 16 * eps**4) / (eps * np.sqrt(q)),
         4 * h0 * (np.pi**2 * (2 - eps**2) + 16 * eps**2)],
    ])
    c_cross = 8 * h0 * (np.pi**2 * (1 + 2 * eps**2) - 16 * eps**2)
    c = np.array([
        [2 * np.pi * h0 * (np.pi**2 * q**2 + 48 * eps**2) / (eps * np.sqrt(q)), c_cross],
        [c_cross, 2 * np.pi * h0 * np.sqrt(q) * (np.pi**2 * (1 + 2 * eps**2) - 16 * eps**2) / eps],
    ])
    return k, c


def _to_load_frame(matrix, spin_sign):
    """Lab-frame 2x2 -> (xi, eta) for a load on -y: xi = (0, -1), eta = (spin_sign, 0)."""
    P = np.array([[0.0, -1.0], [spin_sign, 0.0]])
    return P @ np.asarray(matrix) @ P.T


def test_friswell_example_5_5_1_stiffness_and_damping():
    eq = rj.static_equilibrium(FRISWELL, load=525.0, speed_hz=25.0)
    coefficients = rj.linearise(FRISWELL, eq)
    assert isinstance(coefficients, FilmCoefficients)
    K, C = coefficients
    np.testing.assert_allclose(K / 1e6, [[12.81, 16.39], [-25.06, 8.815]], rtol=5e-4)
    np.testing.assert_allclose(C / 1e3, [[232.9, -81.92], [-81.92, 294.9]], rtol=5e-4)


@pytest.mark.parametrize("row", TABLE, ids=[f"eps{r[0]}" for r in TABLE])
@pytest.mark.parametrize("speed_hz", [40.0, -40.0])
def test_dimensionless_coefficients_match_the_table_and_the_formulas(row, speed_hz):
    eps = row[0]
    k_film = 0.1 * 0.05 * 0.03**3 / (4 * 1e-8)
    w = 2 * np.pi * abs(speed_hz)
    load = k_film * w * eps * np.sqrt(np.pi**2 * (1 - eps**2) + 16 * eps**2) / (1 - eps**2) ** 2
    eq = static_equilibrium(FRISWELL, load, speed_hz)
    K, C = linearise(FRISWELL, eq)
    k = _to_load_frame(K, np.sign(speed_hz)) * 1e-4 / load
    c = _to_load_frame(C, np.sign(speed_hz)) * 1e-4 * w / load
    k_ref, c_ref = _analytical(eps)
    np.testing.assert_allclose(k, k_ref, rtol=1e-9)
    np.testing.assert_allclose(c, c_ref, rtol=1e-9)
    table_k = np.array([[row[1], row[2]], [row[3], row[4]]])
    table_c = np.array([[row[5], row[6]], [row[6], row[7]]])
    np.testing.assert_allclose(k, table_k, atol=6e-4)  # the table is rounded to 3 decimals
    np.testing.assert_allclose(c, table_c, atol=6e-4)
    assert np.degrees(float(eq.attitude_angle)) == pytest.approx(row[8], abs=0.051)


def test_floating_ring_films_each_match_the_short_bearing_formulas():
    inner, outer = Film(3.5e-3, 4.5e-3, 12e-6, 6e-3), Film(5.75e-3, 5.5e-3, 29e-6, 10e-3)
    bearing = FloatingRingBearing(6, inner, outer, 2.5e-3, 5.7e-8)
    load = 2.0
    eq = static_equilibrium(bearing, load, 800.0)
    coefficients = linearise(bearing, eq)
    assert isinstance(coefficients, FloatingRingCoefficients)
    w_j, w_r = float(eq.journal_omega), float(eq.ring_omega)
    cases = (
        (coefficients.inner, eq.eccentricity_inner, load, w_j + w_r, 12e-6),
        (coefficients.outer, eq.eccentricity_outer, load + 2.5e-3 * GRAVITY, w_r, 29e-6),
    )
    for (K, C), eps, film_load, w, clearance in cases:
        k_ref, c_ref = _analytical(float(eps))
        np.testing.assert_allclose(_to_load_frame(K, 1.0), film_load / clearance * k_ref, rtol=1e-8)
        np.testing.assert_allclose(_to_load_frame(C, 1.0), film_load / (clearance * w) * c_ref, rtol=1e-8)


def test_jit_vmap_and_grad_of_coefficients():
    def stiffness_yy(mu, clearance):
        film = Film(0.05, 0.03, clearance, mu)
        K, _ = linearise(film, static_equilibrium(film, 525.0, 25.0))
        return K[1, 1]

    # One batch holds the base point and the central finite-difference neighbours.
    h = 1e-6
    mus = 0.1 * jnp.array([1.0, 1 + h, 1 - h, 1.0, 1.0])
    clearances = 1e-4 * jnp.array([1.0, 1.0, 1.0, 1 + h, 1 - h])
    batched = jax.jit(jax.vmap(stiffness_yy))(mus, clearances)
    assert float(batched[0]) == pytest.approx(float(stiffness_yy(0.1, 1e-4)), rel=1e-12)
    g_mu, g_c = jax.jit(jax.grad(stiffness_yy, argnums=(0, 1)))(0.1, 1e-4)
    assert float(g_mu) == pytest.approx(float(batched[1] - batched[2]) / (0.2 * h), rel=1e-6)
    assert float(g_c) == pytest.approx(float(batched[3] - batched[4]) / (2e-4 * h), rel=1e-6)
