"""An imported FE model reduced into a :class:`rotorjax.model.housing.Housing`.

The bearing shells are the RBE3-style mean motion of their bore nodes
(:func:`averaged_interface`, see :mod:`rotorjax.io.fe_import`); probes and elastic
mounts are kept as physical coordinates; the rest is reduced once by the sparse
Craig-Bampton method.
"""

import jax.numpy as jnp
import numpy as np
import scipy.sparse

from rotorjax.io.fe_import.model import FEModel
from rotorjax.model.housing import BEARINGS, DEFAULT_DAMPING_RATIO, Housing, HousingGeometry
from rotorjax.reduction.housing import DEFAULT_CUTOFF_HZ
from rotorjax.reduction.sparse_craig_bampton import DEFAULT_MAX_MODES, sparse_craig_bampton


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

    RBE3-style (:mod:`rotorjax.io.fe_import`): row ``d`` is ``sum_k w_k u_d(node_k) / sum_k w_k``.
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
