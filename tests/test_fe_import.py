"""Imported FE housings: file round trips, bad input, sparse vs dense Craig-Bampton."""

import numpy as np
import pytest
import scipy.io
import scipy.linalg
import scipy.sparse

import rotorjax as rj
from rotorjax.io import fe_import
from rotorjax.io.fe_import import (
    averaged_interface,
    fe_model,
    housing_from_fe,
    read_fe_model,
    write_fe_model,
)
from rotorjax.io.solid_housing import solid_housing_model
from rotorjax.reduction.housing import reduce_housing
from rotorjax.reduction.sparse_craig_bampton import sparse_craig_bampton

SHELLS = {"compressor": "bore_compressor", "turbine": "bore_turbine"}
PROBES = {"compressor": "probe_compressor", "turbine": "probe_turbine"}


@pytest.fixture(scope="module")
def model():
    return solid_housing_model()  # 1536 DOF


@pytest.fixture(scope="module")
def clamped(model):
    """Dense M, K of the model clamped at its turbine end, and the kept DOFs."""
    free = np.setdiff1d(np.arange(model.n_dof), model.dofs(model.node_sets["clamp"]).ravel())
    return model.M.toarray()[np.ix_(free, free)], model.K.toarray()[np.ix_(free, free)], free


def assert_same_model(a, b):
    for name in ("M", "K"):
        np.testing.assert_allclose(getattr(a, name).toarray(), getattr(b, name).toarray(),
                                   rtol=1e-14, atol=1e-14 * abs(getattr(a, name)).max())
    np.testing.assert_allclose(a.nodes, b.nodes, rtol=1e-14)
    np.testing.assert_array_equal(a.node_dofs, b.node_dofs)
    assert sorted(a.node_sets) == sorted(b.node_sets)
    for k in a.node_sets:
        np.testing.assert_array_equal(a.node_sets[k], b.node_sets[k])


@pytest.mark.parametrize("suffix", [".npz", ".mat", ".mtx"])
def test_round_trip(model, tmp_path, suffix):
    written = write_fe_model(model, tmp_path / f"housing{suffix}")
    assert all(p.exists() for p in written)
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporaries
    assert_same_model(model, read_fe_model(tmp_path / f"housing{suffix}"))


def test_separate_files_and_one_based_indices(model, tmp_path):
    scipy.io.mmwrite(tmp_path / "mass.mtx", scipy.sparse.coo_matrix(model.M))
    scipy.sparse.save_npz(tmp_path / "stiffness.npz", scipy.sparse.csr_matrix(model.K))
    np.save(tmp_path / "nodes.npy", model.nodes)
    np.savetxt(tmp_path / "dofs.csv", model.node_dofs + 1, delimiter=",", fmt="%d")
    loaded = read_fe_model(mass=tmp_path / "mass.mtx", stiffness=tmp_path / "stiffness.npz",
                           nodes=tmp_path / "nodes.npy", node_dofs=tmp_path / "dofs.csv",
                           node_sets=model.node_sets, index_base=1)
    assert_same_model(model, loaded)
    scipy.io.savemat(tmp_path / "k_only.mat", {"stiffness": scipy.sparse.csc_matrix(model.K)})
    again = read_fe_model(mass=model.M, stiffness=tmp_path / "k_only.mat", nodes=model.nodes)
    np.testing.assert_allclose(again.K.toarray(), model.K.toarray())


def test_bad_input_raises_clear_errors(model, clamped):
    M, K = model.M, model.K
    with pytest.raises(ValueError, match="K: not symmetric"):
        fe_model(M, K + scipy.sparse.csr_array(([1e-3 * abs(K).max()], ([0], [5])), shape=K.shape))
    M_c, K_c, _ = clamped
    lowest = scipy.linalg.eigh(K_c, M_c, eigvals_only=True, subset_by_index=[0, 0])[0]
    with pytest.raises(ValueError, match="K: is not positive semi-definite"):
        fe_model(M_c, K_c - 1.5 * lowest * M_c)  # positive diagonal, one negative root
    with pytest.raises(ValueError, match="M: is not positive definite"):
        fe_model(-M, K, model.nodes)
    with pytest.raises(ValueError, match="sizes differ"):
        fe_model(M, K[:-3, :-3], model.nodes)
    with pytest.raises(ValueError, match="node_dofs"):
        fe_model(M, K, model.nodes, model.node_dofs + 5)
    with pytest.raises(ValueError, match="node set"):
        fe_model(M, K, model.nodes, node_sets={"bore": [10_000]})
    with pytest.raises(ValueError, match="interface: DOF indices out of range"):
        sparse_craig_bampton(M_c, K_c, [0, 1, K_c.shape[0]], 1e4)
    with pytest.raises(ValueError, match="no node set"):
        housing_from_fe(model, shells={"compressor": "bore", "turbine": "bore_turbine"})
    with pytest.raises(ValueError, match="interface held"):  # not clamped: rigid-body motion
        housing_from_fe(model, shells=SHELLS)


