"""Eigen-decompositions whose derivatives stay finite at repeated eigenvalues.

Isotropic rotors have pairs of equal eigenvalues (the x-z and y-z planes). The
textbook eigenvector derivative (non-degenerate perturbation theory, e.g. Giles,
"An extended collection of matrix derivative results", 2008, Sec. 3.1)

    dV = V (F o (V^-1 dA V)),   F_ij = 1 / (lambda_j - lambda_i),  F_ii = 0,

divides by zero there. Here ``F_ij`` is set to zero where the gap is below
``DEGENERACY_RTOL`` times the largest eigenvalue magnitude: the derivative then keeps
each degenerate eigenspace fixed in its basis, which is exact for every quantity that
does not depend on the basis chosen inside such a space (eigenvalues, projections onto
the whole space, Craig-Bampton reduced matrices that keep both members of a pair).
Eigenvalue derivatives are ``diag(V^-1 dA V)`` (exact when the perturbation keeps the
degeneracy, e.g. an isotropic change of an isotropic rotor).
"""

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.linalg import solve_triangular

DEGENERACY_RTOL = 1e-8


def _inverse_gaps(w):
    """``F_ij = 1 / (w_j - w_i)``, zero on the diagonal and for (near-)repeated pairs."""
    gap = w[None, :] - w[:, None]
    small = jnp.abs(gap) <= DEGENERACY_RTOL * jnp.max(jnp.abs(w))
    return jnp.where(small, 0.0, 1.0 / jnp.where(small, 1.0, gap))


@jax.custom_jvp
def eig(a):
    """Eigenvalues and right eigenvectors of a general real square matrix (LAPACK geev)."""
    return tuple(jnp.linalg.eig(a))


@eig.defjvp
def _eig_jvp(primals, tangents):
    (a,), (da,) = primals, tangents
    w, v = jnp.linalg.eig(a)
    p = jnp.linalg.solve(v, da.astype(v.dtype) @ v)
    return (w, v), (jnp.diagonal(p), v @ (_inverse_gaps(w) * p))


@jax.custom_jvp
def eigh(a):
    """Eigenvalues (ascending) and orthonormal eigenvectors of a symmetric matrix."""
    return tuple(jnp.linalg.eigh(a))


@eigh.defjvp
def _eigh_jvp(primals, tangents):
    (a,), (da,) = primals, tangents
    w, v = jnp.linalg.eigh(a)
    p = v.T @ (0.5 * (da + da.T)) @ v
    return (w, v), (jnp.diagonal(p), v @ (_inverse_gaps(w) * p))


def _cholesky_eigh(M, K):
    """Primal of :func:`generalized_eigh`: ``M = L L^T``, ``eigh(L^-1 K L^-T)``, ``L^-T U``."""
    L = jnp.linalg.cholesky(M)
    A = solve_triangular(L, solve_triangular(L, K, lower=True).T, lower=True)
    omega2, U = jnp.linalg.eigh(0.5 * (A + A.T))
    return omega2, solve_triangular(L.T, U, lower=False)


@jax.custom_jvp
def generalized_eigh(M, K):
    """``(omega2, Phi)`` of ``K phi = omega2 M phi``: ascending, ``Phi^T M Phi = I``.

    ``M`` symmetric positive definite, ``K`` symmetric. Solved by the Cholesky reduction
    to a standard symmetric problem (Golub & Van Loan, *Matrix Computations*, 4th ed.,
    2013, Sec. 8.7.2). The derivative is written for the generalised problem itself
    (Nelson, "Simplified calculation of eigenvector derivatives", AIAA J. 14 (1976),
    1201-1205, in the modal form of Fox & Kapoor, AIAA J. 6 (1968), 2426-2429): with
    ``P_K = Phi^T dK Phi`` and ``P_M = Phi^T dM Phi``,

        d omega2_i = (P_K - omega2_i P_M)_ii,     dPhi = Phi C,
        C_ij = (P_K - omega2_j P_M)_ij / (omega2_j - omega2_i)   (i != j),
        C_ii = -(P_M)_ii / 2                      (keeps Phi^T M Phi = I).

    Inside a (near-)repeated eigenvalue (gap below ``DEGENERACY_RTOL``, as in
    :func:`eigh`) ``C_ij = -(P_M)_ij / 2``: the basis of the eigenspace moves with the
    mass metric only, which is exact for every quantity that does not depend on the
    basis chosen inside it. The tangent is matrix products with ``Phi`` only, so
    ``vmap(grad(...))`` runs no batched triangular solve in its backward pass (two of
    those at once deadlock XLA:CPU in jax 0.10.2, docs/gradients.md).
    """
    return _cholesky_eigh(M, K)


