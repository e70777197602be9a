"""Mass and stiffness matrices of a housing from any FE program, and back to a Housing.

Formats (read and written, DOF and node indices 0-based unless ``index_base`` says
otherwise):

- **NumPy** ``.npz``: one file with ``M_row, M_col, M_val``, ``K_row, K_col, K_val``
  (coordinate lists), ``shape`` (n, n), and optionally ``nodes`` (n_nodes, 3),
  ``node_dofs`` (n_nodes, 3), ``set_<name>`` (node lists), ``index_base``;
- **MATLAB** ``.mat``: the variables ``M``, ``K`` (sparse), and optionally ``nodes``,
  ``node_dofs``, ``set_<name>``, ``index_base`` (1 for MATLAB-style indices);
- **Matrix Market** ``.mtx``: one matrix per file, so a model ``stem.mtx`` is the
  set of files ``stem_M.mtx``, ``stem_K.mtx`` and, optionally, ``stem_nodes.mtx``,
  ``stem_node_dofs.mtx``, ``stem_set_<name>.mtx`` (dense array files).

Each matrix may also come from its own file (``mass=``, ``stiffness=``: ``.mtx``,
``.mat`` with one sparse variable, or a ``scipy.sparse.save_npz`` file) or from memory.
``node_dofs[k]`` are the global DOF indices of node ``k``'s translations ``(u_x, u_y,
u_z)``; the default is the usual solid-element layout ``3 k + (0, 1, 2)``.

Validation (a ``ValueError`` naming the field, before anything is returned or
written): square matrices of one size, finite, symmetric to ``SYMMETRY_RTOL``, ``M``
positive definite and ``K`` positive semi-definite (inertia of a sparse LDL^T-type
factorisation, see :func:`require_positive_definite`), node and DOF indices in range.
Writing is atomic: every file goes to a temporary name in the target folder first and
is renamed only when all were written, so a failure leaves no partial model behind.

A bearing-shell interface may be the *average motion of the bore-surface nodes*
(RBE3-style, NASTRAN's interpolation element with the reference point at the nodes'
centroid): the shell's ``(x, y)`` is ``sum w_k u_k / sum w_k`` over the bore nodes,
equal weights by default. It enters the sparse Craig-Bampton reduction as a
constraint row (:mod:`rotorjax.reduction.sparse_craig_bampton`): the structure is not
stiffened, and a shell force spreads over the bore nodes with the same weights.
"""

import dataclasses
import os
import tempfile
import zipfile
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import scipy.io
import scipy.sparse
import scipy.sparse.linalg

from rotorjax.model.housing import BEARINGS, DEFAULT_DAMPING_RATIO, Housing, HousingGeometry
from rotorjax.reduction.housing import DEFAULT_CUTOFF_HZ
from rotorjax.reduction.sparse_craig_bampton import (
    DEFAULT_MAX_MODES,
    require_positive_definite,
    sparse_craig_bampton,
)

SYMMETRY_RTOL = 1e-8
PSD_SHIFT = 1e-8  # K + shift * (tr K / tr M) M must be positive definite (K semi-definite)


@dataclasses.dataclass(frozen=True)
class FEModel:
    """A linear FE model: sparse ``M``, ``K`` (n x n), node coordinates and node sets.

    ``nodes`` (n_nodes, 3) [m], ``node_dofs`` (n_nodes, 3) translational DOF indices
    (-1: none), ``node_sets`` name -> node indices (bore surfaces, clamp faces, ...).
    """

    M: scipy.sparse.csr_array
    K: scipy.sparse.csr_array
    nodes: np.ndarray
    node_dofs: np.ndarray
    node_sets: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        validate_fe_model(self)

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    def dofs(self, nodes, directions="xyz"):
        """DOF indices ``(len(nodes), len(directions))`` of ``nodes``."""
        columns = ["xyz".index(d) for d in directions]
        index = self.node_dofs[np.asarray(nodes, dtype=int)][:, columns]
        if np.any(index < 0):
            raise ValueError(f"nodes {list(np.ravel(nodes))} lack some of the DOFs {directions}")
        return index


