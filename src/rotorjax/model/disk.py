"""Rigid bodies on shaft nodes: wheels (Disk), lumped masses (PointMass), unbalances."""

import equinox as eqx
from jaxtyping import Array, Float

from rotorjax.model.validation import (
    as_float,
    require_finite,
    require_node_index,
    require_nonnegative,
    require_positive,
)


def _node_index(node) -> int:
    """A node index, or the node of a ``Disk`` given in its place."""
    return node.node if isinstance(node, Disk) else node


class Disk(eqx.Module):
    """Rigid wheel on ``node``: ``mass`` [kg], polar ``Ip`` and diametral ``Id`` [kg m^2].

    Its kinetic energy (Friswell et al. 2010, Sec. 5.3) adds ``mass`` to x and y,
    ``Id`` to rot_x and rot_y, and the gyroscopic moment ``Ip Omega (rot_y', -rot_x')``.
    """

    node: int = eqx.field(static=True)
    mass: Float[Array, ""] = eqx.field(converter=as_float)
    Ip: Float[Array, ""] = eqx.field(converter=as_float)
    Id: Float[Array, ""] = eqx.field(converter=as_float)

    def __check_init__(self):
        require_node_index("Disk.node", self.node)
        require_positive("Disk.mass", self.mass)
        require_nonnegative("Disk.Ip", self.Ip)
        require_nonnegative("Disk.Id", self.Id)


class PointMass(eqx.Module):
    """Lumped translational ``mass`` [kg] on ``node`` (no rotary inertia)."""

    node: int = eqx.field(static=True)
    mass: Float[Array, ""] = eqx.field(converter=as_float)

    def __check_init__(self):
        require_node_index("PointMass.node", self.node)
        require_positive("PointMass.mass", self.mass)


class Unbalance(eqx.Module):
    """Unbalance ``mass_radius`` [kg m] at angle ``phase`` [rad] on ``node`` (or on a Disk).

    ``phase`` is measured from +x toward +y at rotor angle zero.
    """

    node: int = eqx.field(static=True, converter=_node_index)
    mass_radius: Float[Array, ""] = eqx.field(converter=as_float)
    phase: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)

    def __check_init__(self):
        require_node_index("Unbalance.node", self.node)
        require_nonnegative("Unbalance.mass_radius", self.mass_radius)
        require_finite("Unbalance.phase", self.phase)
