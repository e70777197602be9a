import jax
import jax.numpy as jnp
import matplotlib
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.model.shaft import cowper_shear_coefficient

matplotlib.use("Agg")

STEEL = rj.Material(E=211e9, G=81.2e9, rho=7810.0)


def uniform_shaft(nodes, diameter, material):
    nodes = np.asarray(nodes, dtype=float)
    return rj.Shaft(nodes=nodes, outer_diameters=np.full(len(nodes) - 1, diameter),
                    material=material)


def state_space_frequencies_hz(M, K, D):
    """Independent numpy eigen-solution: positive damped frequencies, their eigenvectors."""
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    lam, vec = np.linalg.eig(A)
    keep = np.flatnonzero(lam.imag > 0)
    order = keep[np.argsort(lam.imag[keep])]
    return lam.imag[order] / (2 * np.pi), vec[:n, order]


def small_rotor(diameter=0.008, turbine_mass=0.095):
    """A coarse 10-element turbocharger-like rotor (cheap eigen-solutions in tests)."""
    nodes = np.linspace(0.0, 0.13, 11)
    d = jnp.full(10, 0.008).at[5].set(diameter)
    shaft = rj.Shaft(nodes=nodes, outer_diameters=d, material=STEEL)
    disks = [rj.Disk(node=1, mass=0.035, Ip=5.6e-6, Id=4.0e-6),
             rj.Disk(node=9, mass=turbine_mass, Ip=1.16e-5, Id=9.0e-6)]
    return rj.Rotor(shaft=shaft, disks=disks)


BEARING_NODES = (4, 6)


def supports(k_compressor_x=1e6):
    """Anisotropic bearings (kxx != kyy): no repeated eigenvalues."""
    return [rj.LinearBearing(node=BEARING_NODES[0], kxx=k_compressor_x, kyy=1.3e6, cxx=20.0,
                             cyy=25.0),
            rj.LinearBearing(node=BEARING_NODES[1], kxx=1e6, kyy=1.3e6, cxx=20.0, cyy=25.0)]


def test_damped_single_mass_closed_form():
    m, k, c = 2.0, 8e5, 40.0
    jeffcott = rj.Rotor.from_matrices(M=m * np.eye(2), K=k * np.eye(2), C=c * np.eye(2),
                                      dof_names=("x0", "y0"))
    res = rj.modal_analysis(jeffcott, speed_hz=0.0)
    zeta = c / (2 * np.sqrt(k * m))
    omega_d = np.sqrt(k / m) * np.sqrt(1 - zeta**2)
    np.testing.assert_allclose(res.frequencies_hz, omega_d / (2 * np.pi), rtol=1e-12)
    np.testing.assert_allclose(res.damping_ratio, zeta, rtol=1e-10)
    np.testing.assert_allclose(res.log_dec, 2 * np.pi * zeta / np.sqrt(1 - zeta**2), rtol=1e-10)
    assert res.eigenvalues.shape == (2,) and res.mode_shapes.shape == (2, 2)
    assert res.frequencies_hz.dtype == jnp.float64


def test_jeffcott_rotor_critical_speed_matches_closed_form():
    """Central disk on a light simply supported shaft: omega^2 = k_eff / m with
    1 / k_eff = L^3 / (48 E I) + L / (4 kappa G A) + 1 / (2 k_b) (beam + shear + bearings)."""
    light = rj.Material(E=211e9, G=81.2e9, rho=1.0)  # the shaft carries no mass
    L, d, m, k_b = 0.5, 0.012, 1.5, 5e6
    shaft = uniform_shaft(np.linspace(0, L, 11), d, light)
    rotor = rj.Rotor(shaft=shaft, point_masses=[rj.PointMass(node=5, mass=m)])
    supports = [rj.LinearBearing(node=0, kxx=k_b, kyy=k_b),
                rj.LinearBearing(node=10, kxx=k_b, kyy=k_b)]
    A, I = np.pi * d**2 / 4, np.pi * d**4 / 64
    kappa = float(cowper_shear_coefficient(0.0, d, float(light.nu)))
    k_eff = 1 / (L**3 / (48 * 211e9 * I) + L / (4 * kappa * 81.2e9 * A) + 1 / (2 * k_b))
    f_n = np.sqrt(k_eff / m) / (2 * np.pi)
    camp = rj.campbell(rotor, jnp.linspace(0.0, 2 * f_n, 21), supports, n_modes=2)
    np.testing.assert_allclose(camp.frequencies_hz, f_n, rtol=1e-4)
    critical, whirl, mode = camp.critical_speeds()
    np.testing.assert_allclose(critical, f_n, rtol=1e-4)
    assert len(critical) == 2 and set(mode) == {0, 1}
    np.testing.assert_allclose(camp.critical_speeds_hz, critical)


