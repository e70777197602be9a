"""The common interface of every linear structure: rotor, housing, reduced model.

All analyses (modal analysis, Campbell diagram, Craig-Bampton reduction, the
run-up system builder) accept any pytree that provides these five matrices.
The equation of motion they describe is (see docs/conventions.md)

    M q'' + (C + Omega G) q' + (K + dOmega/dt K_acc) q = f(t),

with ``Omega`` the spin speed [rad/s]. ``G`` is skew-symmetric (gyroscopic) and
``K_acc`` the angular-acceleration stiffness of the polar inertia; both are zero
for a non-rotating structure such as a housing.

A rotor given by its matrices (a Jeffcott model, an FE export; built with
:meth:`rotorjax.Rotor.from_matrices`) also carries ``unbalances`` on nodes whose DOFs
are named ``x{node}``, ``y{node}``; any other DOFs (rotations, axial, modal
coordinates) may have any names.
"""

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float

from rotorjax.model.disk import Unbalance, unbalance_dofs, unbalance_force

_MATRICES = ("M", "K", "C", "G", "K_acc")


class LinearStructure(eqx.Module):
    """Mass, stiffness, damping, gyroscopic and angular-acceleration matrices.

    ``dof_names`` labels each degree of freedom, e.g. ``("x0", "y0", "rx0", "ry0", ...)``.
    ``unbalances`` (keyword only, default none): :class:`rotorjax.Unbalance` s on nodes
    with DOFs named ``x{node}`` and ``y{node}``; :meth:`unbalance_force` is their force.
    """

    M: Float[Array, "n n"]
    K: Float[Array, "n n"]
    C: Float[Array, "n n"]
    G: Float[Array, "n n"]
    K_acc: Float[Array, "n n"]
    dof_names: tuple[str, ...] = eqx.field(static=True)
    unbalances: tuple[Unbalance, ...] = eqx.field(default=(), converter=tuple, kw_only=True)

    def __check_init__(self):
        n = len(self.dof_names)
        for name in _MATRICES:
            shape = jnp.shape(getattr(self, name))
            if shape != (n, n):
                raise ValueError(f"LinearStructure.{name}: shape {shape}, expected ({n}, {n}) "
                                 f"for the {n} dof_names")
        if len(set(self.dof_names)) != n:
            raise ValueError("LinearStructure.dof_names: repeated names")
        for k, u in enumerate(self.unbalances):
            if not isinstance(u, Unbalance):
                raise ValueError(f"LinearStructure.unbalances[{k}]: expected a "
                                 f"rotorjax.Unbalance, got {type(u).__name__}")
        unbalance_dofs("LinearStructure.unbalances", self.unbalances, self.dof_names)

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    def unbalance_force(self, angle, omega, omega_dot) -> Float[Array, " n"]:
        """Force of the ``unbalances`` at rotor angle [rad], speed [rad/s], acceleration
        [rad/s^2] (:func:`rotorjax.model.disk.unbalance_force`; zero without unbalances)."""
        return unbalance_force(self.unbalances, self.dof_names, angle, omega, omega_dot)

    @classmethod
    def from_matrices(cls, M, K, C=None, G=None, K_acc=None, dof_names=None, unbalances=()):
        """Build from arrays; missing matrices are zero, missing names are ``q0, q1, ...``."""
        M = jnp.asarray(M, dtype=float)
        if M.ndim != 2:
            raise ValueError(f"LinearStructure.M: expected a square matrix, got shape {M.shape}")
        n = M.shape[0]
        zero = jnp.zeros((n, n))

        def pick(A):
            return zero if A is None else jnp.asarray(A, dtype=float)

        names = tuple(f"q{i}" for i in range(n)) if dof_names is None else tuple(dof_names)
        return cls(pick(M), pick(K), pick(C), pick(G), pick(K_acc), names,
                   unbalances=unbalances)
