import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

import rotorjax as rj
from rotorjax.reduction.craig_bampton import craig_bampton

STEEL = rj.Material(E=211e9, G=81.2e9, rho=7810.0)
BEARING_NODES = (2, 6)
BEARING_K = 2e6


def small_rotor(diameter=0.008, disk_mass=0.05):
    shaft = rj.Shaft(nodes=np.linspace(0.0, 0.12, 9), outer_diameters=jnp.full(8, diameter),
                     material=STEEL)
    disks = [rj.Disk(node=0, mass=disk_mass, Ip=5e-6, Id=3e-6),
             rj.Disk(node=8, mass=0.09, Ip=1.1e-5, Id=8e-6)]
    return rj.Rotor(shaft=shaft, disks=disks)


def interface_names(nodes=BEARING_NODES):
    return [f"{d}{n}" for n in nodes for d in ("x", "y")]


def with_bearings(K, dof_names, k=BEARING_K):
    K = np.array(K)
    for name in interface_names():
        i = dof_names.index(name)
        K[i, i] += k
    return K


def damped_frequencies_hz(structure, speed_hz):
    """Independent numpy computation: eigenvalues of the state matrix, positive roots."""
    M = np.asarray(structure.M)
    K = with_bearings(structure.K, list(structure.dof_names))
    D = np.asarray(structure.C) + 2 * np.pi * speed_hz * np.asarray(structure.G)
    n = M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(M, K), -np.linalg.solve(M, D)]])
    lam = np.linalg.eigvals(A)
    return np.sort(lam.imag[lam.imag > 0]) / (2 * np.pi)


def test_reduced_coordinates_layout_and_normalisation():
    rotor = small_rotor()
    red = craig_bampton(rotor, interface_names(), n_modes=6)
    assert red.dof_names == ("x2", "y2", "x6", "y6", "mode0", "mode1", "mode2", "mode3",
                             "mode4", "mode5")
    assert red.T.shape == (36, 10) and red.M.shape == (10, 10) and red.M.dtype == jnp.float64
    assert red.interface_dofs == (8, 9, 24, 25) and red.full_dof_names == rotor.dof_names
    T = np.asarray(red.T)
    np.testing.assert_array_equal(T[list(red.interface_dofs)], np.eye(4, 10))
    # unit modal mass, modal stiffness = omega^2, no modal-interface stiffness coupling
    np.testing.assert_allclose(np.asarray(red.M)[4:, 4:], np.eye(6), atol=1e-12)
    omega2 = (2 * np.pi * np.asarray(red.fixed_interface_frequencies_hz)) ** 2
    np.testing.assert_allclose(np.asarray(red.K)[4:, 4:], np.diag(omega2), rtol=1e-9,
                               atol=1e-9 * omega2.max())
    np.testing.assert_allclose(np.asarray(red.K)[:4, 4:], 0.0, atol=1e-7 * omega2.max())
    # fixed-interface frequencies: the structure clamped (x, y) at the bearings
    interior = [i for i in range(36) if i not in red.interface_dofs]
    ii = np.ix_(interior, interior)
    expected = np.sqrt(sl.eigh(np.asarray(rotor.K)[ii], np.asarray(rotor.M)[ii],
                               eigvals_only=True)[:6]) / (2 * np.pi)
    np.testing.assert_allclose(red.fixed_interface_frequencies_hz, expected, rtol=1e-9)
    np.testing.assert_allclose(red.expand(jnp.eye(10)), T)
    f = jnp.arange(36.0)
    np.testing.assert_allclose(red.reduce_force(f), T.T @ np.arange(36.0))


def test_static_interface_response_is_exact():
    """Constraint modes make the reduction exact for loads on the interface."""
    rotor = small_rotor()
    red = craig_bampton(rotor, interface_names(), n_modes=2)
    f = np.zeros(36)
    f[[8, 25]] = [1.0, -2.0]
    u_full = np.linalg.solve(with_bearings(rotor.K, list(rotor.dof_names)), f)
    u_red = np.linalg.solve(with_bearings(red.K, list(red.dof_names)), np.asarray(red.T).T @ f)
    np.testing.assert_allclose(np.asarray(red.T) @ u_red, u_full, rtol=1e-9,
                               atol=1e-12 * np.abs(u_full).max())


@pytest.mark.parametrize("speed_hz", [0.0, 2000.0])
def test_all_interior_modes_reproduce_the_full_model(speed_hz):
    rotor = small_rotor()
    red = craig_bampton(rotor, interface_names(), n_modes=32)
    np.testing.assert_allclose(damped_frequencies_hz(red, speed_hz),
                               damped_frequencies_hz(rotor, speed_hz), rtol=1e-8)


@pytest.mark.parametrize("speed_hz", [0.0, 1500.0, 3500.0])
def test_truncated_reduction_keeps_the_low_frequencies(speed_hz):
    rotor = small_rotor()
    red = craig_bampton(rotor, interface_names(), n_modes=10)
    full = damped_frequencies_hz(rotor, speed_hz)[:6]
    reduced = damped_frequencies_hz(red, speed_hz)[:6]
    np.testing.assert_allclose(reduced, full, rtol=1e-3)
    assert np.all(reduced >= full * (1 - 1e-9))  # Rayleigh-Ritz: from above (speed 0)


