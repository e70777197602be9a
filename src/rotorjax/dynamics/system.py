"""The run-up equations of motion as an ODE in independent coordinates.

``build_system(model)`` turns a :class:`rotorjax.Turbocharger` into a
:class:`RunUpSystem`: the Craig-Bampton-reduced rotor (interface = the journal nodes'
x, y, so the journal displacements are states themselves), the rings, and optionally
the reduced housing, with every constant matrix precomputed. Its
``vector_field(t, x, profile)`` is the right-hand side that diffrax integrates; no
constraint equation is left (the paper's index-2 DAE becomes an ODE because the
bearing couplings are force elements and the reduced bases are independent).

Equations (SI; see docs/conventions.md and ../shared/design/PHYSICS.md):

    rotor:    M q'' + (C + Omega G) q' + (K + Omega' K_acc) q
                  = f_unbalance(t) + f_gravity + J^T F_inner,journal
    ring i:   m_R r_R'' = F_outer,ring + (-F_inner,journal) - m_R g e_y
              I_R w_R'  = T_ring (inner-film drag + outer-film brake)
    housing:  M_h q_h'' + C_h q_h' + K_h q_h = S^T F_shell        (coupled only)

with J the rows of the reduction basis at the journals and S the rows of the housing
basis at the bearing shells.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from rotorjax.dynamics.state import StateLayout
from rotorjax.reduction.craig_bampton import craig_bampton

OMEGA_REF = 2.0 * np.pi * 1000.0  # [rad/s] velocity scale of the state (1 kHz whirl)


def _rows(dof_names, T, node, axes=("x", "y")):
    index = {name: i for i, name in enumerate(dof_names)}
    missing = [f"{a}{node}" for a in axes if f"{a}{node}" not in index]
    if missing:
        raise ValueError(f"node {node} has no DOFs {missing} in the rotor model")
    return jnp.stack([T[index[f"{a}{node}"]] for a in axes])


class RunUpSystem(eqx.Module):
    """Everything the right-hand side needs, precomputed; a pytree of arrays."""

    layout: StateLayout
    M_inv: Float[Array, "n n"]
    K: Float[Array, "n n"]
    C: Float[Array, "n n"]
    G: Float[Array, "n n"]
    K_acc: Float[Array, "n n"]
    scale: Float[Array, " n"]  # physical reduced coordinate = scale * z
    journal_rows: Float[Array, "nb 2 n"]
    probe_rows: Float[Array, "np 2 n"]
    T: Float[Array, "N n"]  # reduction basis: full rotor DOFs = T @ q
    rotor: eqx.Module  # the full rotor, for its unbalance forces
    gravity_force: Float[Array, " n"]
    bearings: tuple
    length_scale: float
    gravity: float
    housing_M_inv: Float[Array, "nh nh"] | None
    housing_K: Float[Array, "nh nh"] | None
    housing_C: Float[Array, "nh nh"] | None
    housing_scale: Float[Array, " nh"] | None
    shell_rows: Float[Array, "nb 2 nh"] | None

    # -- state <-> physical quantities ------------------------------------------------
    def physical(self, x):
        """Physical positions, velocities and spins from the scaled state ``x``."""
        b = self.layout.split(x)
        L, w0 = self.length_scale, OMEGA_REF
        out = {
            "q": self.scale * b["z_rotor"],
            "qd": self.scale * w0 * b["v_rotor"],
            "ring_pos": L * b["z_ring"],
            "ring_vel": L * w0 * b["v_ring"],
            "ring_spin": w0 * b["w_ring"],
        }
        if self.layout.n_housing:
            qh = self.housing_scale * b["z_housing"]
            qhd = self.housing_scale * w0 * b["v_housing"]
            out |= {"qh": qh, "qhd": qhd,
                    "shell_pos": self.shell_rows @ qh, "shell_vel": self.shell_rows @ qhd}
        else:
            zeros = jnp.zeros((self.layout.n_bearings, 2))
            out |= {"shell_pos": zeros, "shell_vel": zeros}
        out["journal_pos"] = self.journal_rows @ out["q"]
        out["journal_vel"] = self.journal_rows @ out["qd"]
        return out

    def bearing_forces(self, t, x, profile):
        """Film forces of every bearing at (t, x): a BearingForces with a leading bearing axis."""
        p = self.physical(x)
        omega = profile.omega(t)
        results = [
            bearing.forces(p["journal_pos"][i], p["journal_vel"][i], omega,
                           p["ring_pos"][i], p["ring_vel"][i], p["ring_spin"][i],
                           p["shell_pos"][i], p["shell_vel"][i])
            for i, bearing in enumerate(self.bearings)
        ]
        return p, jnp_stack_tree(results)

    # -- the right-hand side ----------------------------------------------------------
    def vector_field(self, t, x, profile):
        p, forces = self.bearing_forces(t, x, profile)
        omega, domega, angle = profile.omega(t), profile.domega(t), profile.angle(t)

        f = (self.T.T @ self.rotor.unbalance_force(angle, omega, domega) + self.gravity_force
             + jnp.einsum("ban,ba->n", self.journal_rows, forces.on_journal))
        q, qd = p["q"], p["qd"]
        qdd = self.M_inv @ (f - (self.C + omega * self.G) @ qd - (self.K + domega * self.K_acc) @ q)

        masses = jnp.stack([b.ring_mass for b in self.bearings])
        inertias = jnp.stack([b.ring_inertia for b in self.bearings])
        weight = jnp.stack([jnp.zeros_like(masses), -self.gravity * masses], axis=-1)
        ring_acc = (forces.on_ring + weight) / masses[:, None]
        ring_spin_acc = forces.ring_torque / inertias
        locked = jnp.array([b.semi_floating for b in self.bearings])
        ring_spin_acc = jnp.where(locked, 0.0, ring_spin_acc)

        L, w0 = self.length_scale, OMEGA_REF
        parts = [
            qd / self.scale,
            qdd / (self.scale * w0),
            p["ring_vel"].reshape(-1) / L,
            ring_acc.reshape(-1) / (L * w0),
            ring_spin_acc / w0,
        ]
        if self.layout.n_housing:
            f_h = jnp.einsum("ban,ba->n", self.shell_rows, forces.on_shell)
            qhdd = self.housing_M_inv @ (f_h - self.housing_C @ p["qhd"] - self.housing_K @ p["qh"])
            parts += [p["qhd"] / self.housing_scale, qhdd / (self.housing_scale * w0)]
        return jnp.concatenate(parts)

    # -- sampled output channels (docs/results.md) ------------------------------------
    def channels(self, t, x, profile):
        p, forces = self.bearing_forces(t, x, profile)
        return {
            "speed_hz": profile.speed_hz(t),
            "rotation_angle": profile.angle(t),
            "probe_disp": self.probe_rows @ p["q"],
            "journal_disp": p["journal_pos"],
            "ring_disp": p["ring_pos"],
            "shell_disp": p["shell_pos"],
            "ring_speed_hz": p["ring_spin"] / (2.0 * np.pi),
            "eccentricity_inner": forces.eccentricity_inner,
            "eccentricity_outer": forces.eccentricity_outer,
            "shell_force": forces.on_shell,
        }

    def initial_state(self, ring_speed_ratio: float = 0.0, omega0: float = 0.0):
        """Centred, at rest (rings spinning at ``ring_speed_ratio * omega0``)."""
        x = jnp.zeros(self.layout.size)
        s = self.layout.slices()["w_ring"]
        return x.at[s].set(ring_speed_ratio * omega0 / OMEGA_REF)


def jnp_stack_tree(items):
    """Stack a list of equal-structure pytrees along a new leading axis."""
    import jax

    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *items)


def _modal_scale(T, dof_names, length_scale):
    """Per reduced coordinate: length_scale / largest translation it causes."""
    translational = np.array([n.startswith(("x", "y")) for n in dof_names])
    peak = jnp.max(jnp.abs(T[translational]), axis=0)
    return length_scale / jnp.where(peak > 0, peak, 1.0)


def build_system(model, coupling: str = "rigid") -> RunUpSystem:
    """Reduce the rotor (and housing) of ``model`` and precompute the ODE's constants.

    ``coupling``: ``"rigid"`` (rigid bearing shells) or ``"coupled"`` (the housing
    modes are states and the outer films act between ring and shell).
    """
    if coupling not in ("rigid", "coupled"):
        raise ValueError(f"coupling must be 'rigid' or 'coupled', got {coupling!r}")
    rotor = model.rotor
    names = tuple(rotor.dof_names)
    interface = [names.index(f"{a}{b.node}") for b in model.bearings for a in ("x", "y")]
    reduced = craig_bampton(rotor, interface, model.n_modes)
    T = reduced.T
    clearances = [[b.inner.clearance, b.outer.clearance] for b in model.bearings]
    length_scale = jnp.min(jnp.array(clearances))
    scale = _modal_scale(T, names, length_scale)
    gravity_field = jnp.array([-model.gravity if n.startswith("y") else 0.0 for n in names])
    gravity_force = T.T @ (rotor.M @ gravity_field)
    housing = model.housing if coupling == "coupled" else None
    if coupling == "coupled" and housing is None:
        raise ValueError("coupling='coupled' needs a model with a housing")
    n_h = 0 if housing is None else housing.M.shape[0]
    return RunUpSystem(
        layout=StateLayout(n_rotor=T.shape[1], n_bearings=len(model.bearings), n_housing=n_h),
        M_inv=jnp.linalg.inv(reduced.M),
        K=reduced.K, C=reduced.C, G=reduced.G, K_acc=reduced.K_acc,
        scale=scale,
        journal_rows=jnp.stack([_rows(names, T, b.node) for b in model.bearings]),
        probe_rows=jnp.stack([_rows(names, T, node) for node in model.probe_nodes]),
        T=T,
        rotor=rotor,
        gravity_force=gravity_force,
        bearings=tuple(model.bearings),
        length_scale=length_scale,
        gravity=model.gravity,
        housing_M_inv=None if housing is None else jnp.linalg.inv(housing.M),
        housing_K=None if housing is None else housing.K,
        housing_C=None if housing is None else housing.C,
        housing_scale=None if housing is None else _housing_scale(housing, length_scale),
        shell_rows=None if housing is None else housing.shell_map,
    )


def _housing_scale(housing, length_scale):
    peak = jnp.max(jnp.abs(housing.shell_map.reshape(-1, housing.M.shape[0])), axis=0)
    return length_scale / jnp.where(peak > 1e-30, peak, 1.0) * 0.1
