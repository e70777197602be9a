"""Beam-frame element: cantilever frequencies against the closed forms, transforms."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

import rotorjax  # noqa: F401  (enables float64)
from rotorjax.model.beam_frame import (
    BeamFrame,
    circular_tube,
    element_matrices,
    frame_mass,
    frame_matrices,
    rectangular_tube,
    solid_rectangle,
)

E, G, RHO, LENGTH, N_EL = 210e9, 80e9, 7800.0, 0.8, 24
# Cantilever roots beta_n L of 1 + cos cosh = 0 (Blevins, Formulas for Natural
# Frequency and Mode Shape, 1979, Table 8-1).
BETA_L = (1.87510407, 4.69409113, 7.85475744)


def cantilever(section, direction, orientation):
    direction = np.asarray(direction, float) / np.linalg.norm(direction)
    s = np.linspace(0.0, LENGTH, N_EL + 1)
    nodes = jnp.asarray(0.1 + s[:, None] * direction[None, :])
    sec = jax.tree.map(lambda a: jnp.full(N_EL, a), section)
    frame = BeamFrame(
        nodes=nodes,
        orientation=jnp.tile(jnp.asarray(orientation, float), (N_EL, 1)),
        section=sec,
        youngs=jnp.full(N_EL, E),
        shear=jnp.full(N_EL, G),
        density=jnp.full(N_EL, RHO),
        point_mass=jnp.zeros(0),
        point_inertia=jnp.zeros((0, 3)),
        elements=tuple((i, i + 1) for i in range(N_EL)),
    )
    M, K = frame_matrices(frame)
    free = np.arange(6, frame.n_dof)  # node 0 clamped
    return frame, np.asarray(M)[np.ix_(free, free)], np.asarray(K)[np.ix_(free, free)]


def frequencies_and_modes(M, K):
    lam, phi = scipy.linalg.eigh(K, M)
    return np.sqrt(lam) / (2 * np.pi), phi


def closed_forms(section):
    A, I2, I3, J = (float(x) for x in (section.area, section.inertia_2, section.inertia_3, section.torsion))
    bending = {
        name: [b**2 / (2 * np.pi * LENGTH**2) * np.sqrt(E * I / (RHO * A)) for b in BETA_L]
        for name, I in (("plane_2", I2), ("plane_3", I3))
    }
    quarter = [(2 * n - 1) * np.pi / (2 * LENGTH) / (2 * np.pi) for n in (1, 2)]
    return {
        **bending,
        "axial": [q * np.sqrt(E / RHO) for q in quarter],
        "torsion": [q * np.sqrt(G * J / (RHO * (I2 + I3))) for q in quarter],
    }


def modal_direction(phi_col, rotation):
    """Share of the mode's nodal motion in each local direction (u, v, w, theta1)."""
    shape = phi_col.reshape(-1, 6)
    trans = shape[:, :3] @ rotation.T
    rot = shape[:, 3:] @ rotation.T
    return np.array(
        [np.sum(trans[:, 0] ** 2), np.sum(trans[:, 1] ** 2), np.sum(trans[:, 2] ** 2), np.sum(rot[:, 0] ** 2)]
    )


@pytest.mark.parametrize(
    "direction, orientation",
    [((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)), ((1.0, 2.0, -0.5), (0.3, -0.2, 1.0))],
)
def test_cantilever_frequencies_match_closed_forms(direction, orientation):
    section = rectangular_tube(0.04, 0.025, 0.003)
    frame, M, K = cantilever(section, direction, orientation)
    freqs, phi = frequencies_and_modes(M, K)
    d = np.asarray(direction) / np.linalg.norm(direction)
    e2 = np.asarray(orientation) - np.dot(orientation, d) * d
    e2 /= np.linalg.norm(e2)
    rotation = np.stack([d, e2, np.cross(d, e2)])
    kind_index = {"axial": 0, "plane_2": 1, "plane_3": 2, "torsion": 3}
    for kind, expected in closed_forms(section).items():
        for f_expected in expected:
            k = int(np.argmin(np.abs(freqs - f_expected)))
            assert freqs[k] == pytest.approx(f_expected, rel=2e-3), kind
            share = modal_direction(phi[:, k], rotation)
            assert np.argmax(share / share.sum()) == kind_index[kind], kind
    assert float(frame_mass(frame)) == pytest.approx(RHO * float(section.area) * LENGTH)


