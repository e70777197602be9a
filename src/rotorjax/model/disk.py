"""Rigid bodies on shaft nodes: wheels (Disk), lumped masses (PointMass), unbalances.

Unbalance force (:func:`unbalance_force`). A mass ``m`` at mass-radius ``U = m r``
and angle ``a = phi + phase`` on the rotor (``phi`` the rotation angle) sits at
``r_c + (U / m)(cos a, sin a)``, ``r_c`` the shaft centre. Twice differentiated at
constant radius (polar-coordinate kinematics), its acceleration is
``r_c'' + (U / m)(-phi'^2 (cos a, sin a) + phi'' (-sin a, cos a))``. The momentum
balance of the mass (Newton's second law) makes the force it puts on the shaft minus
its mass times this acceleration; ``-m r_c''`` is the small mass's share of the rotor
inertia (negligible, or counted in ``M``), and what remains is the excitation

    f = U (phi'^2 (cos a, sin a) + phi'' (sin a, -cos a)),

the same force as in the transient passage through a critical speed of Ishida &
Yamamoto, *Linear and Nonlinear Rotordynamics*, 2nd ed. 2012 (nonstationary
vibration). While the rotor speeds up the tangential term points against the
rotation: the shaft has to drive the unbalance mass forward.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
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


def unbalance_dofs(field: str, unbalances, dof_names) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the DOFs named ``x{node}`` and ``y{node}`` of each unbalance.

    Raises a ValueError naming ``field[k].node`` where a node has no such DOFs.
    """
    index = {name: i for i, name in enumerate(dof_names)}
    x, y = [], []
    for k, u in enumerate(unbalances):
        missing = [f"{a}{u.node}" for a in ("x", "y") if f"{a}{u.node}" not in index]
        if missing:
            raise ValueError(f"{field}[{k}].node = {u.node}: the structure has no DOFs "
                             f"named {missing} (its dof_names need x{u.node} and y{u.node})")
        x.append(index[f"x{u.node}"])
        y.append(index[f"y{u.node}"])
    return np.array(x, dtype=int), np.array(y, dtype=int)


def unbalance_force(unbalances, dof_names, angle, omega, omega_dot) -> Float[Array, " n"]:
    """Force vector over ``dof_names`` of ``unbalances`` at rotor angle, speed, acceleration.

    ``f_x = U (omega^2 cos(a) + omega_dot sin(a))``,
    ``f_y = U (omega^2 sin(a) - omega_dot cos(a))`` with ``a = angle + phase``, on the
    DOFs named ``x{node}``, ``y{node}`` (derivation: module docstring). Shared by every
    rotor model (:class:`rotorjax.Rotor`, matrix rotors).
    """
    force = jnp.zeros(len(dof_names))
    if not unbalances:
        return force
    x, y = unbalance_dofs("unbalances", unbalances, dof_names)
    U = jnp.stack([u.mass_radius for u in unbalances])
    a = angle + jnp.stack([u.phase for u in unbalances])
    fx = U * (omega**2 * jnp.cos(a) + omega_dot * jnp.sin(a))
    fy = U * (omega**2 * jnp.sin(a) - omega_dot * jnp.cos(a))
    return force.at[x].add(fx).at[y].add(fy)
