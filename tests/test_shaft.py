import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

import rotorjax as rj
from rotorjax.model.shaft import cowper_shear_coefficient

STEEL = rj.Material(E=211e9, G=81.2e9, rho=7810.0)
X_PLANE = [0, 3, 4, 7]  # (x1, rot_y1, x2, rot_y2) of an element


def uniform_shaft(length, diameter, n_elements, material=STEEL, inner=0.0):
    return rj.Shaft(
        nodes=np.linspace(0.0, length, n_elements + 1),
        outer_diameters=np.full(n_elements, diameter),
        inner_diameters=np.full(n_elements, inner),
        material=material,
    )


def planar_frequencies_hz(shaft, fixed_nodes=()):
    """Bending frequencies of the x-z plane with x = 0 at ``fixed_nodes`` (scipy eigh)."""
    keep = np.array([d for node in range(shaft.n_nodes) for d in (4 * node, 4 * node + 3)])
    keep = np.array([d for d in keep if d // 4 not in fixed_nodes or d % 4 != 0])
    M = np.asarray(shaft.M)[np.ix_(keep, keep)]
    K = np.asarray(shaft.K)[np.ix_(keep, keep)]
    omega2 = sl.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.abs(omega2)) / (2 * np.pi)


def section(d):
    return np.pi * d**2 / 4, np.pi * d**4 / 64


def euler_bernoulli_pinned_hz(mode, L, d, m=STEEL):
    A, I = section(d)
    return (mode * np.pi / L) ** 2 * np.sqrt(float(m.E) * I / (float(m.rho) * A)) / (2 * np.pi)


def timoshenko_pinned_hz(mode, L, d, m=STEEL):
    """Both roots (bending, shear spectrum) of the Timoshenko frequency equation of a
    simply supported beam.

    W sin(kz), Phi cos(kz), k = n pi / L in rho A w'' = kGA (w'' - phi'),
    rho I phi'' = E I phi'' + kGA (w' - phi) gives
    (kGA k^2 - rho A w^2)(E I k^2 + kGA - rho I w^2) = (kGA k)^2.
    """
    A, I = section(d)
    E, G, rho = float(m.E), float(m.G), float(m.rho)
    kGA = float(cowper_shear_coefficient(0.0, d, float(m.nu))) * G * A
    k = mode * np.pi / L
    # quadratic in s = w^2: a s^2 + b s + c = 0
    a = rho * A * rho * I
    b = -(rho * A * (E * I * k**2 + kGA) + rho * I * kGA * k**2)
    c = kGA * k**2 * (E * I * k**2 + kGA) - (kGA * k) ** 2
    s = (-b + np.array([-1.0, 1.0]) * np.sqrt(b**2 - 4 * a * c)) / (2 * a)
    return np.sqrt(s) / (2 * np.pi)


def test_element_matrices_match_quadrature_of_timoshenko_shape_functions():
    """Closed-form element matrices against Gauss quadrature of the interdependent
    interpolation (Timoshenko) shape functions of a thick hollow element."""
    L, do, di = 0.012, 0.02, 0.008
    shaft = rj.Shaft(nodes=[0.0, L], outer_diameters=[do], inner_diameters=[di], material=STEEL)
    A, I = float(shaft.areas[0]), float(shaft.area_moments[0])
    E, G, rho = float(STEEL.E), float(STEEL.G), float(STEEL.rho)
    kappa = float(shaft.shear_coefficients[0])
    Phi = 12 * E * I / (kappa * G * A * L**2)
    assert Phi > 1.0  # the shear terms matter

    xi, weights = np.polynomial.legendre.leggauss(8)
    xi, weights = (xi + 1) / 2, weights / 2
    c = 1 / (1 + Phi)
    Nw = c * np.stack([1 - 3 * xi**2 + 2 * xi**3 + Phi * (1 - xi),
                       L * (xi - 2 * xi**2 + xi**3 + Phi * (xi - xi**2) / 2),
                       3 * xi**2 - 2 * xi**3 + Phi * xi,
                       L * (-xi**2 + xi**3 - Phi * (xi - xi**2) / 2)], axis=1)
    dNw = c / L * np.stack([-6 * xi + 6 * xi**2 - Phi,
                            L * (1 - 4 * xi + 3 * xi**2 + Phi * (1 - 2 * xi) / 2),
                            6 * xi - 6 * xi**2 + Phi,
                            L * (-2 * xi + 3 * xi**2 - Phi * (1 - 2 * xi) / 2)], axis=1)
    Nphi = c * np.stack([6 * (xi**2 - xi) / L, 1 - 4 * xi + 3 * xi**2 + Phi * (1 - xi),
                         6 * (xi - xi**2) / L, -2 * xi + 3 * xi**2 + Phi * xi], axis=1)
    dNphi = c / L * np.stack([6 * (2 * xi - 1) / L, -4 + 6 * xi - Phi,
                              6 * (1 - 2 * xi) / L, -2 + 6 * xi + Phi], axis=1)
    gamma = dNw - Nphi

    def integrate(a, b):
        return L * np.einsum("q,qi,qj->ij", weights, a, b)

    mass_expected = rho * A * integrate(Nw, Nw) + rho * I * integrate(Nphi, Nphi)
    stiffness_expected = E * I * integrate(dNphi, dNphi) + kappa * G * A * integrate(gamma, gamma)
    gyro_expected = 2 * rho * I * integrate(Nphi, Nphi)

    mass, stiffness, gyro = (np.asarray(m[0]) for m in shaft.element_matrices())
    np.testing.assert_allclose(mass[np.ix_(X_PLANE, X_PLANE)], mass_expected,
                               rtol=1e-12, atol=1e-12 * np.abs(mass_expected).max())
    np.testing.assert_allclose(stiffness[np.ix_(X_PLANE, X_PLANE)], stiffness_expected,
                               rtol=1e-12, atol=1e-12 * np.abs(stiffness_expected).max())
    # y-z plane: (y, rot_x) = S (w, phi), S = diag(1, -1)
    S = np.diag([1.0, -1.0, 1.0, -1.0])
    Y_PLANE = [1, 2, 5, 6]
    np.testing.assert_allclose(mass[np.ix_(Y_PLANE, Y_PLANE)], S @ mass_expected @ S,
                               rtol=1e-12, atol=1e-12 * np.abs(mass_expected).max())
    # gyroscopic coupling rot_x-row / rot_y-column: + rho J int N_phi^T N_phi on rotations
    np.testing.assert_allclose(gyro[np.ix_(Y_PLANE, X_PLANE)], -S @ gyro_expected,
                               rtol=1e-12, atol=1e-12 * np.abs(gyro_expected).max())


def test_cowper_coefficients():
    assert np.isclose(cowper_shear_coefficient(0.0, 1.0, 0.3), 6 * 1.3 / 8.8)
    # thin-walled tube limit 2 (1 + nu) / (4 + 3 nu) (Cowper 1966)
    assert np.isclose(cowper_shear_coefficient(1.0 - 1e-9, 1.0, 0.3), 2.6 / 4.9, rtol=1e-6)


def test_slender_pinned_pinned_converges_to_euler_bernoulli():
    L, d = 1.0, 0.005  # L / d = 200: shear and rotary inertia below 3e-4 for 3 modes
    modes = (1, 2, 3)
    euler = np.array([euler_bernoulli_pinned_hz(k, L, d) for k in modes])
    timoshenko = np.array([timoshenko_pinned_hz(k, L, d)[0] for k in modes])
    errors = []
    for n in (5, 10, 20, 40):
        f = planar_frequencies_hz(uniform_shaft(L, d, n), fixed_nodes=(0, n))[:3]
        errors.append(np.abs(f / timoshenko - 1).max())
    assert errors[-1] < 1e-5
    assert all(e1 < e0 / 8 for e0, e1 in zip(errors, errors[1:]))  # O(h^4) convergence
    np.testing.assert_allclose(f, euler, rtol=3e-4)


def test_slender_free_free_converges_to_euler_bernoulli():
    L, d = 1.0, 0.005  # L / d = 200
    shaft = uniform_shaft(L, d, 30)
    f = planar_frequencies_hz(shaft)
    A, I = section(d)
    beta_L = np.array([4.730040745, 7.853204624, 10.99560784])
    expected = beta_L**2 * np.sqrt(float(STEEL.E) * I / (float(STEEL.rho) * A * L**4)) / (2 * np.pi)
    assert np.all(f[:2] < 1e-2)  # rigid translation and tilt
    np.testing.assert_allclose(f[2:5], expected, rtol=5e-4)


def test_stubby_pinned_pinned_matches_timoshenko_not_euler_bernoulli():
    L, d = 0.05, 0.02  # L / d = 2.5
    bending, shear = np.array([timoshenko_pinned_hz(k, L, d) for k in (1, 2, 3)]).T
    euler = np.array([euler_bernoulli_pinned_hz(k, L, d) for k in (1, 2, 3)])
    errors = []
    for n in (10, 20, 40):
        f = planar_frequencies_hz(uniform_shaft(L, d, n), fixed_nodes=(0, n))
        errors.append(np.abs(f[:3] / bending - 1).max())
    assert errors[-1] < 2e-3
    assert all(e1 < e0 / 3.5 for e0, e1 in zip(errors, errors[1:]))  # O(h^2) here
    assert np.all(euler / bending > 1.15)  # the Timoshenko correction is large here
    # shear ("second spectrum") branch: n = 0 (w = 0, uniform section rotation) below the
    # fourth bending mode, and n = 1 above it
    second_spectrum = [timoshenko_pinned_hz(0, L, d)[1], shear[0]]
    np.testing.assert_allclose(f[[3, 5]], second_spectrum, rtol=2e-3)


def test_both_bending_planes_are_identical():
    shaft = uniform_shaft(0.3, 0.02, 6)
    f_all = sl.eigh(np.asarray(shaft.K), np.asarray(shaft.M), eigvals_only=True)
    f_x = planar_frequencies_hz(shaft) * 2 * np.pi
    np.testing.assert_allclose(np.sqrt(np.abs(f_all[4::2])), f_x[2:], rtol=1e-9)


def test_assembled_matrices_symmetry_and_rigid_body_mass():
    shaft = rj.Shaft(nodes=[0.0, 0.01, 0.03, 0.04], outer_diameters=[0.01, 0.02, 0.012],
                     inner_diameters=[0.0, 0.01, 0.004], material=STEEL)
    M, K, G = (np.asarray(a) for a in (shaft.M, shaft.K, shaft.G))
    assert M.shape == K.shape == G.shape == (16, 16) and M.dtype == np.float64
    np.testing.assert_allclose(M, M.T, atol=0)
    np.testing.assert_allclose(K, K.T, rtol=1e-14, atol=1e-14 * np.abs(K).max())
    np.testing.assert_allclose(G, -G.T, atol=0)
    translation = np.zeros(16)
    translation[0::4] = 1.0
    assert np.isclose(translation @ M @ translation, float(shaft.mass))
    np.testing.assert_allclose(K @ translation, 0.0, atol=1e-6 * np.abs(K).max())
    # rigid tilt about y (rot_y = 1, x = z): no strain; G q gives the polar inertia
    z = np.asarray(shaft.nodes)
    tilt = np.zeros(16)
    tilt[0::4], tilt[3::4] = z, 1.0
    np.testing.assert_allclose(K @ tilt, 0.0, atol=1e-9 * np.abs(K).max())
    polar = float(STEEL.rho) * np.sum(2 * np.asarray(shaft.area_moments) * np.diff(z))
    tilt_x = np.zeros(16)
    tilt_x[1::4], tilt_x[2::4] = -z, 1.0  # rot_x = -dy/dz
    assert np.isclose(tilt_x @ G @ tilt, polar)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(nodes=[0.0, 0.02, 0.01], outer_diameters=[0.01, 0.01]), "Shaft.nodes"),
        (dict(nodes=[0.0, 0.01, 0.01], outer_diameters=[0.01, 0.01]), "Shaft.nodes"),
        (dict(nodes=[0.0, 0.01, 0.02], outer_diameters=[0.01, -0.01]), "Shaft.outer_diameters"),
        (dict(nodes=[0.0, 0.01, 0.02], outer_diameters=[0.01, 0.0]), "Shaft.outer_diameters"),
        (dict(nodes=[0.0, 0.01, 0.02], outer_diameters=[0.01]), "Shaft.outer_diameters"),
        (dict(nodes=[0.0, 0.01, 0.02], outer_diameters=[0.01, 0.01],
              inner_diameters=[0.005, 0.01]), "Shaft.inner_diameters"),
        (dict(nodes=[0.0, 0.01, 0.02], outer_diameters=[0.01, 0.01],
              inner_diameters=[-0.001, 0.0]), "Shaft.inner_diameters"),
        (dict(nodes=[0.0], outer_diameters=[]), "Shaft.nodes"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        rj.Shaft(material=STEEL, **kwargs)


def test_jit_vmap_grad_over_diameters():
    nodes = jnp.linspace(0.0, 0.1, 5)

    def first_entry_of_K(d):
        return rj.Shaft(nodes=nodes, outer_diameters=d, material=STEEL).K[0, 0]

    d0 = jnp.full(4, 0.01)
    assert np.isclose(jax.jit(first_entry_of_K)(d0), first_entry_of_K(d0))
    batch = jax.vmap(first_entry_of_K)(jnp.stack([d0, 2 * d0]))
    assert batch.shape == (2,) and batch[1] > batch[0]

    def mass(d):
        return rj.Shaft(nodes=nodes, outer_diameters=d, material=STEEL).mass

    grad = jax.grad(mass)(d0)
    np.testing.assert_allclose(grad, float(STEEL.rho) * np.pi / 2 * 0.01 * 0.025, rtol=1e-12)