def test_element_matrices_symmetric_with_rigid_body_null_space():
    K, M = element_matrices(
        jnp.array([0.0, 0.1, 0.2]),
        jnp.array([0.3, -0.1, 0.5]),
        jnp.array([0.0, 0.0, 1.0]),
        circular_tube(0.03, 0.004),
        210e9,
        80e9,
        7800.0,
    )
    K, M = np.asarray(K), np.asarray(M)
    np.testing.assert_allclose(K, K.T, atol=1e-6 * np.abs(K).max())
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.linalg.eigvalsh(M).min() > 0
    eig = np.linalg.eigvalsh(K)
    # Six rigid-body motions, then strictly positive stiffness.
    assert np.all(np.abs(eig[:6]) < 1e-8 * eig[-1]) and eig[6] > 1e-6 * eig[-1]
    xi, xj = np.array([0.0, 0.1, 0.2]), np.array([0.3, -0.1, 0.5])
    omega = np.array([0.2, -0.7, 0.4])
    rigid = np.concatenate([np.cross(omega, xi), omega, np.cross(omega, xj), omega])
    np.testing.assert_allclose(K @ rigid, 0.0, atol=1e-8 * np.abs(K).max())
    # Mass of a rigid translation equals rho A L.
    unit = np.tile([1.0, 0, 0, 0, 0, 0], 2)
    area = float(circular_tube(0.03, 0.004).area)
    assert unit @ M @ unit == pytest.approx(7800.0 * area * np.linalg.norm(xj - xi))


def test_section_constants():
    tube = circular_tube(0.05, 0.025)  # solid disc
    assert float(tube.area) == pytest.approx(np.pi * 0.05**2 / 4)
    assert float(tube.torsion) == pytest.approx(np.pi * 0.05**4 / 32)
    square = solid_rectangle(0.02, 0.02)
    # Roark: J = 0.1406 a^4 for a square of side a.
    assert float(square.torsion) == pytest.approx(0.1406 * 0.02**4, rel=2e-3)
    thin = rectangular_tube(0.1, 0.05, 0.001)
    assert float(thin.torsion) == pytest.approx(4 * (0.099 * 0.049) ** 2 * 0.001 / (2 * (0.099 + 0.049)))


def test_frequency_is_differentiable_and_vmappable_in_section_size():
    def lowest(wall):
        section = rectangular_tube(0.04, 0.025, wall)
        s = jnp.linspace(0.0, LENGTH, 9)
        nodes = jnp.stack([jnp.zeros(9), jnp.zeros(9), s], axis=1)
        frame = BeamFrame(
            nodes=nodes,
            orientation=jnp.tile(jnp.array([0.0, 1.0, 0.0]), (8, 1)),
            section=jax.tree.map(lambda a: jnp.full(8, a), section),
            youngs=jnp.full(8, E),
            shear=jnp.full(8, G),
            density=jnp.full(8, RHO),
            point_mass=jnp.array([0.5]),
            point_inertia=jnp.zeros((1, 3)),
            elements=tuple((i, i + 1) for i in range(8)),
            mass_nodes=(8,),
        )
        M, K = frame_matrices(frame)
        M, K = M[6:, 6:], K[6:, 6:]
        L = jnp.linalg.cholesky(M)
        Linv = jnp.linalg.inv(L)
        lam = jnp.linalg.eigvalsh(Linv @ K @ Linv.T)
        return jnp.sqrt(lam[0]) / (2 * jnp.pi)

    wall = 0.003
    grad = jax.grad(lowest)(wall)
    h = 1e-6
    fd = (lowest(wall + h) - lowest(wall - h)) / (2 * h)
    assert float(grad) == pytest.approx(float(fd), rel=1e-5)
    batch = jax.vmap(lowest)(jnp.array([0.002, 0.003, 0.004]))
    np.testing.assert_allclose(batch[1], lowest(wall), rtol=1e-9)
    assert jnp.all(jnp.diff(batch) != 0)
    jitted = jax.jit(lowest)(wall)
    assert float(jitted) == pytest.approx(float(lowest(wall)), rel=1e-9)


def test_bad_connectivity_is_rejected():
    with pytest.raises(ValueError, match="elements"):
        BeamFrame(
            nodes=jnp.zeros((2, 3)),
            orientation=jnp.zeros((1, 3)),
            section=jax.tree.map(lambda a: jnp.full(1, a), circular_tube(0.01, 0.001)),
            youngs=jnp.ones(1),
            shear=jnp.ones(1),
            density=jnp.ones(1),
            point_mass=jnp.zeros(0),
            point_inertia=jnp.zeros((0, 3)),
            elements=((0, 2),),
        )
