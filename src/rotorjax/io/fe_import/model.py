"""The imported FE model: sparse ``M``, ``K``, node coordinates, node DOFs, node sets.

:class:`FEModel` validates itself on construction (:func:`validate_fe_model`, the checks
listed in :mod:`rotorjax.io.fe_import`); :func:`fe_model` builds one from arrays or
sparse matrices with the default solid-element DOF layout.
"""

import dataclasses

import numpy as np
import scipy.sparse

from rotorjax.reduction.sparse_craig_bampton import require_positive_definite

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


def as_csr(name, matrix):
    try:
        return scipy.sparse.csr_array(matrix, dtype=float)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name}: not a matrix ({error})") from None


def validate_fe_model(model: FEModel) -> None:
    """All checks of :mod:`rotorjax.io.fe_import`; raises ``ValueError`` naming the field."""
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
    M, K = as_csr("M", M), as_csr("K", K)
    if nodes is None:
        nodes = np.zeros((M.shape[0] // 3, 3))
    nodes = np.asarray(nodes, dtype=float)
    if node_dofs is None:
        node_dofs = 3 * np.arange(len(nodes))[:, None] + np.arange(3)
    sets = {str(k): np.asarray(v, dtype=int).ravel() for k, v in (node_sets or {}).items()}
    return FEModel(M, K, nodes, np.asarray(node_dofs, dtype=int), sets)
