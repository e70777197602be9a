"""Craig-Bampton reduction of a large sparse model (an imported FE housing).

The same reduction as :func:`rotorjax.reduction.craig_bampton.craig_bampton` (Craig and
Bampton, AIAA J. 6, 1968), for ``scipy.sparse`` matrices of tens of thousands of DOFs
and with interface coordinates that may be *linear combinations* of DOFs (the rows of
``W``, e.g. the RBE3-style mean motion of a bore, :mod:`rotorjax.io.fe_import`):

- static constraint modes ``Psi``: the least-energy shapes with ``W Psi = I``,
  ``[[K, W^T], [W, 0]] [Psi; Lambda] = [0; I]`` (for plain DOF rows this is
  ``Psi_i = -K_ii^-1 K_ib``, ``Psi_b = I``);
- fixed-interface modes ``Phi``: ``K phi = w^2 M phi`` with ``W phi = 0``, the lowest
  ones up to ``cutoff_hz``, by ARPACK's shift-invert Lanczos (``scipy.sparse.linalg.eigsh``
  with ``sigma = 0``; Ericsson and Ruhe, Math. Comp. 35, 1980) whose inverse operator
  is the same saddle-point factorisation (SuperLU, ``scipy.sparse.linalg.splu``);
- ``T = [Psi, Phi]`` (n x n_red, dense), ``M_r = T^T M T``, ``K_r = T^T K T``.

The result is a :class:`rotorjax.ReducedModel` like the dense reduction's (reduced
coordinates: the interface coordinates in the order given, then the modes), a small
dense pytree from then on. ``interface_dofs`` holds each interface row's DOF where the
row is a single unit entry and -1 where it averages several DOFs.
"""

import jax.numpy as jnp
import numpy as np
import scipy.sparse
import scipy.sparse.linalg

from rotorjax.reduction.reduced_model import ReducedModel

DEFAULT_MAX_MODES = 200
FIRST_BATCH = 24  # modes asked of ARPACK first; doubled until the cut-off is passed
RIGID_BODY_RTOL = 1e-9  # w^2 below this times tr(K) / tr(M): a rigid-body (zero) root
UNRESTRAINED = ("K: not positive definite with the interface held (clamp the model or add "
                "interface DOFs that restrain its rigid-body motion)")