def overhung_disk(speed_hz):
    """Disk at the free end of a light shaft on two stiff bearings.

    Returns the FE modes and an independent analytical model: the rigid disk
    (m, Id, Ip) on the tip flexibility of an overhanging Timoshenko beam (span a,
    overhang c), from the unit-load method f_ij = int M_i M_j / EI + int V_i V_j / kGA:
    tip force:  M = c z / a (span), a + c - z (overhang); tip moment: M = z / a, 1.
    """
    a, c, d = 0.10, 0.08, 0.012
    m, Ip, Id = 0.5, 2.0e-3, 1.2e-3
    k_b = 1e12
    material = rj.Material(E=211e9, G=81.2e9, rho=1.0)  # no shaft mass
    nodes = np.concatenate([np.linspace(0, a, 6), np.linspace(a, a + c, 5)[1:]])
    rotor = rj.Rotor(shaft=uniform_shaft(nodes, d, material),
                     disks=[rj.Disk(node=9, mass=m, Ip=Ip, Id=Id)])
    supports = [rj.LinearBearing(node=0, kxx=k_b, kyy=k_b),
                rj.LinearBearing(node=5, kxx=k_b, kyy=k_b)]
    res = rj.modal_analysis(rotor, speed_hz, supports, n_modes=4)

    EI = 211e9 * np.pi * d**4 / 64
    kGA = float(cowper_shear_coefficient(0.0, d, float(material.nu))) * 81.2e9 * np.pi * d**2 / 4
    bending = np.array([[c**2 * (a + c) / 3, c * (2 * a + 3 * c) / 6],
                        [c * (2 * a + 3 * c) / 6, (a + 3 * c) / 3]]) / EI
    shear = np.array([[c**2 / a + c, c / a], [c / a, 1 / a]]) / kGA
    flexibility = bending + shear
    k_plane = np.linalg.inv(flexibility)  # (x, rot_y) with rot_y = dx/dz
    S = np.diag([1.0, -1.0])  # (y, rot_x) with rot_x = -dy/dz
    x, y, rx, ry = 0, 1, 2, 3
    K = np.zeros((4, 4))
    K[np.ix_([x, ry], [x, ry])] = k_plane
    K[np.ix_([y, rx], [y, rx])] = S @ k_plane @ S
    G = np.zeros((4, 4))
    G[rx, ry], G[ry, rx] = Ip, -Ip
    M = np.diag([m, m, Id, Id])
    f_exact, vec = state_space_frequencies_hz(M, K, 2 * np.pi * speed_hz * G)
    whirl_exact = np.where((vec[x] * np.conj(vec[y])).imag > 0, "forward", "backward")
    return res, f_exact, whirl_exact


