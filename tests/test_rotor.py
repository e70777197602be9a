import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj

STEEL = rj.Material(E=211e9, G=81.2e9, rho=7810.0)


def small_rotor(**kwargs):
    shaft = rj.Shaft(nodes=np.linspace(0.0, 0.1, 5), outer_diameters=np.full(4, 0.01),
                     material=STEEL)
    disk = rj.Disk(node=1, mass=0.04, Ip=6e-6, Id=4e-6)
    defaults = dict(disks=[disk], point_masses=[rj.PointMass(node=3, mass=0.01)],
                    unbalances=[rj.Unbalance(node=disk, mass_radius=1e-7, phase=0.5)])
    return rj.Rotor(shaft=shaft, **(defaults | kwargs))


def test_assembled_matrices_add_lumped_bodies():
    rotor = small_rotor()
    shaft = rotor.shaft
    assert rotor.n_dof == 20 and rotor.M.shape == (20, 20) and rotor.M.dtype == jnp.float64
    dM = np.asarray(rotor.M - shaft.M)
    expected = np.zeros(20)
    expected[[4, 5]] = 0.04
    expected[[6, 7]] = 4e-6
    expected[[12, 13]] = 0.01
    np.testing.assert_allclose(dM, np.diag(expected), atol=1e-18)
    dG = np.asarray(rotor.G - shaft.G)
    assert dG[6, 7] == pytest.approx(6e-6) and dG[7, 6] == pytest.approx(-6e-6)
    assert np.count_nonzero(dG) == 2
    np.testing.assert_array_equal(rotor.K_acc, rotor.G)
    np.testing.assert_array_equal(rotor.K, shaft.K)
    translation = np.zeros(20)
    translation[0::4] = 1.0
    assert translation @ np.asarray(rotor.M) @ translation == pytest.approx(float(rotor.mass))
    assert float(rotor.mass) == pytest.approx(float(shaft.mass) + 0.05)


def test_dof_names_and_node_dofs():
    rotor = small_rotor()
    assert rotor.dof_names[:5] == ("x0", "y0", "rx0", "ry0", "x1")
    assert rotor.node_dofs(2) == (8, 9, 10, 11)
    assert [rotor.dof_names[i] for i in rotor.node_dofs(4)] == ["x4", "y4", "rx4", "ry4"]
    with pytest.raises(ValueError, match="node"):
        rotor.node_dofs(5)


def test_proportional_damping():
    rotor = small_rotor(damping_alpha=2.0, damping_beta=1e-5)
    np.testing.assert_allclose(rotor.C, 2.0 * rotor.M + 1e-5 * rotor.K)
    np.testing.assert_array_equal(small_rotor().C, 0.0)


def test_unbalance_force():
    rotor = small_rotor()
    angle, omega, omega_dot = 0.3, 2000.0, 50.0
    f = np.asarray(rotor.unbalance_force(angle, omega, omega_dot))
    a = angle + 0.5
    assert f[4] == pytest.approx(1e-7 * (omega**2 * np.cos(a) + omega_dot * np.sin(a)))
    assert f[5] == pytest.approx(1e-7 * (omega**2 * np.sin(a) - omega_dot * np.cos(a)))
    assert np.count_nonzero(f) == 2
    # the force rotates with the rotor: |f| = U sqrt(omega^4 + omega_dot^2)
    assert np.hypot(f[4], f[5]) == pytest.approx(1e-7 * np.hypot(omega**2, omega_dot))
    d_angle = jax.grad(lambda t: rotor.unbalance_force(t, omega, 0.0)[5])(angle)
    assert d_angle == pytest.approx(1e-7 * omega**2 * np.cos(a))


def _point_mass_on_spinning_disk(m, r, phase, phi):
    """Position of a point mass ``m`` at radius ``r``, angle ``phi(t) + phase``, on a disk
    spinning about its fixed centre, and the force it exerts on the disk: by momentum
    balance minus its mass times its acceleration (differentiated with JAX)."""

    def position(t):
        a = phi(t) + phase
        return r * jnp.array([jnp.cos(a), jnp.sin(a)])

    def force_on_disk(t):
        return -m * jax.jacfwd(jax.jacfwd(position))(t)

    return force_on_disk