def test_nothing_half_written(model, tmp_path, monkeypatch):
    bad = fe_import.FEModel.__new__(fe_import.FEModel)  # bypass validation to try writing it
    object.__setattr__(bad, "M", model.M)
    object.__setattr__(bad, "K", model.K[:-3, :-3])
    object.__setattr__(bad, "nodes", model.nodes)
    object.__setattr__(bad, "node_dofs", model.node_dofs)
    object.__setattr__(bad, "node_sets", {})
    with pytest.raises(ValueError, match="sizes differ"):
        write_fe_model(bad, tmp_path / "bad.npz")
    calls = []
    real = scipy.io.mmwrite

    def failing(*args, **kwargs):
        calls.append(1)
        if len(calls) == 3:
            raise OSError("disk full")
        return real(*args, **kwargs)

    monkeypatch.setattr(scipy.io, "mmwrite", failing)
    with pytest.raises(OSError, match="disk full"):
        write_fe_model(model, tmp_path / "partial.mtx")
    assert list(tmp_path.iterdir()) == []


def test_sparse_craig_bampton_equals_the_dense_reduction(clamped):
    M, K, free = clamped
    interface = list(range(6)) + [600, 601, 602]
    sparse = sparse_craig_bampton(scipy.sparse.csr_array(M), scipy.sparse.csr_array(K),
                                  interface, cutoff_hz=12_000.0)
    n_modes = sparse.n_modes
    dense = rj.craig_bampton(rj.LinearStructure.from_matrices(M, K), interface, n_modes)
    np.testing.assert_allclose(sparse.fixed_interface_frequencies_hz,
                               dense.fixed_interface_frequencies_hz, rtol=1e-8)
    n_i = len(interface)
    np.testing.assert_allclose(sparse.T[:, :n_i], dense.T[:, :n_i], rtol=1e-7,
                               atol=1e-9 * float(np.abs(dense.T[:, :n_i]).max()))
    assert sparse.interface_dofs == tuple(interface)
    # modal columns: compare the basis-independent projector (repeated roots of the tube)
    phi_s, phi_d = np.asarray(sparse.T[:, n_i:]), np.asarray(dense.T[:, n_i:])
    np.testing.assert_allclose(phi_s @ phi_s.T, phi_d @ phi_d.T, atol=1e-8 * np.abs(phi_d).max() ** 2)
    for name in ("M", "K"):
        a, b = np.asarray(getattr(sparse, name)), np.asarray(getattr(dense, name))
        np.testing.assert_allclose(a[:n_i, :n_i], b[:n_i, :n_i], rtol=1e-7)
    np.testing.assert_allclose(
        scipy.linalg.eigvalsh(np.asarray(sparse.K), np.asarray(sparse.M)),
        scipy.linalg.eigvalsh(np.asarray(dense.K), np.asarray(dense.M)), rtol=1e-8)


def test_imported_housing_keeps_the_full_frequencies_and_is_exact_at_the_bores(model, clamped):
    M, K, free = clamped
    f_max = 12_000.0
    housing = housing_from_fe(model, shells=SHELLS, probes=PROBES, clamped=("clamp",),
                              cutoff_hz=3.0 * f_max)
    f_full = np.sqrt(scipy.linalg.eigvalsh(K, M, subset_by_index=[0, 19])) / (2 * np.pi)
    f_red = np.sqrt(scipy.linalg.eigvalsh(np.asarray(housing.K), np.asarray(housing.M))) / (2 * np.pi)
    below = f_full[f_full < f_max]
    assert len(below) >= 6
    np.testing.assert_allclose(f_red[: len(below)], below, rtol=5e-3)
    # RBE3-style shells: reduced static compliance = W K^-1 W^T of the full model
    rows = scipy.sparse.vstack([averaged_interface(model, model.node_sets[s], "xy")
                                for s in SHELLS.values()]).toarray()[:, free]
    full = rows @ np.linalg.solve(K, rows.T)
    reduced = np.linalg.inv(np.asarray(housing.K))[:4, :4]
    np.testing.assert_allclose(reduced, full, rtol=1e-7, atol=1e-9 * np.abs(full).max())
    # the Housing is then reduced like any other, with the shells as interface
    again = reduce_housing(housing, cutoff_hz=3.0 * f_max)
    f_again = np.asarray(again.modes().frequencies_hz)
    np.testing.assert_allclose(f_again[: len(below)], below, rtol=5e-3)
    labels = rj.label_housing_modes(housing, rj.modal_analysis(housing, n_modes=4))
    assert labels.kind[:2] == ("bending", "bending") and labels.moving_most[0] == "compressor"


def test_elastic_mounts_become_design_parameters(model):
    foot = int(np.argmin(np.linalg.norm(model.nodes - [0.0, -0.03, 0.0], axis=1)))  # bottom
    housing = housing_from_fe(model, shells=SHELLS, probes=PROBES, clamped=("clamp",),
                              mounts={"foot": (foot, 2e7)}, cutoff_hz=30_000.0)
    assert len(housing.mount_dofs) == 3
    np.testing.assert_allclose(housing.mount_stiffness, 2e7)
    stiff = np.sqrt(scipy.linalg.eigvalsh(np.asarray(housing.K), np.asarray(housing.M)))[0]
    free = np.sqrt(scipy.linalg.eigvalsh(np.asarray(housing.K_structure), np.asarray(housing.M)))[0]
    assert stiff > free
