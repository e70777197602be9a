"""A reduced linear structure that remembers how to go back to physical DOFs."""

import equinox as eqx
from jaxtyping import Array, Float

from rotorjax.model.structure import LinearStructure


class ReducedModel(LinearStructure):
    """Reduced matrices ``T^T X T`` plus the transformation ``q_full = T q_reduced``.

    Reduced coordinates (docs/conventions.md): the interface DOFs of the full model in
    the order given, named as there (``"x10"``, ``"y10"``, ... so that bearings still find
    their node), then the fixed-interface modal coordinates ``"mode0"``, ``"mode1"``, ...
    (unit modal mass).
    """

    T: Float[Array, "n_full n_reduced"]
    fixed_interface_frequencies_hz: Float[Array, " n_modes"]
    interface_dofs: tuple[int, ...] = eqx.field(static=True)
    full_dof_names: tuple[str, ...] = eqx.field(static=True)

    @property
    def n_interface(self) -> int:
        return len(self.interface_dofs)

    @property
    def n_modes(self) -> int:
        return self.n_dof - self.n_interface

    def expand(self, q_reduced):
        """Physical DOFs ``T q`` of reduced coordinates ``q`` (shape ``(n_reduced, ...)``)."""
        return self.T @ q_reduced

    def reduce_force(self, force_full):
        """Generalised reduced force ``T^T f`` of a physical force vector."""
        return self.T.T @ force_full