def require_positive_definite(name, A, semi=False):
    """``ValueError`` unless the sparse symmetric ``A`` is positive definite.

    Sylvester's law of inertia: with diagonal pivots (``diag_pivot_thresh = 0``,
    symmetric ordering) SuperLU computes ``P A P^T = L U`` with ``U = D L^T``, and ``A``
    is positive definite exactly when every pivot ``D_ii`` is positive (Golub and Van
    Loan, *Matrix Computations*, 4th ed., 2013, Sec. 4.2 and 8.1.2). A zero pivot or a
    forced off-diagonal pivot means ``A`` is not positive definite either. ``semi``
    only changes the message (for ``K`` shifted by a small multiple of ``M``).
    """
    what = "positive semi-definite (it is indefinite)" if semi else "positive definite"
    try:
        lu = scipy.sparse.linalg.splu(scipy.sparse.csc_matrix(A), permc_spec="MMD_AT_PLUS_A",
                                      diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    except RuntimeError:
        raise ValueError(f"{name}: is singular, not {what}") from None
    if not np.array_equal(lu.perm_r, lu.perm_c) or np.any(lu.U.diagonal() <= 0.0):
        raise ValueError(f"{name}: is not {what}")


def _interface_rows(interface, n):
    if scipy.sparse.issparse(interface):
        W = scipy.sparse.csr_array(interface, dtype=float)
    else:
        dofs = np.asarray(interface, dtype=int).ravel()
        if np.any(dofs < 0) or np.any(dofs >= n):
            raise ValueError(f"interface: DOF indices out of range 0..{n - 1}")
        if len(np.unique(dofs)) != len(dofs):
            raise ValueError("interface: repeated DOFs")
        W = scipy.sparse.csr_array((np.ones(len(dofs)), (np.arange(len(dofs)), dofs)),
                                   shape=(len(dofs), n))
    if W.ndim != 2 or W.shape[1] != n or W.shape[0] == 0:
        raise ValueError(f"interface: {W.shape} rows for a model of {n} DOFs")
    gram = (W @ W.T).toarray()
    if np.linalg.matrix_rank(gram) < W.shape[0]:
        raise ValueError("interface: the interface rows are linearly dependent")
    return W


def _single_dofs(W):
    """Each row's DOF where it is one unit entry, else -1."""
    W = scipy.sparse.csr_array(W)
    result = []
    for r in range(W.shape[0]):
        start, end = W.indptr[r], W.indptr[r + 1]
        single = end - start == 1 and W.data[start] == 1.0
        result.append(int(W.indices[start]) if single else -1)
    return tuple(result)


def sparse_craig_bampton(M, K, interface, cutoff_hz, *, max_modes=DEFAULT_MAX_MODES,
                         interface_names=None, dof_names=None) -> ReducedModel:
    """Reduce sparse ``M``, ``K`` to the interface plus the fixed-interface modes below
    ``cutoff_hz`` (at most ``max_modes``); see the module docstring.

    ``interface``: DOF indices, or a sparse ``(n_interface, n)`` matrix of interface
    rows. ``K`` must be positive definite once the interface is held (a clamped or
    interface-restrained model); otherwise a ``ValueError`` says so.
    """
    M = scipy.sparse.csc_array(M, dtype=float)
    K = scipy.sparse.csc_array(K, dtype=float)
    n = M.shape[0]
    if M.shape != (n, n) or K.shape != (n, n):
        raise ValueError(f"M and K: must be square of one size, got {M.shape} and {K.shape}")
    W = _interface_rows(interface, n)
    n_i = W.shape[0]
    saddle = scipy.sparse.bmat([[K, W.T], [W, None]], format="csc")
    try:
        lu = scipy.sparse.linalg.splu(saddle)
    except RuntimeError:
        raise ValueError(UNRESTRAINED) from None
    rhs = np.zeros((n + n_i, n_i))
    rhs[n:] = np.eye(n_i)
    psi = lu.solve(rhs)[:n]

    def constrained_solve(b):
        return lu.solve(np.concatenate([np.ravel(b), np.zeros(n_i)]))[:n]

    inverse = scipy.sparse.linalg.LinearOperator((n, n), matvec=constrained_solve, dtype=float)
    limit = min(max_modes, n - n_i - 1)
    k = min(FIRST_BATCH, limit)
    omega2_cut = (2.0 * np.pi * cutoff_hz) ** 2
    while True:
        omega2, phi = scipy.sparse.linalg.eigsh(K, k=k, M=M, sigma=0.0, OPinv=inverse,
                                                which="LM", v0=np.ones(n))
        order = np.argsort(omega2)
        omega2, phi = omega2[order], phi[:, order]
        if omega2.max() >= omega2_cut or k == limit:
            break
        k = min(2 * k, limit)
    if omega2[0] <= RIGID_BODY_RTOL * K.diagonal().sum() / M.diagonal().sum():
        raise ValueError(UNRESTRAINED)
    keep = omega2 < omega2_cut
    omega2, phi = omega2[keep][:max_modes], phi[:, keep][:, :max_modes]
    phi = phi / np.sqrt(np.einsum("ik,ik->k", phi, M @ phi))
    T = np.hstack([psi, phi])
    M_r = T.T @ (M @ T)
    K_r = T.T @ (K @ T)
    n_modes = phi.shape[1]
    full_names = tuple(dof_names) if dof_names is not None else tuple(f"q{i}" for i in range(n))
    names = (tuple(interface_names) if interface_names is not None
             else tuple(f"interface{i}" for i in range(n_i)))
    if len(names) != n_i:
        raise ValueError(f"interface_names: {len(names)} names for {n_i} interface rows")
    zero = jnp.zeros((n_i + n_modes, n_i + n_modes))
    return ReducedModel(
        M=jnp.asarray(0.5 * (M_r + M_r.T)),
        K=jnp.asarray(0.5 * (K_r + K_r.T)),
        C=zero,
        G=zero,
        K_acc=zero,
        dof_names=names + tuple(f"mode{i}" for i in range(n_modes)),
        T=jnp.asarray(T),
        fixed_interface_frequencies_hz=jnp.asarray(np.sqrt(omega2) / (2.0 * np.pi)),
        interface_dofs=_single_dofs(W),
        full_dof_names=full_names,
    )