@generalized_eigh.defjvp
def _generalized_eigh_jvp(primals, tangents):
    (M, K), (dM, dK) = primals, tangents
    omega2, phi = _cholesky_eigh(M, K)
    p_k = phi.T @ (0.5 * (dK + dK.T)) @ phi
    p_m = phi.T @ (0.5 * (dM + dM.T)) @ phi
    d_omega2 = jnp.diagonal(p_k) - omega2 * jnp.diagonal(p_m)
    gaps = _inverse_gaps(omega2)
    coupled = gaps != 0.0  # off-diagonal pairs with distinct eigenvalues
    c = jnp.where(coupled, gaps * (p_k - p_m * omega2[None, :]), -0.5 * p_m)
    return (omega2, phi), (d_omega2, phi @ c)


# -- a basis that does not depend on how the eigensolver was compiled ------------------
_CLUSTER_RTOL = 1e-8
"""Eigenvalues closer than this (relative to the largest) form one degenerate cluster."""


def _fixed_weights(n, seed):
    """A fixed vector of distinct weights in [1, 2): generic, yet the same in every build."""
    return 1.0 + np.random.default_rng(seed).random(n)


def canonical_eigenbasis(eigenvalues, vectors):
    """The eigenbasis of ``(eigenvalues, vectors)`` made unique inside degenerate clusters.

    ``vectors`` (``(n, k)``, columns of an orthonormal or mass-orthonormal eigenbasis,
    eigenvalues ascending) is unique only up to a rotation inside each cluster of
    repeated eigenvalues (the x-z / y-z bending pairs of an axisymmetric rotor) and up to
    the sign of each column. LAPACK returns different rotations under different
    compilations, so a reduced coordinate would mean different motions in different
    builds. Here each cluster's span (which is well defined) is re-diagonalised with a
    fixed generic diagonal form ``A = diag(w)``: the new basis vectors are the
    eigenvectors of the cluster block of ``V^T A V``, which depend on the span only
    (they are the stationary points of ``v^T A v`` on the span), and each column's sign
    makes ``s^T v > 0`` for a second fixed generic vector ``s``. For a pair of pure
    x-z and y-z modes this returns the two pure-plane modes.

    Mass normalisation is kept: the rotation is orthogonal, and since ``V -> V Q``
    (``Q`` orthogonal inside a cluster) maps the block ``V^T A V`` to ``Q^T (V^T A V) Q``,
    the result ``V R`` does not depend on the rotation LAPACK chose. Inside ``jit`` the
    clusters are found from the eigenvalues (``_CLUSTER_RTOL``); an offset per cluster
    larger than any block's spectrum keeps the blocks apart in one ``eigh`` of the
    block-diagonal matrix, so the columns stay in cluster (frequency) order.
    """
    n, k = vectors.shape
    if k == 0:
        return vectors
    weights = jnp.asarray(_fixed_weights(n, 1968), vectors.dtype)
    signs = jnp.asarray(_fixed_weights(n, 1969) - 1.5, vectors.dtype)
    scale = jnp.max(jnp.abs(eigenvalues))
    gaps = jnp.diff(eigenvalues) > _CLUSTER_RTOL * jnp.where(scale > 0, scale, 1.0)
    cluster = jnp.concatenate([jnp.zeros(1, jnp.int32), jnp.cumsum(gaps, dtype=jnp.int32)])
    same = cluster[:, None] == cluster[None, :]
    block = jnp.where(same, vectors.T @ (weights[:, None] * vectors), 0.0)
    # Every block's eigenvalues lie in [0, max(w) trace(V_c^T V_c)] <= [0, 2 sum |v|^2].
    step = 4.0 * jnp.sum(vectors * vectors)
    offset = step * cluster.astype(vectors.dtype)
    _, rotation = jnp.linalg.eigh(0.5 * (block + block.T) + jnp.diag(offset))
    rotated = vectors @ rotation
    sign = jnp.sign(signs @ rotated)
    return rotated * jnp.where(sign == 0, 1.0, sign)


def undamped_modes(M, K):
    """``(omega, Phi)``: ``K phi = omega^2 M phi``, ascending, ``Phi^T M Phi = I``.

    The undamped modes of a non-rotating structure (a housing), by
    :func:`generalized_eigh` (Cholesky reduction; finite
    derivatives at repeated roots; ``vmap(grad(...))`` returns on XLA:CPU).
    """
    omega2, phi = generalized_eigh(M, K)
    return jnp.sqrt(jnp.abs(omega2)), phi
