"""Static equilibrium of the whole machine (rotor, rings, ring spins) at constant speed.

At a constant rotor speed Omega, with the unbalance left out, the run-up ODE of
:class:`rotorjax.RunUpSystem` is autonomous::

    x' = f(x; Omega) = (A_0 + Omega A_2) x + F_0 + Q vec G(P x + p Omega)

(the folded form of rotorjax.dynamics.system; the term in Omega' vanishes). Its static
equilibrium ``f(x*) = 0`` has every velocity zero, the rotor (in its reduced basis) bent
by gravity, each journal and ring where its films carry the load, and each ring
spinning at the speed where its film torques cancel.

Start: the journal loads of the linear rotor with the journals pinned (two film
bearings carry no moment, so for two bearings these are the statics of a beam on two
supports and exact), each bearing then in its own static equilibrium under its load
(:func:`rotorjax.static_equilibrium`: short-bearing load relation and torque balance),
and the rotor's reduced coordinates from the same linear solve with the journals at
those positions. That start is exact for a rigid rotor; Newton's method
(optimistix) corrects the shaft's bending. The solve is differentiable through the
implicit function theorem (optimistix's implicit adjoint, lineax solves), jit-able and
vmappable over the speed or over float parameters of the system.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Float

from rotorjax.analysis.bearing_equilibrium import static_equilibrium
from rotorjax.dynamics.system import OMEGA_REF, RunUpSystem

_TWO_PI = 2.0 * np.pi


def autonomous_field(system: RunUpSystem, x, omega):
    """``f(x; Omega)``: the run-up right-hand side at constant speed ``omega`` [rad/s],
    without unbalance (module docstring)."""
    A = system.linear_matrices
    kernel = system.film_bank.outputs(system.film_kernel_inputs(x, omega))
    return ((A[0] + omega * A[2]) @ x + system.constant_forcing
            + system.kernel_output_map @ kernel.reshape(-1))


def _pinned_statics(system: RunUpSystem, journal_pos):
    """Reduced rotor coordinates z and journal forces F [N] ((n_b, 2)) of the linear rotor
    at rest with its journals held at ``journal_pos`` [m] ((n_b, 2)) under gravity.

    Solves ``dv/dt = 0`` (the rotor rows, rotorjax.dynamics.system) together with
    ``journal_map z = journal_pos``: a square linear system in (z, F).
    """
    n, nb = system.layout.n_rotor, system.layout.n_bearings
    R = system.rotor_dynamics
    matrix = jnp.block([[R[:, :n], R[:, 4 * n:4 * n + 2 * nb]],
                        [system.journal_map, jnp.zeros((2 * nb, 2 * nb))]])
    rhs = jnp.concatenate([-system.rotor_constant, journal_pos.reshape(-1)])
    solution = jnp.linalg.solve(matrix, rhs)
    return solution[:n], solution[n:].reshape(nb, 2)


def equilibrium_guess(system: RunUpSystem, speed_hz):
    """The start of module docstring: the state of a rigid rotor in equilibrium."""
    nb = system.layout.n_bearings
    omega = _TWO_PI * speed_hz
    _, forces = _pinned_statics(system, jnp.zeros((nb, 2)))
    journals, rings, spins = [], [], []
    for i, bearing in enumerate(system.bearings):
        eq = static_equilibrium(bearing, forces[i, 1], speed_hz, gravity=system.gravity)
        journals.append(eq.journal_position)
        rings.append(eq.ring_position)
        spins.append(eq.ring_speed_ratio * omega)
    z, _ = _pinned_statics(system, jnp.stack(journals))
    L, w0 = system.length_scale, OMEGA_REF
    parts = [z, jnp.zeros_like(z), jnp.stack(rings).reshape(-1) / L, jnp.zeros(2 * nb),
             jnp.stack(spins) / w0]
    if system.layout.n_housing:
        raise ValueError("system_equilibrium: a rigid-shell system is needed "
                         "(build_system(model, 'rigid'))")
    return jnp.concatenate(parts)


class SystemEquilibrium(eqx.Module):
    """The static equilibrium of the machine at ``speed_hz``: ``state`` (the scaled
    run-up state, :class:`rotorjax.RunUpSystem`), per bearing the ring speed ratio and
    the inner and outer film eccentricities, and the Newton solve's ``residual`` (max |f|
    of the scaled state, 1/s)."""

    speed_hz: Float[Array, "..."]
    state: Float[Array, "... N"]
    ring_speed_ratio: Float[Array, "... nb"]
    eccentricity_inner: Float[Array, "... nb"]
    eccentricity_outer: Float[Array, "... nb"]
    residual: Float[Array, "..."]


def system_equilibrium(system: RunUpSystem, speed_hz, *, rtol: float = 1e-10,
                       atol: float = 1e-10, max_steps: int = 64) -> SystemEquilibrium:
    """Static equilibrium of ``system`` (``rotorjax.build_system(model)``, rigid shells) at
    constant ``speed_hz`` [Hz] > 0, without unbalance (module docstring).

    Differentiable (implicit function theorem) in the speed and the system's float
    parameters; jit and vmap. A Newton solve that does not converge raises.
    """
    speed_hz = jnp.asarray(speed_hz, dtype=float)
    omega = _TWO_PI * speed_hz

    # The start carries no derivative (Newton's root does): no tangents through its solves.
    frozen = jax.tree_util.tree_map(jax.lax.stop_gradient, (system, speed_hz))
    guess = equilibrium_guess(*frozen)
    # Each row over its largest Jacobian entry at the start (Newton's steps do not change):
    # the residual then measures the state's error, order one like the state.
    row_scale = jax.lax.stop_gradient(jnp.max(jnp.abs(
        jax.jacfwd(lambda x: autonomous_field(system, x, omega))(guess)), axis=1))
    row_scale = jnp.where(row_scale > 0, row_scale, 1.0)

    def residual(x, args):
        return autonomous_field(system, x, args) / row_scale

    solver = optx.Newton(rtol=rtol, atol=atol)
    x = optx.root_find(residual, solver, guess, args=omega, max_steps=max_steps).value
    w_ring = system.layout.split(x)["w_ring"] * OMEGA_REF
    inner, outer = system.eccentricities(x)
    return SystemEquilibrium(
        speed_hz=speed_hz, state=x, ring_speed_ratio=w_ring / omega,
        eccentricity_inner=inner, eccentricity_outer=outer,
        residual=jnp.max(jnp.abs(autonomous_field(system, x, omega))))
