"""All oil films of a machine evaluated as one batch: the run-up's nonlinear kernel.

Each film ``j`` (the inner and the outer film of every floating ring bearing) sees six
kernel inputs ``Z_j = (X, Y, Xd, Yd, w_a, w_b)``: the centre offset of its inner member
``a`` from its outer member ``b`` over the clearance, its rate over the clearance [1/s],
and the two members' spins [rad/s]. All six are linear in the run-up state and the
rotor speed, so :class:`rotorjax.dynamics.system.RunUpSystem` keeps one matrix that
maps the state to every film's inputs. The outputs ``(F_x, F_y, T_a, T_b)`` are the
short-bearing force on ``a`` [N] and the friction torques on both members [N m]
(:func:`rotorjax.model.films.short_bearing_force`, :func:`~rotorjax.model.films.film_torques`;
with their formulas and references).

One batched evaluation fuses into a few elementwise kernels, and its Jacobian
``dG/dZ`` (``(n_films, 4, 6)``) is six forward-mode tangents of that batch: the cheap
part of the run-up Jacobian.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from rotorjax.model.films import film_torques, short_bearing_force

KERNEL_INPUTS = 6  # X, Y, Xd, Yd, w_a, w_b
KERNEL_OUTPUTS = 4  # F_x, F_y, T_a, T_b


class FilmBank(eqx.Module):
    """Stacked constants of ``n_films`` films (SI): force coefficients ``k`` [N s],
    Couette coefficients [N m s] and clearances [m]."""

    force_coefficient: Float[Array, " n_films"]
    couette_coefficient: Float[Array, " n_films"]
    clearance: Float[Array, " n_films"]

    @classmethod
    def of(cls, films):
        """The bank of a sequence of :class:`rotorjax.Film`, in that order."""
        return cls(
            force_coefficient=jnp.stack([f.force_coefficient for f in films]),
            couette_coefficient=jnp.stack([f.couette_coefficient for f in films]),
            clearance=jnp.stack([f.clearance for f in films]),
        )

    def outputs(self, Z):
        """``(n_films, 4)`` forces and torques of the ``(n_films, 6)`` kernel inputs ``Z``."""
        X, Y, Xd, Yd, w_a, w_b = (Z[:, k] for k in range(KERNEL_INPUTS))
        force = short_bearing_force(X, Y, Xd, Yd, w_a + w_b, self.force_coefficient)
        torque_a, torque_b = film_torques(X, Y, force.force_x, force.force_y, force.inv_sqrt_q,
                                          w_a, w_b, self.couette_coefficient, self.clearance)
        return jnp.stack([force.force_x, force.force_y, torque_a, torque_b], axis=1)

    def outputs_and_slopes(self, Z):
        """``(outputs, dG/dZ)``: the outputs and their ``(n_films, 4, 6)`` Jacobian.

        Films are independent, so tangent ``k`` (input ``k`` of every film at once) gives
        column ``k`` of every film's Jacobian: six tangents for the whole bank.
        """
        def along(direction):
            tangent = jnp.broadcast_to(direction, Z.shape)
            return jax.jvp(self.outputs, (Z,), (tangent,))

        tangents = jnp.eye(KERNEL_INPUTS, dtype=Z.dtype)
        value, slopes = jax.vmap(along, out_axes=(None, 0))(tangents)
        return value, jnp.moveaxis(slopes, 0, -1)