def test_generic_structure_with_six_dof_names():
    """No 4-DOF-per-node assumption: a 3D spring chain with 6 named DOFs per node."""
    rng = np.random.default_rng(0)
    n_nodes, per_node = 5, ("ux", "uy", "uz", "rx", "ry", "rz")
    n = 6 * n_nodes
    names = [f"{d}{k}" for k in range(n_nodes) for d in per_node]
    A = rng.normal(size=(n, n))
    K = A @ A.T + n * np.eye(n)
    M = np.diag(rng.uniform(0.5, 2.0, n))
    housing = rj.LinearStructure.from_matrices(M, K, C=1e-3 * K, dof_names=names)
    interface = ["ux0", "uy0", "uz4", "rz2"]
    red = craig_bampton(housing, interface, n_modes=n - 4)
    assert red.dof_names[:4] == tuple(interface)
    np.testing.assert_allclose(np.sort(sl.eigh(red.K, red.M, eigvals_only=True)),
                               sl.eigh(K, M, eigvals_only=True), rtol=1e-9)
    np.testing.assert_allclose(red.C, 1e-3 * red.K, rtol=1e-9, atol=1e-12)
    by_index = craig_bampton(housing, [names.index(d) for d in interface], n_modes=3)
    by_name = craig_bampton(housing, interface, n_modes=3)
    np.testing.assert_allclose(by_index.K, by_name.K)


@pytest.mark.parametrize(
    "interface, n_modes, message",
    [
        (["x2", "y2", "z2"], 4, r"interface_dofs\[2\] = 'z2'"),
        (["x2", "x2"], 4, "repeated"),
        ([0, 99], 4, r"interface_dofs\[1\] = 99"),
        (["x2", "y2"], 35, "n_modes"),
    ],
)
def test_bad_arguments_raise(interface, n_modes, message):
    with pytest.raises(ValueError, match=message):
        craig_bampton(small_rotor(), interface, n_modes)


@jax.jit
def lowest_reduced_frequency_hz(diameter, disk_mass=0.05):
    """Lowest supported frequency at rest of the reduced model (isotropic: degenerate pairs)."""
    red = craig_bampton(small_rotor(diameter, disk_mass), interface_names(), n_modes=6)
    K = red.K.at[jnp.arange(4), jnp.arange(4)].add(BEARING_K)
    L = jnp.linalg.cholesky(red.M)
    A = jax.scipy.linalg.solve_triangular(
        L, jax.scipy.linalg.solve_triangular(L, K, lower=True).T, lower=True)
    return jnp.sqrt(jnp.linalg.eigvalsh(0.5 * (A + A.T))[0]) / (2 * jnp.pi)


def test_jit_vmap_and_grad_through_the_reduction():
    f0 = lowest_reduced_frequency_hz(0.008)
    assert np.isclose(jax.jit(lowest_reduced_frequency_hz)(0.008), f0, rtol=1e-12)
    batch = jax.vmap(lowest_reduced_frequency_hz, in_axes=(None, 0))(0.008,
                                                                    jnp.array([0.05, 0.1]))
    assert batch.shape == (2,) and batch[1] < batch[0]
    # fixed-interface modes come in degenerate x/y pairs: the gradient must stay finite
    x0 = np.array([0.008, 0.05])
    grad = jax.jit(jax.grad(lowest_reduced_frequency_hz, argnums=(0, 1)))(*x0)
    for k in range(2):
        h = np.zeros(2)
        h[k] = 1e-6 * x0[k]
        fd = (lowest_reduced_frequency_hz(*(x0 + h)) - lowest_reduced_frequency_hz(*(x0 - h)))
        assert np.isfinite(grad[k]) and np.isclose(grad[k], fd / (2 * h[k]), rtol=1e-5)


def test_reference_rotor_on_journal_bearings_within_half_a_percent():
    """Journal x, y as interface, 10 fixed-interface modes: the lowest 6 frequencies of
    the supported reference rotor stay within 0.5 % of the full model up to 3500 Hz."""
    from rotorjax.presets import REFERENCE_ROTOR_NODES as nodes
    from rotorjax.presets import reference_rotor

    rotor = reference_rotor()
    journals = (nodes.compressor_bearing, nodes.turbine_bearing)
    supports = [rj.LinearBearing(node=k, kxx=1e6, kyy=1e6, cxx=30.0, cyy=30.0) for k in journals]
    reduced = craig_bampton(rotor, [f"{d}{k}" for k in journals for d in "xy"], n_modes=10)
    speeds = jnp.array([0.0, 1000.0, 2000.0, 3500.0])
    error = np.asarray(rj.reduction_error(rotor, reduced, speeds, supports, n_freqs=6))
    assert error.shape == (4, 6)
    assert np.abs(error).max() < 5e-3, error