def _as_csr(name, matrix):
    try:
        return scipy.sparse.csr_array(matrix, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: not a matrix ({error})") from None


def validate_fe_model(model: FEModel) -> None:
    """All checks of the module docstring; raises ``ValueError`` naming the field."""
    M, K = model.M, model.K
    for name, A in (("M", M), ("K", K)):
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise ValueError(f"{name}: must be square, got shape {A.shape}")
        if not np.all(np.isfinite(A.data)):
            raise ValueError(f"{name}: has non-finite entries")
        largest = np.abs(A.data).max(initial=0.0)
        if largest == 0.0:
            raise ValueError(f"{name}: is zero")
        asymmetry = np.abs((A - A.T).data).max(initial=0.0)
        if asymmetry > SYMMETRY_RTOL * largest:
            raise ValueError(f"{name}: not symmetric (max |A - A^T| / max |A| = "
                             f"{asymmetry / largest:.2e})")
    if M.shape != K.shape:
        raise ValueError(f"M and K: sizes differ, {M.shape} vs {K.shape}")
    n = M.shape[0]
    if model.nodes.ndim != 2 or model.nodes.shape[1] != 3:
        raise ValueError(f"nodes: must be (n_nodes, 3), got {model.nodes.shape}")
    if model.node_dofs.shape != model.nodes.shape:
        raise ValueError(f"node_dofs: shape {model.node_dofs.shape} differs from nodes "
                         f"{model.nodes.shape}")
    if np.any(model.node_dofs >= n) or np.any(model.node_dofs < -1):
        raise ValueError(f"node_dofs: DOF indices out of range 0..{n - 1}")
    for set_name, members in model.node_sets.items():
        members = np.asarray(members)
        if members.size == 0 or np.any(members < 0) or np.any(members >= len(model.nodes)):
            raise ValueError(f"node set {set_name!r}: empty or node indices out of range")
    require_positive_definite("M", M)
    shift = PSD_SHIFT * K.diagonal().sum() / M.diagonal().sum()
    require_positive_definite("K", K + shift * M, semi=True)


def fe_model(M, K, nodes=None, node_dofs=None, node_sets=None) -> FEModel:
    """Build (and validate) an :class:`FEModel` from arrays or sparse matrices.

    Without ``nodes`` every three DOFs form one node at the origin (``node_dofs`` then
    defaults to ``3 k + (0, 1, 2)``).
    """
    M, K = _as_csr("M", M), _as_csr("K", K)
    if nodes is None:
        nodes = np.zeros((M.shape[0] // 3, 3))
    nodes = np.asarray(nodes, dtype=float)
    if node_dofs is None:
        node_dofs = 3 * np.arange(len(nodes))[:, None] + np.arange(3)
    sets = {str(k): np.asarray(v, dtype=int).ravel() for k, v in (node_sets or {}).items()}
    return FEModel(M, K, nodes, np.asarray(node_dofs, dtype=int), sets)


# --- reading --------------------------------------------------------------------------


def _mtx_parts(path):
    path = Path(path)
    stem = path.with_suffix("")
    return {"M": Path(f"{stem}_M.mtx"), "K": Path(f"{stem}_K.mtx"),
            "nodes": Path(f"{stem}_nodes.mtx"), "node_dofs": Path(f"{stem}_node_dofs.mtx")}, stem


def _read_matrix(source, name):
    """A sparse matrix from memory or a ``.mtx`` / ``.mat`` / ``save_npz`` file."""
    if not isinstance(source, str | os.PathLike):
        return _as_csr(name, source)
    path = Path(source)
    if not path.exists():
        raise ValueError(f"{name}: no file {path}")
    if path.suffix == ".mtx":
        return _as_csr(name, scipy.io.mmread(path))
    if path.suffix == ".npz":
        return _as_csr(name, scipy.sparse.load_npz(path))
    if path.suffix == ".mat":
        variables = {k: v for k, v in scipy.io.loadmat(path).items() if not k.startswith("__")}
        matrices = [v for v in variables.values() if scipy.sparse.issparse(v)]
        if len(matrices) != 1:
            raise ValueError(f"{name}: {path} must hold exactly one sparse matrix")
        return _as_csr(name, matrices[0])
    raise ValueError(f"{name}: unknown matrix format {path.suffix!r} (.mtx, .mat, .npz)")


def _read_container(path):
    """``(M, K, nodes, node_dofs, sets, index_base)`` of a ``.npz``, ``.mat`` or ``.mtx`` model."""
    path = Path(path)
    if path.suffix == ".npz":
        if not path.exists():
            raise ValueError(f"path: no file {path}")
        try:
            with open(path, "rb") as stream:
                if stream.read(4) != b"PK\x03\x04":  # .npz files are zip archives
                    raise ValueError(f"path: {path} is not an .npz archive (a .npz file is a "
                                     "zip of .npy arrays, e.g. from numpy.savez)")
            with np.load(path, allow_pickle=False) as f:
                data = {k: f[k] for k in f.files}
        except (EOFError, zipfile.BadZipFile, OSError) as error:
            raise ValueError(f"path: {path} is a damaged or truncated .npz archive "
                             f"({type(error).__name__}: {error})") from None
        missing = [k for k in ("M_row", "K_row", "shape") if k not in data]
        if missing:
            raise ValueError(f"path: {path} lacks {missing} (layout in rotorjax.io.fe_import)")
        shape = tuple(int(s) for s in data["shape"])
        M, K = (scipy.sparse.coo_array((data[f"{m}_val"], (data[f"{m}_row"], data[f"{m}_col"])),
                                       shape=shape) for m in ("M", "K"))
    elif path.suffix == ".mat":
        if not path.exists():
            raise ValueError(f"path: no file {path}")
        data = {k: v for k, v in scipy.io.loadmat(path).items() if not k.startswith("__")}
        if "M" not in data or "K" not in data:
            raise ValueError(f"path: {path} needs the variables M and K")
        M, K = data["M"], data["K"]
    elif path.suffix == ".mtx":
        parts, stem = _mtx_parts(path)
        M, K = (_read_matrix(parts[m], m) for m in ("M", "K"))
        data = {k: scipy.io.mmread(parts[k]) for k in ("nodes", "node_dofs") if parts[k].exists()}
        for file in stem.parent.glob(f"{stem.name}_set_*.mtx"):
            data["set_" + file.stem[len(stem.name) + 5:]] = scipy.io.mmread(file)
    else:
        raise ValueError(f"path: unknown model format {path.suffix!r} (.npz, .mat, .mtx)")
    sets = {k[4:]: np.asarray(v).ravel() for k, v in data.items() if k.startswith("set_")}
    index_base = int(np.asarray(data.get("index_base", 0)).ravel()[0])
    return M, K, data.get("nodes"), data.get("node_dofs"), sets, index_base


def _read_array(source):
    if isinstance(source, str | os.PathLike):
        path = Path(source)
        if path.suffix == ".mtx":
            return np.asarray(scipy.io.mmread(path))
        if path.suffix == ".npy":
            return np.load(path)
        return np.loadtxt(path, delimiter="," if path.suffix == ".csv" else None)
    return np.asarray(source)


def read_fe_model(path=None, *, mass=None, stiffness=None, nodes=None, node_dofs=None,
                  node_sets=None, index_base=None) -> FEModel:
    """Read an FE model; see the module docstring for the formats.

    ``path``: a ``.npz`` / ``.mat`` container or a ``.mtx`` stem; or ``mass`` and
    ``stiffness`` (files or matrices). ``nodes``, ``node_dofs`` (arrays or ``.mtx``,
    ``.npy``, ``.csv``, ``.txt`` files) and ``node_sets`` (name -> node list) add to or
    replace what the container holds. ``index_base`` (default: the container's, else 0)
    is subtracted from node_dofs and node sets read here.
    """
    file_nodes = file_dofs = None
    sets, base = {}, 0
    if path is not None:
        M, K, file_nodes, file_dofs, sets, base = _read_container(path)
    elif mass is None or stiffness is None:
        raise ValueError("read_fe_model: give path, or both mass and stiffness")
    else:
        M, K = _read_matrix(mass, "mass"), _read_matrix(stiffness, "stiffness")
    base = base if index_base is None else int(index_base)
    nodes = file_nodes if nodes is None else _read_array(nodes)
    node_dofs = file_dofs if node_dofs is None else _read_array(node_dofs)
    if node_dofs is not None:
        node_dofs = np.rint(np.asarray(node_dofs)).astype(int) - base
    sets = {k: np.rint(np.asarray(v)).astype(int).ravel() - base for k, v in sets.items()}
    sets.update({k: np.asarray(v, dtype=int).ravel() for k, v in (node_sets or {}).items()})
    return fe_model(M, K, nodes, node_dofs, sets)


# --- writing --------------------------------------------------------------------------


def _coo(A):
    A = scipy.sparse.coo_array(A)
    return A.row.astype(np.int64), A.col.astype(np.int64), A.data


def _write_npz(file, model):
    arrays = {"shape": np.asarray(model.M.shape), "nodes": model.nodes,
              "node_dofs": model.node_dofs, "index_base": np.asarray(0)}
    for name in ("M", "K"):
        arrays[f"{name}_row"], arrays[f"{name}_col"], arrays[f"{name}_val"] = _coo(
            getattr(model, name))
    arrays.update({f"set_{k}": v for k, v in model.node_sets.items()})
    np.savez_compressed(file, **arrays)


def _write_mat(file, model):
    variables = {"M": scipy.sparse.csc_matrix(model.M), "K": scipy.sparse.csc_matrix(model.K),
                 "nodes": model.nodes, "node_dofs": model.node_dofs.astype(float),
                 "index_base": 0.0}
    variables.update({f"set_{k}": v.astype(float) for k, v in model.node_sets.items()})
    scipy.io.savemat(file, variables, do_compression=True)


def write_fe_model(model: FEModel, path) -> list[Path]:
    """Write ``model`` to ``path`` (``.npz``, ``.mat`` or a ``.mtx`` stem), atomically.

    The model is validated first; all files are written to temporary names in the
    target folder and renamed only after every one was written (on failure the
    temporaries are removed and no target file is touched). Returns the paths written.
    """
    validate_fe_model(model)
    path = Path(path)
    for name in model.node_sets:
        if not name.isidentifier():
            raise ValueError(f"node set {name!r}: names must be identifiers (letters, digits, _)")
    if path.suffix == ".npz":
        jobs = [(path, lambda f: _write_npz(f, model))]
    elif path.suffix == ".mat":
        jobs = [(path, lambda f: _write_mat(f, model))]
    elif path.suffix == ".mtx":
        parts, stem = _mtx_parts(path)
        items = {"M": scipy.sparse.coo_matrix(model.M), "K": scipy.sparse.coo_matrix(model.K),
                 "nodes": model.nodes, "node_dofs": model.node_dofs}
        items.update({f"set_{k}": v[:, None] for k, v in model.node_sets.items()})
        jobs = [(parts.get(k, Path(f"{stem}_{k}.mtx")),
                 lambda f, v=v: scipy.io.mmwrite(f, v, symmetry="general"))
                for k, v in items.items()]
    else:
        raise ValueError(f"path: unknown model format {path.suffix!r} (.npz, .mat, .mtx)")
    path.parent.mkdir(parents=True, exist_ok=True)
    written = []
    try:
        for target, write in jobs:
            handle, temp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                            suffix=target.suffix)
            os.close(handle)
            written.append((Path(temp), target))
            write(temp)
    except BaseException:
        for temp, _ in written:
            temp.unlink(missing_ok=True)
        raise
    for temp, target in written:
        os.replace(temp, target)
    return [target for _, target in written]


# --- to a Housing ---------------------------------------------------------------------


def _node_list(model, spec, what):
    if isinstance(spec, str):
        if spec not in model.node_sets:
            raise ValueError(f"{what}: no node set {spec!r}; sets: {sorted(model.node_sets)}")
        return np.asarray(model.node_sets[spec], dtype=int)
    nodes = np.atleast_1d(np.asarray(spec, dtype=int))
    if nodes.size == 0 or np.any(nodes < 0) or np.any(nodes >= len(model.nodes)):
        raise ValueError(f"{what}: node indices out of range 0..{len(model.nodes) - 1}")
    return nodes


def averaged_interface(model, nodes, directions="xy", weights=None):
    """Interface rows ``(len(directions), n_dof)``: the weighted mean of ``nodes``' motion.

    RBE3-style (module docstring): row ``d`` is ``sum_k w_k u_d(node_k) / sum_k w_k``.
    """
    nodes = np.asarray(nodes, dtype=int)
    w = np.ones(len(nodes)) if weights is None else np.asarray(weights, dtype=float)
    if w.shape != nodes.shape or np.any(w < 0) or w.sum() <= 0:
        raise ValueError("weights: one non-negative weight per node, not all zero")
    dofs = model.dofs(nodes, directions)  # (n_nodes, n_dir)
    rows = np.repeat(np.arange(len(directions))[None, :], len(nodes), axis=0)
    values = np.repeat((w / w.sum())[:, None], len(directions), axis=1)
    return scipy.sparse.csr_array((values.ravel(), (rows.ravel(), dofs.ravel())),
                                  shape=(len(directions), model.n_dof))


def housing_from_fe(model: FEModel, *, shells, probes=None, clamped=(), mounts=None,
                    cutoff_hz=DEFAULT_CUTOFF_HZ, max_modes=DEFAULT_MAX_MODES,
                    damping_ratio=DEFAULT_DAMPING_RATIO, sections=None,
                    bearing_names=BEARINGS) -> Housing:
    """Reduce an imported model once (sparse Craig-Bampton) into a :class:`Housing`.

    ``shells``: bearing name -> a node set name, a node index or node indices; one
    node gives its ``(u_x, u_y)``, several nodes their RBE3-style mean. ``probes``:
    name -> node (``x, y, z``). ``clamped``: node sets (or node lists) whose DOFs are
    removed. ``mounts``: name -> ``(node, stiffness [N/m])``: elastic mounts, springs
    in x, y, z on that node, kept as physical coordinates so that the stiffness stays
    a design parameter of the Housing. Reduced coordinates: shells, probes, mounts,
    then the fixed-interface modes below ``cutoff_hz`` (at most ``max_modes``).
    ``sections`` (for the mode labels): section name -> probe names (default: the
    probes named ``"compressor"`` and ``"turbine"``, where present).
    """
    probes = dict(probes or {})
    mounts = dict(mounts or {})
    missing = [b for b in bearing_names if b not in shells]
    if missing:
        raise ValueError(f"shells: no interface for the bearings {missing}")
    fixed = np.unique(np.concatenate(
        [model.dofs(_node_list(model, c, "clamped")).ravel() for c in clamped] or
        [np.zeros(0, dtype=int)]))
    rows, names, points = [], [], []
    for bearing in bearing_names:
        nodes = _node_list(model, shells[bearing], f"shells[{bearing!r}]")
        rows.append(averaged_interface(model, nodes, "xy"))
        names += [f"shell_{bearing}_x", f"shell_{bearing}_y"]
        points.append(model.nodes[nodes].mean(axis=0))
    for label, spec in [*probes.items(), *((k, v[0]) for k, v in mounts.items())]:
        nodes = _node_list(model, spec, f"probe/mount {label!r}")
        if nodes.size != 1:
            raise ValueError(f"probe/mount {label!r}: needs one node")
        rows.append(averaged_interface(model, nodes, "xyz"))
        names += [f"{label}_x", f"{label}_y", f"{label}_z"]
        points.append(model.nodes[nodes[0]])
    interface = scipy.sparse.vstack(rows).tocsr()
    if fixed.size and interface[:, fixed].nnz:
        raise ValueError("clamped: an interface point uses a clamped DOF")
    free = np.setdiff1d(np.arange(model.n_dof), fixed)
    reduced = sparse_craig_bampton(model.M[free][:, free], model.K[free][:, free],
                                   interface[:, free], cutoff_hz, max_modes=max_modes,
                                   interface_names=tuple(names))
    n_shell = 2 * len(bearing_names)
    first_probe = n_shell
    first_mount = n_shell + 3 * len(probes)

    def triple(start, k):
        return tuple(start + 3 * k + d for d in range(3))

    n_points = len(points)
    node_dofs = [(2 * b, 2 * b + 1, -1) for b in range(len(bearing_names))]
    node_dofs += [triple(first_probe, k) for k in range(len(probes) + len(mounts))]
    if sections is None:
        sections = {s: (s,) for s in ("compressor", "turbine") if s in probes}
    index = {name: len(bearing_names) + k for k, name in enumerate(probes)}
    geometry = HousingGeometry(
        nodes=jnp.asarray(np.asarray(points)),
        edges=tuple((k, k + 1) for k in range(n_points - 1)),
        node_dofs=tuple(node_dofs),
        sections=tuple((s, tuple(index[p] for p in members)) for s, members in sections.items()),
    )
    return Housing(
        reduced.M,
        reduced.K,
        dof_names=reduced.dof_names,
        shell_dofs=tuple((2 * b, 2 * b + 1) for b in range(len(bearing_names))),
        probe_names=tuple(probes),
        probe_dofs=tuple(triple(first_probe, k) for k in range(len(probes))),
        mount_dofs=tuple(d for k in range(len(mounts)) for d in triple(first_mount, k)),
        mount_stiffness=[float(v[1]) for v in mounts.values() for _ in range(3)],
        damping_ratio=damping_ratio,
        bearing_names=bearing_names,
        geometry=geometry,
    )
