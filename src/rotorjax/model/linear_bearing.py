"""Linear bearing between a shaft node and the ground, for linear analyses."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from rotorjax.model.validation import as_float, require_finite, require_node_index


class LinearBearing(eqx.Module):
    """Stiffness [N/m] and damping [N s/m] coefficients acting on node ``node``'s x and y.

    The bearing force on the shaft is
    ``-[[kxx, kxy], [kyx, kyy]] (x, y) - [[cxx, cxy], [cyx, cyy]] (x', y')``.
    """

    node: int = eqx.field(static=True)
    kxx: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    kyy: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    kxy: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    kyx: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    cxx: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    cyy: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    cxy: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    cyx: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)

    def __check_init__(self):
        require_node_index("LinearBearing.node", self.node)
        for name in ("kxx", "kyy", "kxy", "kyx", "cxx", "cyy", "cxy", "cyx"):
            require_finite(f"LinearBearing.{name}", getattr(self, name))

    @property
    def stiffness(self) -> Float[Array, "2 2"]:
        return jnp.array([[self.kxx, self.kxy], [self.kyx, self.kyy]])

    @property
    def damping(self) -> Float[Array, "2 2"]:
        return jnp.array([[self.cxx, self.cxy], [self.cyx, self.cyy]])


def support_dofs(supports, dof_names) -> np.ndarray:
    """Indices ``(n_supports, 2)`` of the DOFs named ``x{node}``, ``y{node}`` of each bearing."""
    index = {name: i for i, name in enumerate(dof_names)}
    dofs = []
    for k, bearing in enumerate(supports):
        names = (f"x{bearing.node}", f"y{bearing.node}")
        missing = [n for n in names if n not in index]
        if missing:
            raise ValueError(
                f"supports[{k}].node = {bearing.node}: the structure has no DOF named "
                f"{', '.join(missing)}"
            )
        dofs.append([index[n] for n in names])
    return np.asarray(dofs, dtype=int).reshape(-1, 2)


def support_matrices(supports, dof_names):
    """Stiffness and damping ``(n, n)`` of ``supports`` placed by DOF name (see support_dofs)."""
    n = len(dof_names)
    K = jnp.zeros((n, n))
    C = jnp.zeros((n, n))
    if not supports:
        return K, C
    dofs = support_dofs(supports, dof_names)
    rows, cols = dofs[:, :, None], dofs[:, None, :]
    K = K.at[rows, cols].add(jnp.stack([b.stiffness for b in supports]))
    C = C.at[rows, cols].add(jnp.stack([b.damping for b in supports]))
    return K, C
