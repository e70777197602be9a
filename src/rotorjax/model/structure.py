"""The common interface of every linear structure: rotor, housing, reduced model.

All analyses (modal analysis, Campbell diagram, Craig-Bampton reduction, the
run-up system builder) accept any pytree that provides these five matrices.
The equation of motion they describe is (see docs/conventions.md)

    M q'' + (C + Omega G) q' + (K + dOmega/dt K_acc) q = f(t),

with ``Omega`` the spin speed [rad/s]. ``G`` is skew-symmetric (gyroscopic) and
``K_acc`` the angular-acceleration stiffness of the polar inertia; both are zero
for a non-rotating structure such as a housing.
"""

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


class LinearStructure(eqx.Module):
    """Mass, stiffness, damping, gyroscopic and angular-acceleration matrices.

    ``dof_names`` labels each degree of freedom, e.g. ``("x0", "y0", "rx0", "ry0", ...)``.
    """

    M: Float[Array, "n n"]
    K: Float[Array, "n n"]
    C: Float[Array, "n n"]
    G: Float[Array, "n n"]
    K_acc: Float[Array, "n n"]
    dof_names: tuple[str, ...] = eqx.field(static=True)

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @classmethod
    def from_matrices(cls, M, K, C=None, G=None, K_acc=None, dof_names=None):
        """Build from arrays; missing matrices are zero, missing names are ``q0, q1, ...``."""
        M = jnp.asarray(M, dtype=float)
        n = M.shape[0]
        zero = jnp.zeros((n, n))

        def pick(A):
            return zero if A is None else jnp.asarray(A, dtype=float)

        names = tuple(f"q{i}" for i in range(n)) if dof_names is None else tuple(dof_names)
        return cls(pick(M), pick(K), pick(C), pick(G), pick(K_acc), names)