@pytest.mark.parametrize("speed_hz", [300.0, 1500.0])
def test_overhung_disk_gyroscopic_splitting_matches_analytical_model(speed_hz):
    res, f_exact, whirl_exact = overhung_disk(speed_hz)
    np.testing.assert_allclose(res.frequencies_hz, f_exact, rtol=2e-5)
    assert list(res.whirl) == list(whirl_exact)
    assert sorted(res.whirl) == ["backward", "backward", "forward", "forward"]
    rest, f_rest, _ = overhung_disk(0.0)
    f, f0 = np.asarray(res.frequencies_hz), np.asarray(rest.frequencies_hz)
    forward = res.whirl == "forward"
    # each pair splits: forward above its speed-0 value, backward below
    assert np.all(f[forward] > f0[forward] * (1 + 1e-3))
    assert np.all(f[~forward] < f0[~forward] * (1 - 1e-3))


def rigid_rotor_with_bearings():
    """A very stiff (E x 1e5) steel shaft with an overhung disk on two bearings: a rigid body."""
    rigid_steel = rj.Material(E=211e14, G=81.2e14, rho=7810.0)
    L, d = 0.15, 0.012
    shaft = uniform_shaft(np.linspace(0.0, L, 7), d, rigid_steel)
    disk = rj.Disk(node=6, mass=0.3, Ip=8e-4, Id=5e-4)
    supports = [rj.LinearBearing(node=0, kxx=2e6, kyy=2e6),
                rj.LinearBearing(node=4, kxx=3e6, kyy=3e6)]
    # rigid-body inertia about the centre of mass, shaft included
    m_s = 7810.0 * np.pi * d**2 / 4 * L
    m = m_s + 0.3
    z_g = (m_s * L / 2 + 0.3 * L) / m
    I_t = m_s * (L**2 / 12 + d**2 / 16) + m_s * (L / 2 - z_g) ** 2 + 5e-4 + 0.3 * (L - z_g) ** 2
    Ip = m_s * d**2 / 8 + 8e-4
    arm = np.array([0.0, 0.1]) - z_g
    k = np.array([2e6, 3e6])
    k_plane = np.array([[k.sum(), k @ arm], [k @ arm, k @ arm**2]])
    S = np.diag([1.0, -1.0])
    K = np.zeros((4, 4))
    K[np.ix_([0, 3], [0, 3])] = k_plane
    K[np.ix_([1, 2], [1, 2])] = S @ k_plane @ S
    G = np.zeros((4, 4))
    G[2, 3], G[3, 2] = Ip, -Ip
    return rj.Rotor(shaft=shaft, disks=[disk]), supports, np.diag([m, m, I_t, I_t]), K, G


def test_rigid_rotor_includes_the_shafts_own_inertia_and_gyroscopics():
    rotor, supports, M, K, G = rigid_rotor_with_bearings()
    for speed_hz in (0.0, 800.0):
        res = rj.modal_analysis(rotor, speed_hz, supports, n_modes=4)
        f_exact, _ = state_space_frequencies_hz(M, K, 2 * np.pi * speed_hz * G)
        # residual: the shaft's flexibility (f / f_bending)^2 ~ 1e-5
        np.testing.assert_allclose(res.frequencies_hz, f_exact, rtol=2e-5)


def test_reduced_model_with_supports_at_interface_nodes():
    rotor = small_rotor()
    bearings = [rj.LinearBearing(node=4, kxx=1e6, kyy=1.2e6, cxx=30.0, cyy=30.0),
                rj.LinearBearing(node=6, kxx=1e6, kyy=1.2e6, kxy=2e5, kyx=-2e5, cxx=30.0,
                                 cyy=30.0)]
    interface = [f"{d}{k}" for k in BEARING_NODES for d in "xy"]
    reduced = rj.craig_bampton(rotor, interface, n_modes=40)  # all interior modes: exact
    full_res = rj.modal_analysis(rotor, 1000.0, bearings, n_modes=8)
    red_res = rj.modal_analysis(reduced, 1000.0, bearings, n_modes=8)
    np.testing.assert_allclose(red_res.eigenvalues, full_res.eigenvalues, rtol=1e-8)
    assert list(red_res.whirl) == list(full_res.whirl)
    assert red_res.dof_names == rotor.dof_names and red_res.mode_shapes.shape == (44, 8)
    with pytest.raises(ValueError, match=r"supports\[0\].node = 3"):
        rj.modal_analysis(reduced, 0.0, [rj.LinearBearing(node=3, kxx=1e6)])


