"""Craig-Bampton (fixed-interface) component mode synthesis.

Craig & Bampton, "Coupling of substructures for dynamic analyses", AIAA J. 6 (1968),
1313-1319. With interface DOFs ``b`` and interior DOFs ``i``,

    q_b = q_b,    q_i = Psi q_b + Phi eta,    Psi = -K_ii^-1 K_ib,

where ``Psi`` are the static constraint modes and ``Phi`` the ``n_modes`` lowest
fixed-interface normal modes ``K_ii Phi = M_ii Phi Lambda`` (unit modal mass). All
five matrices are projected, ``X_r = T^T X T``; the modes are those of the structure at
rest (``G``, ``K_acc`` and ``C`` are projected, not used to choose the basis).
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from rotorjax.linalg.eigen import canonical_eigenbasis, generalized_eigh
from rotorjax.reduction.modal import campbell
from rotorjax.reduction.reduced_model import ReducedModel


def _resolve_dofs(interface_dofs, dof_names) -> tuple[int, ...]:
    """Indices of ``interface_dofs`` given as indices or as DOF names."""
    index = {name: i for i, name in enumerate(dof_names)}
    resolved = []
    for k, dof in enumerate(interface_dofs):
        if isinstance(dof, str):
            if dof not in index:
                raise ValueError(f"interface_dofs[{k}] = {dof!r} is not a DOF name")
            resolved.append(index[dof])
        elif isinstance(dof, (int, np.integer)) and 0 <= dof < len(dof_names):
            resolved.append(int(dof))
        else:
            raise ValueError(f"interface_dofs[{k}] = {dof!r} is not a DOF index "
                             f"in [0, {len(dof_names)})")
    if len(set(resolved)) != len(resolved):
        raise ValueError(f"interface_dofs has repeated entries: {interface_dofs}")
    return tuple(resolved)


def fixed_interface_modes(M_ii, K_ii, n_modes):
    """Lowest ``n_modes`` eigenpairs of ``K_ii phi = omega^2 M_ii phi``, unit modal mass.

    Solved by :func:`rotorjax.linalg.eigen.generalized_eigh` (Cholesky reduction).
    The basis is canonical (:func:`rotorjax.linalg.eigen.canonical_eigenbasis`):
    degenerate pairs (x-z / y-z bending) come out as the same vectors in every build,
    eager, jit, vmap or grad, so a reduced state means one motion.
    """
    omega2, phi = generalized_eigh(M_ii, K_ii)
    phi = canonical_eigenbasis(omega2, phi)
    return omega2[:n_modes], phi[:, :n_modes]


@eqx.filter_jit
def craig_bampton(structure, interface_dofs, n_modes: int) -> ReducedModel:
    """Reduce any LinearStructure to its interface DOFs plus ``n_modes`` modal coordinates.

    ``interface_dofs``: indices or names (``"x10"``) of the full model's DOFs kept as
    physical coordinates; the DOF layout per node is not assumed. ``T`` is
    ``(n_full, n_interface + n_modes)``. Compiled once per structure layout (arrays are
    traced, ``interface_dofs`` and ``n_modes`` static).
    """
    names = tuple(structure.dof_names)
    n = len(names)
    b = _resolve_dofs(interface_dofs, names)
    i = np.setdiff1d(np.arange(n), np.asarray(b, dtype=int))
    if not 0 <= n_modes <= len(i):
        raise ValueError(f"n_modes = {n_modes} must be in [0, {len(i)}] (interior DOFs)")
    b_idx = np.asarray(b, dtype=int)
    M, K = structure.M, structure.K
    K_ii = K[np.ix_(i, i)]
    psi = -jnp.linalg.solve(K_ii, K[np.ix_(i, b_idx)])
    omega2, phi = fixed_interface_modes(M[np.ix_(i, i)], K_ii, n_modes)

    T = jnp.zeros((n, len(b) + n_modes))
    T = T.at[b_idx, np.arange(len(b))].set(1.0)
    T = T.at[np.ix_(i, np.arange(len(b)))].set(psi)
    T = T.at[np.ix_(i, len(b) + np.arange(n_modes))].set(phi)

    def project(X):
        return T.T @ X @ T

    return ReducedModel(
        M=project(M),
        K=project(K),
        C=project(structure.C),
        G=project(structure.G),
        K_acc=project(structure.K_acc),
        dof_names=tuple(names[k] for k in b) + tuple(f"mode{k}" for k in range(n_modes)),
        T=T,
        fixed_interface_frequencies_hz=jnp.sqrt(jnp.abs(omega2)) / (2.0 * jnp.pi),
        interface_dofs=b,
        full_dof_names=names,
    )


def reduction_error(full, reduced, speeds_hz, supports=(), n_freqs: int = 6):
    """Relative error ``f_reduced / f_full - 1`` of the lowest ``n_freqs`` damped natural
    frequencies, shape ``(n_speeds, n_freqs)``, both models on the same ``supports``."""
    f_full = campbell(full, speeds_hz, supports, n_modes=n_freqs).frequencies_hz
    f_reduced = campbell(reduced, speeds_hz, supports, n_modes=n_freqs).frequencies_hz
    return f_reduced / f_full - 1.0