def test_unbalance_force_is_minus_mass_times_acceleration_of_the_unbalance_mass():
    m, r = 2e-3, 5e-5  # 2 g at 0.05 mm: U = 1e-7 kg m, as small_rotor's unbalance
    rotor = small_rotor(unbalances=[rj.Unbalance(node=1, mass_radius=m * r, phase=0.5)])

    def phi(t):  # phi' > 0 up to t = 0.138 s; phi'' changes sign at t = 0.0667 s
        return 0.3 + 2000.0 * t + 2e5 * t**2 - 1e6 * t**3

    force_on_disk = _point_mass_on_spinning_disk(m, r, 0.5, phi)
    for t in (0.0, 0.03, 0.09, 0.12):
        omega, omega_dot = jax.grad(phi)(t), jax.grad(jax.grad(phi))(t)
        expected = np.asarray(force_on_disk(t))
        f = np.asarray(rotor.unbalance_force(phi(t), omega, omega_dot))
        np.testing.assert_allclose(f[4:6], expected, rtol=1e-12, atol=1e-18)
        # the tangential part opposes the rotation while the rotor speeds up, and
        # drives it while the rotor slows down
        tangent = np.array([-np.sin(phi(t) + 0.5), np.cos(phi(t) + 0.5)])
        assert np.sign(f[4:6] @ tangent) == -np.sign(float(omega_dot))


def test_from_matrices_jeffcott():
    m, k = 2.0, 1e6
    jeffcott = rj.Rotor.from_matrices(M=m * np.eye(2), K=k * np.eye(2), dof_names=("x0", "y0"))
    assert isinstance(jeffcott, rj.LinearStructure)
    np.testing.assert_array_equal(jeffcott.G, 0.0)
    G = np.array([[0.0, 1.0], [-1.0, 0.0]])
    gyro = rj.Rotor.from_matrices(M=np.eye(2), K=np.eye(2), G=G)
    np.testing.assert_array_equal(gyro.K_acc, G)
    assert gyro.dof_names == ("q0", "q1")


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(disks=[rj.Disk(node=5, mass=0.1, Ip=1e-6, Id=1e-6)]), r"Rotor.disks\[0\].node"),
        (dict(point_masses=[rj.PointMass(node=9, mass=0.1)]), r"Rotor.point_masses\[0\].node"),
        (dict(unbalances=[rj.Unbalance(node=7, mass_radius=1e-6)]), r"Rotor.unbalances\[0\].node"),
        (dict(damping_beta=-1.0), "Rotor.damping_beta"),
    ],
)
def test_bodies_on_missing_nodes_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        small_rotor(**kwargs)


@pytest.mark.parametrize(
    "make, field",
    [
        (lambda: rj.Disk(node=1, mass=0.0, Ip=1e-6, Id=1e-6), "Disk.mass"),
        (lambda: rj.Disk(node=1, mass=-0.1, Ip=1e-6, Id=1e-6), "Disk.mass"),
        (lambda: rj.Disk(node=1, mass=0.1, Ip=-1e-6, Id=1e-6), "Disk.Ip"),
        (lambda: rj.Disk(node=1, mass=0.1, Ip=1e-6, Id=-1e-6), "Disk.Id"),
        (lambda: rj.Disk(node=-1, mass=0.1, Ip=1e-6, Id=1e-6), "Disk.node"),
        (lambda: rj.Disk(node=1.5, mass=0.1, Ip=1e-6, Id=1e-6), "Disk.node"),
        (lambda: rj.PointMass(node=1, mass=0.0), "PointMass.mass"),
        (lambda: rj.Unbalance(node=1, mass_radius=-1e-6), "Unbalance.mass_radius"),
        (lambda: rj.LinearBearing(node=-2, kxx=1.0), "LinearBearing.node"),
        (lambda: rj.LinearBearing(node=1, kxx=np.inf), "LinearBearing.kxx"),
    ],
)
def test_bad_bodies_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_jit_vmap_grad_over_disk_mass_and_diameter():
    def total_mass(disk_mass, diameter):
        shaft = rj.Shaft(nodes=jnp.linspace(0.0, 0.1, 5), outer_diameters=jnp.full(4, diameter),
                         material=STEEL)
        rotor = rj.Rotor(shaft=shaft, disks=[rj.Disk(node=2, mass=disk_mass, Ip=1e-6, Id=1e-6)])
        return jnp.trace(rotor.M[0::4, 0::4])  # sum of x masses of the lumped diagonal

    m_ref = total_mass(0.1, 0.01)
    assert jax.jit(total_mass)(0.1, 0.01) == pytest.approx(float(m_ref))
    batch = jax.vmap(total_mass, in_axes=(0, None))(jnp.array([0.1, 0.2]), 0.01)
    assert batch[1] - batch[0] == pytest.approx(0.1)
    assert jax.grad(total_mass)(0.1, 0.01) == pytest.approx(1.0)

    def mass_of_rotor(rotor):
        return rotor.mass

    rotor = small_rotor()
    grads = jax.grad(mass_of_rotor)(rotor)
    assert float(grads.disks[0].mass) == pytest.approx(1.0)
    assert float(grads.point_masses[0].mass) == pytest.approx(1.0)