def test_structure_without_orbit_dofs_has_no_whirl():
    s = rj.LinearStructure.from_matrices(np.eye(2), np.diag([1.0, 4.0]), dof_names=("a", "b"))
    res = rj.modal_analysis(s)
    assert list(res.whirl) == ["none", "none"]
    np.testing.assert_allclose(res.frequencies_hz, [1 / (2 * np.pi), 2 / (2 * np.pi)])


def test_campbell_is_vmap_of_modal_analysis_and_jit_compatible():
    rotor, bearings = small_rotor(), supports()
    speeds = jnp.array([0.0, 700.0, 2100.0])
    camp = rj.campbell(rotor, speeds, bearings, n_modes=6)
    assert camp.eigenvalues.shape == (3, 6) and camp.whirl_sign.shape == (3, 6)
    for s, speed in enumerate(speeds):
        single = rj.modal_analysis(rotor, speed, bearings, n_modes=6)
        np.testing.assert_allclose(camp.eigenvalues[s], single.eigenvalues, rtol=1e-10)
    jitted = jax.jit(lambda r, s: rj.campbell(r, s, bearings, n_modes=6))(rotor, speeds)
    np.testing.assert_allclose(jitted.eigenvalues, camp.eigenvalues, rtol=1e-10)
    # the conical pair splits: forward rises, backward falls with speed
    f, w = np.asarray(camp.frequencies_hz), np.asarray(camp.whirl_sign)
    assert sorted(w[2, :2]) == [-1, 1]
    assert f[2, :2][w[2, :2] == 1] > f[0, 1] and f[2, :2][w[2, :2] == -1] < f[0, 0]


def test_grad_of_natural_frequency_matches_finite_differences():
    """d f / d (diameter, disk mass, bearing stiffness) of the first bending mode on
    anisotropic bearings (distinct eigenvalues), against central differences."""

    def frequency(params):
        diameter, turbine_mass, k_bearing = params
        rotor = small_rotor(diameter, turbine_mass)
        return rj.modal_analysis(rotor, 1200.0, supports(k_bearing), n_modes=6).frequencies_hz[4]

    x0 = jnp.array([0.009, 0.095, 1e6])
    f = jax.jit(frequency)
    grad = jax.jit(jax.grad(frequency))(x0)
    for k in range(3):
        h = jnp.zeros(3).at[k].set(1e-5 * x0[k])
        fd = (f(x0 + h) - f(x0 - h)) / (2 * h[k])
        assert np.isclose(grad[k], fd, rtol=1e-5), (k, grad[k], fd)
    assert grad[0] > 0 and grad[1] < 0 and grad[2] > 0
    # vmap over the parameters: a batch of designs in one call
    batch = jnp.stack([x0, x0 * jnp.array([1.1, 1.0, 1.0]), x0 * jnp.array([1.0, 1.0, 2.0])])
    np.testing.assert_allclose(jax.vmap(f)(batch), [f(x) for x in batch], rtol=1e-10)


def test_campbell_plot(tmp_path):
    import matplotlib.pyplot as plt

    camp = rj.campbell(small_rotor(), jnp.linspace(0.0, 3500.0, 15), supports(), n_modes=8)
    path = tmp_path / "campbell.png"
    fig = camp.plot(path)
    assert path.stat().st_size > 10_000
    labels = fig.axes[0].get_legend_handles_labels()[1]
    assert {"forward", "backward", "1x"} <= set(labels)
    assert len(camp.critical_speeds_hz) >= 2
    assert sum(label.startswith("critical") for label in labels) == len(camp.critical_speeds_hz)
    fig, ax = plt.subplots()
    assert camp.plot(ax, max_frequency_hz=2000.0) is fig
    assert ax.get_ylim() == (0.0, 2000.0)
    plt.close(fig)
