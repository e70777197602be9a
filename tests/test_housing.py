"""Housing pytree: validation, modal damping, mounts, Craig-Bampton reduction."""


import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg
from shared_models import N_EL, dof, make_housing, tube_matrices

import rotorjax as rj
from rotorjax.model.housing import Housing
from rotorjax.reduction.housing import reduce_housing


@pytest.fixture(scope="module")
def housing():
    return make_housing()


def test_bad_input_is_rejected():
    M, K, names = tube_matrices()
    with pytest.raises(ValueError, match="symmetric"):
        make_housing(K=K + np.triu(np.ones_like(K), 1) * 1e3 * np.abs(K).max())
    with pytest.raises(ValueError, match="out of range"):
        make_housing(shell_dofs=((0, 1), (2, 10_000)))
    with pytest.raises(ValueError, match="shell_dofs"):
        make_housing(shell_dofs=((0, 1),))
    with pytest.raises(ValueError, match="probe_dofs"):
        make_housing(probe_dofs=((0, 1),))
    with pytest.raises(ValueError, match="dof_names"):
        make_housing(dof_names=names[:-1])
    with pytest.raises(ValueError, match="mount_stiffness"):
        make_housing(mount_dofs=(0, 1), mount_stiffness=(1e6,))
    with pytest.raises(ValueError, match="damping_ratio"):
        make_housing(damping_ratio=-0.1)


def test_modal_damping_gives_the_damping_ratio_to_every_mode(housing):
    modal = rj.modal_analysis(housing, n_modes=20)
    np.testing.assert_allclose(modal.damping_ratio, 0.02, rtol=1e-6)
    lam, phi = scipy.linalg.eigh(np.asarray(housing.K), np.asarray(housing.M))
    np.testing.assert_allclose(modal.frequencies_hz,
                               np.sqrt(lam[:20] * (1 - 0.02**2)) / (2 * np.pi), rtol=1e-8)
    C = np.asarray(housing.C)
    modal_C = phi.T @ C @ phi
    np.testing.assert_allclose(np.diag(modal_C), 2 * 0.02 * np.sqrt(lam), rtol=1e-6)
    off = modal_C - np.diag(np.diag(modal_C))
    assert np.abs(off).max() < 1e-9 * np.abs(modal_C).max()


def test_mount_springs_add_to_the_stiffness():
    housing = make_housing(mount_dofs=(dof(N_EL, 0), dof(N_EL, 1)), mount_stiffness=(2e6, 3e6))
    extra = np.asarray(housing.K - housing.K_structure)
    assert extra[dof(N_EL, 0), dof(N_EL, 0)] == 2e6 and extra[dof(N_EL, 1), dof(N_EL, 1)] == 3e6
    assert np.count_nonzero(extra) == 2
    grad = jax.grad(lambda k: jnp.sum(
        jnp.linalg.eigvalsh(Housing(housing.M, housing.K_structure, dof_names=housing.dof_names,
                                    shell_dofs=housing.shell_dofs, mount_dofs=housing.mount_dofs,
                                    mount_stiffness=k).K)))(jnp.array([2e6, 3e6]))
    np.testing.assert_allclose(grad, 1.0, rtol=1e-9)  # trace of K grows one for one


def test_reduction_keeps_the_frequencies_below_the_cutoff(housing):
    reduced = reduce_housing(housing, cutoff_hz=5000.0)
    f_full = np.sqrt(scipy.linalg.eigvalsh(np.asarray(housing.K), np.asarray(housing.M))) / (2 * np.pi)
    f_red = np.asarray(reduced.modes().frequencies_hz)
    below = f_full[f_full < 5000.0]
    well_below = f_full[f_full < 5000.0 / 3.0]  # the paper's ratio: cutoff = 3 x excitation
    assert reduced.n_dof == 4 + reduced.model.n_modes
    np.testing.assert_allclose(f_red[: len(below)], below, rtol=2e-2)
    np.testing.assert_allclose(f_red[: len(well_below)], well_below, rtol=5e-3)
    np.testing.assert_allclose(np.asarray(reduced.modes().damping_ratio), 0.02)


def test_interface_maps_and_exact_static_shell_compliance(housing):
    reduced = reduce_housing(housing, cutoff_hz=3000.0)
    shell = np.asarray(reduced.shell_map).reshape(4, -1)
    np.testing.assert_allclose(shell[:, :4], np.eye(4))
    np.testing.assert_allclose(shell[:, 4:], 0.0)
    np.testing.assert_allclose(np.asarray(reduced.force_map).reshape(-1, 4), shell.T)
    T = np.asarray(reduced.model.T)
    np.testing.assert_allclose(np.asarray(reduced.probe_map)[0], T[list(housing.probe_dofs[0])])
    # Craig-Bampton is statically exact at the interface: shell compliance from the
    # modal form (all reduced modes) equals the full model's flexibility there.
    modes = reduced.modes()
    gain = np.asarray(modes.shell_gain).reshape(4, -1)
    compliance = (gain / np.asarray(modes.omega) ** 2) @ gain.T
    shells = list(housing.shell_dof_vector)
    full = np.linalg.inv(np.asarray(housing.K))[np.ix_(shells, shells)]
    np.testing.assert_allclose(compliance, full, rtol=1e-8, atol=1e-12 * np.abs(full).max())


def test_reduction_under_jit_grad_and_vmap(housing):
    n_modes = reduce_housing(housing, cutoff_hz=3000.0).model.n_modes

    def lowest_shell_gain(scale):
        scaled = Housing(housing.M * scale, housing.K_structure, dof_names=housing.dof_names,
                         shell_dofs=housing.shell_dofs)
        modes = reduce_housing(scaled, n_modes=n_modes).modes()
        return modes.omega[0], modes.shell_gain[1, 0, 0] ** 2

    omega, gain = jax.jit(lowest_shell_gain)(1.0)
    # Scaling the mass by s scales omega by s^-1/2 and mass-normalised shapes^2 by 1/s.
    d_omega, d_gain = jax.jacfwd(lowest_shell_gain)(1.0)
    assert float(d_omega) == pytest.approx(-0.5 * float(omega), rel=1e-6)
    assert float(d_gain) == pytest.approx(-float(gain), rel=1e-6)
    batch_omega, batch_gain = jax.vmap(lowest_shell_gain)(jnp.array([1.0, 4.0]))
    assert float(batch_omega[1]) == pytest.approx(0.5 * float(batch_omega[0]), rel=1e-9)
    assert float(batch_gain[1]) == pytest.approx(0.25 * float(batch_gain[0]), rel=1e-9)
    with pytest.raises(ValueError, match="n_modes"):
        jax.jit(lambda h: reduce_housing(h).M)(housing)
