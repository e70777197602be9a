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
