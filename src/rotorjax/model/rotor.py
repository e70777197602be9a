"""Rotor: a shaft with rigid wheels, lumped masses and unbalances; assembled matrices.

Equation of motion (docs/conventions.md):

    M q'' + (C + Omega G) q' + (K + dOmega/dt K_acc) q = f(t).

Angular-acceleration matrix. Every body of polar inertia ``Ip`` (wheel, or shaft
section ``rho J dz``) whose axis is tilted to ``n = (rot_y, -rot_x, 1)`` carries the
angular momentum ``Ip Omega n``. With the accelerating torque about the bearing axis z,
its moment ``d/dt (Ip Omega n_perp) = Ip Omega n_perp' + Ip dOmega/dt n_perp`` gives
both terms with the same matrix: ``G`` (gyroscopic couple, Friswell et al. 2010,
pp. 156-157 for the disk) and ``K_acc = G``. ROSS's ``Kdt`` keeps only one of the two
entries (the Lagrangian of one Euler-angle sequence); a torque along the tilted axis
would cancel the term. The choice is immaterial for a turbocharger run-up: relative to
``Omega G`` the term is ``dOmega/dt / (Omega omega_whirl)``, below 1e-3 above 10 Hz
at 350 Hz/s.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from rotorjax.model.disk import Disk, PointMass, Unbalance, unbalance_force
from rotorjax.model.shaft import DOF_PER_NODE, Shaft
from rotorjax.model.structure import LinearStructure
from rotorjax.model.validation import as_float, require_node, require_nonnegative

_NODE_DOF_NAMES = ("x", "y", "rx", "ry")


class Rotor(eqx.Module):
    """Shaft plus ``disks``, ``point_masses`` and ``unbalances``; optional damping.

    ``C = damping_alpha M + damping_beta K`` (Rayleigh damping of the rotor itself;
    bearings add their own). Provides the LinearStructure interface (``M, K, C, G,
    K_acc, dof_names``) as properties rebuilt from the parameters, so transforms over
    any float leaf (a diameter, a disk mass) act on the matrices.
    """

    shaft: Shaft
    disks: tuple[Disk, ...] = eqx.field(default=(), converter=tuple)
    point_masses: tuple[PointMass, ...] = eqx.field(default=(), converter=tuple)
    unbalances: tuple[Unbalance, ...] = eqx.field(default=(), converter=tuple)
    damping_alpha: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    damping_beta: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)

    def __check_init__(self):
        n_nodes = self.shaft.n_nodes
        for group in ("disks", "point_masses", "unbalances"):
            for k, item in enumerate(getattr(self, group)):
                require_node(f"Rotor.{group}[{k}].node", item.node, n_nodes)
        require_nonnegative("Rotor.damping_alpha", self.damping_alpha)
        require_nonnegative("Rotor.damping_beta", self.damping_beta)

    @property
    def n_nodes(self) -> int:
        return self.shaft.n_nodes

    @property
    def n_dof(self) -> int:
        return self.shaft.n_dof

    @property
    def dof_names(self) -> tuple[str, ...]:
        """``("x0", "y0", "rx0", "ry0", "x1", ...)``."""
        return tuple(f"{d}{i}" for i in range(self.n_nodes) for d in _NODE_DOF_NAMES)

    def node_dofs(self, node: int) -> tuple[int, int, int, int]:
        """Global indices of ``(x, y, rot_x, rot_y)`` of ``node``."""
        require_node("node", node, self.n_nodes)
        return tuple(DOF_PER_NODE * node + k for k in range(DOF_PER_NODE))

    @property
    def mass(self) -> Float[Array, ""]:
        """Total mass [kg]."""
        lumped = sum(d.mass for d in self.disks) + sum(p.mass for p in self.point_masses)
        return self.shaft.mass + lumped

    @property
    def M(self) -> Float[Array, "n n"]:
        """Shaft mass matrix plus disk and point masses on x, y and ``Id`` on rot_x, rot_y."""
        bodies = self.disks + self.point_masses
        if not bodies:
            return self.shaft.M
        x = np.array([DOF_PER_NODE * b.node for b in bodies])
        mass = jnp.stack([b.mass for b in bodies])
        lumped = jnp.zeros(self.n_dof).at[x].add(mass).at[x + 1].add(mass)
        if self.disks:
            rx = np.array([DOF_PER_NODE * d.node + 2 for d in self.disks])
            Id = jnp.stack([d.Id for d in self.disks])
            lumped = lumped.at[rx].add(Id).at[rx + 1].add(Id)
        return self.shaft.M + jnp.diag(lumped)

    @property
    def K(self) -> Float[Array, "n n"]:
        return self.shaft.K

    @property
    def C(self) -> Float[Array, "n n"]:
        return self.damping_alpha * self.M + self.damping_beta * self.K

    @property
    def G(self) -> Float[Array, "n n"]:
        """Gyroscopic matrix per unit spin [rad/s]: shaft sections plus ``Ip`` of the disks."""
        G = self.shaft.G
        if not self.disks:
            return G
        rx = np.array([DOF_PER_NODE * d.node + 2 for d in self.disks])
        Ip = jnp.stack([d.Ip for d in self.disks])
        return G.at[rx, rx + 1].add(Ip).at[rx + 1, rx].add(-Ip)

    @property
    def K_acc(self) -> Float[Array, "n n"]:
        """Angular-acceleration matrix; equal to ``G`` (see the module docstring)."""
        return self.G

    def unbalance_force(self, angle, omega, omega_dot) -> Float[Array, " n"]:
        """Force of the unbalances at rotor angle ``angle`` [rad], speed and acceleration.

        ``f_x = U (omega^2 cos(a) + omega_dot sin(a))``,
        ``f_y = U (omega^2 sin(a) - omega_dot cos(a))`` with ``a = angle + phase``:
        minus the unbalance mass times its acceleration
        (:func:`rotorjax.model.disk.unbalance_force`, derived in rotorjax.model.disk).
        """
        return unbalance_force(self.unbalances, self.dof_names, angle, omega, omega_dot)

    @staticmethod
    def from_matrices(M, K, G=None, C=None, K_acc=None, dof_names=None,
                      unbalances=()) -> LinearStructure:
        """A rotor given by its matrices (a Jeffcott model, an FE export).

        Missing ``G``/``C`` are zero; a missing ``K_acc`` is ``G``, as for the FE rotor.
        ``unbalances`` sit on nodes whose DOFs are named ``x{node}``, ``y{node}`` in
        ``dof_names`` (any number of DOFs per node otherwise); the result runs through
        ``build_system``/``run_up`` as the rotor of a :class:`rotorjax.Turbocharger`
        whose bearing and probe nodes have such x, y DOFs too. Gravity acts on the DOFs
        whose names start with ``y`` (through ``M``).
        """
        K_acc = G if K_acc is None else K_acc
        return LinearStructure.from_matrices(M, K, C=C, G=G, K_acc=K_acc, dof_names=dof_names,
                                             unbalances=unbalances)
