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
    ring i:   m_R r_R'' = F_outer,ring - F_inner,journal - m_R g e_y
              I_R w_R'  = T_ring (inner-film drag + outer-film brake)
    housing:  M_h q_h'' + C_h q_h' + K_h q_h = S^T F_shell        (coupled only)

with J the rows of the reduction basis at the journals and S the rows of the housing
basis at the bearing shells.

The hot path: every linear operation on the state is folded, at build time, into one
matrix per subsystem acting on the scaled state (see rotorjax.dynamics.state), so
an evaluation of the right-hand side is two small matrix products plus the film
kernel. The unbalance force is linear in ``(cos phi, sin phi)``:
``f(phi, W, W') = (W^2 cos phi + W' sin phi) f(0, 1, 0) + (W^2 sin phi - W' cos phi)
f(pi/2, 1, 0)``, so two reduced force vectors carry it exactly (from
``f = U (W^2 (cos a, sin a) + W' (sin a, -cos a))``, ``a = phi + phase``, minus the
unbalance mass times its acceleration, rotorjax.model.disk, expanded with the angle
sums of ``a``).
"""

import equinox as eqx
import jax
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


def _stack_tree(items):
    """Stack a list of equal-structure pytrees along a new leading axis."""
    return jax.tree_util.tree_map(lambda *xs: jnp.stack(xs), *items)


class RunUpSystem(eqx.Module):
    """Everything the right-hand side needs, precomputed; a pytree of arrays."""

    layout: StateLayout
    rotor_dynamics: Float[Array, "n m"]
    """dv/dt = rotor_dynamics @ [z, W' z, v, W v, F_journal, a_unb, b_unb] + rotor_constant."""
    rotor_constant: Float[Array, " n"]
    journal_map: Float[Array, "nb2 n"]  # journal position [m] = journal_map @ z
    probe_map: Float[Array, "np2 n"]  # probe position [m] = probe_map @ z
    bearings: tuple
    length_scale: Float[Array, ""]
    gravity: Float[Array, ""]
    housing_dynamics: Float[Array, "nh k"] | None
    """dv_h/dt = housing_dynamics @ [z_h, v_h, F_shell] (coupled runs only)."""
    shell_map: Float[Array, "nb2 nh"] | None  # shell position [m] = shell_map @ z_h
    housing_probe_map: Float[Array, "np3 nh"] | None  # housing probe position [m] (x, y, z)

    # -- state -> physical quantities ---------------------------------------------
    def physical(self, x):
        """Positions [m], velocities [m/s] and spins [rad/s] from the scaled state ``x``."""
        b = self.layout.split(x)
        nb = self.layout.n_bearings
        L, w0 = self.length_scale, OMEGA_REF
        out = {
            "journal_pos": (self.journal_map @ b["z_rotor"]).reshape(nb, 2),
            "journal_vel": w0 * (self.journal_map @ b["v_rotor"]).reshape(nb, 2),
            "ring_pos": L * b["z_ring"],
            "ring_vel": L * w0 * b["v_ring"],
            "ring_spin": w0 * b["w_ring"],
        }
        if self.layout.n_housing:
            out["shell_pos"] = (self.shell_map @ b["z_housing"]).reshape(nb, 2)
            out["shell_vel"] = w0 * (self.shell_map @ b["v_housing"]).reshape(nb, 2)
        else:
            out["shell_pos"] = out["shell_vel"] = jnp.zeros((nb, 2))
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
        return p, _stack_tree(results)

    # -- the right-hand side --------------------------------------------------------
    def vector_field(self, t, x, profile):
        p, forces = self.bearing_forces(t, x, profile)
        b = self.layout.split(x)
        omega, domega, angle = profile.omega(t), profile.domega(t), profile.angle(t)
        c, s = jnp.cos(angle), jnp.sin(angle)
        unbalance = jnp.stack([omega**2 * c + domega * s, omega**2 * s - domega * c])
        z, v = b["z_rotor"], b["v_rotor"]
        rotor_inputs = jnp.concatenate(
            [z, domega * z, v, omega * v, forces.on_journal.reshape(-1), unbalance])
        dv = self.rotor_dynamics @ rotor_inputs + self.rotor_constant

        masses = jnp.stack([bearing.ring_mass for bearing in self.bearings])
        inertias = jnp.stack([bearing.ring_inertia for bearing in self.bearings])
        weight = jnp.stack([jnp.zeros_like(masses), -self.gravity * masses], axis=-1)
        ring_acc = (forces.on_ring + weight) / masses[:, None]
        locked = np.array([bearing.semi_floating for bearing in self.bearings])
        ring_spin_acc = jnp.where(locked, 0.0, forces.ring_torque / inertias)

        L, w0 = self.length_scale, OMEGA_REF
        parts = [
            w0 * v,
            dv,
            w0 * b["v_ring"].reshape(-1),
            ring_acc.reshape(-1) / (L * w0),
            ring_spin_acc / w0,
        ]
        if self.layout.n_housing:
            housing_inputs = jnp.concatenate(
                [b["z_housing"], b["v_housing"], forces.on_shell.reshape(-1)])
            parts += [w0 * b["v_housing"], self.housing_dynamics @ housing_inputs]
        return jnp.concatenate(parts)

    # -- sampled output channels (docs/results.md) ------------------------------------
    def channels(self, t, x, profile):
        p, forces = self.bearing_forces(t, x, profile)
        nprobe = self.probe_map.shape[0] // 2
        return {
            "speed_hz": profile.speed_hz(t),
            "rotation_angle": profile.angle(t),
            "probe_disp": (self.probe_map @ self.layout.split(x)["z_rotor"]).reshape(nprobe, 2),
            "journal_disp": p["journal_pos"],
            "ring_disp": p["ring_pos"],
            "shell_disp": p["shell_pos"],
            "ring_speed_hz": p["ring_spin"] / (2.0 * np.pi),
            "eccentricity_inner": forces.eccentricity_inner,
            "eccentricity_outer": forces.eccentricity_outer,
            "shell_force": forces.on_shell,
            "housing_probe_disp": self.housing_probe_disp(x),
        }

    def housing_probe_disp(self, x):
        """``(n_housing_probe, 3)`` housing measurement-point displacements [m] (coupled)."""
        if not self.layout.n_housing:
            return jnp.zeros((0, 3))
        return (self.housing_probe_map @ self.layout.split(x)["z_housing"]).reshape(-1, 3)

    def initial_state(self):
        """Everything centred and at rest."""
        return jnp.zeros(self.layout.size)


def _coordinate_scale(T, dof_names, length_scale):
    """Per reduced coordinate: length_scale / largest translation it causes."""
    translational = np.array([n.startswith(("x", "y")) for n in dof_names])
    peak = jnp.max(jnp.abs(T[translational]), axis=0)
    return length_scale / jnp.where(peak > 0, peak, 1.0)


def _second_order_dynamics(M, stiffness_like, damping_like, inputs, scale):
    """Scaled first-order form of M q'' = sum(-K_i q) + sum(-C_j q') + B u.

    With q = D z and q' = w0 D v: dv/dt = [-(D^-1 M^-1 K_i D)/w0 ..., -D^-1 M^-1 C_j D ...,
    D^-1 M^-1 B / w0] @ [z..., v..., u].
    """
    w0 = OMEGA_REF
    M_inv = jnp.linalg.inv(M)
    D, D_inv = scale[:, None], 1.0 / scale[:, None]
    blocks = [-(D_inv * (M_inv @ K)) * D.T / w0 for K in stiffness_like]
    blocks += [-(D_inv * (M_inv @ C)) * D.T for C in damping_like]
    blocks += [D_inv * (M_inv @ inputs) / w0]
    return jnp.concatenate(blocks, axis=1), M_inv


def build_system(model, coupling: str = "rigid") -> RunUpSystem:
    """Reduce the rotor (and take the reduced housing) of ``model``; precompute the ODE.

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
    scale = _coordinate_scale(T, names, length_scale)

    journal_rows = jnp.concatenate([_rows(names, T, b.node) for b in model.bearings])
    unbalance_basis = jnp.stack([rotor.unbalance_force(0.0, 1.0, 0.0),
                                 rotor.unbalance_force(0.5 * np.pi, 1.0, 0.0)], axis=1)
    inputs = jnp.concatenate([journal_rows.T, T.T @ unbalance_basis], axis=1)
    rotor_dynamics, M_inv = _second_order_dynamics(
        reduced.M, [reduced.K, reduced.K_acc], [reduced.C, reduced.G], inputs, scale)
    gravity_field = jnp.array([-model.gravity if n.startswith("y") else 0.0 for n in names])
    gravity_force = T.T @ (rotor.M @ gravity_field)
    rotor_constant = (M_inv @ gravity_force) / (scale * OMEGA_REF)

    housing_dynamics = shell_map = housing_probe_map = None
    n_h = 0
    if coupling == "coupled":
        housing = model.housing
        if housing is None:
            raise ValueError("coupling='coupled' needs a model with a housing")
        n_h = housing.M.shape[0]
        shell_rows = housing.shell_map.reshape(-1, n_h)
        h_scale = _coordinate_scale(shell_rows, ["x"] * shell_rows.shape[0], length_scale)
        housing_dynamics, _ = _second_order_dynamics(
            housing.M, [housing.K], [housing.C], shell_rows.T, h_scale)
        shell_map = shell_rows * h_scale[None, :]
        housing_probe_map = housing.probe_map.reshape(-1, n_h) * h_scale[None, :]

    return RunUpSystem(
        layout=StateLayout(n_rotor=T.shape[1], n_bearings=len(model.bearings), n_housing=n_h),
        rotor_dynamics=rotor_dynamics,
        rotor_constant=rotor_constant,
        journal_map=journal_rows * scale[None, :],
        probe_map=jnp.concatenate([_rows(names, T, n) for n in model.probe_nodes]) * scale[None, :],
        bearings=tuple(model.bearings),
        length_scale=length_scale,
        gravity=jnp.asarray(model.gravity, dtype=float),
        housing_dynamics=housing_dynamics,
        shell_map=shell_map,
        housing_probe_map=housing_probe_map,
    )
