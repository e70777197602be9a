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
``dG/dZ`` (``(n_films, 4, 6)``) is four forward-mode tangents of that batch (the columns
of the spins follow from them exactly, :meth:`FilmBank.outputs_and_slopes`): the cheap
part of the run-up Jacobian.

Oil temperature: when any film has a thermal model (``Film.thermal``), the bank carries
a :class:`ThermalBank` and scales each film's ``k`` and Couette coefficient by
``mu(T) / mu_ref`` at its film temperature ``T(w_a - w_b)`` inside :meth:`FilmBank.outputs`
(as its outputs: all four are linear in ``mu``),
so the Jacobian's tangents include the thermal dependence. Films without one are
neutral in it (Vogel ``b = 0``: the factor is exactly 1). With no thermal film the bank
has no thermal leaves and ``outputs`` is the isothermal computation, unchanged.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from rotorjax.model.film_thermal import heat_balance_temperature
from rotorjax.model.films import film_torques, short_bearing_force
from rotorjax.model.oil_viscosity import vogel_ratio

KERNEL_INPUTS = 6  # X, Y, Xd, Yd, w_a, w_b
KERNEL_OUTPUTS = 4  # F_x, F_y, T_a, T_b


class ThermalBank(eqx.Module):
    """Stacked heat-balance constants of ``n_films`` films (rotorjax.model.film_thermal):
    the rise per squared relative spin ``theta C_c / (rho c_p Q)`` [K s^2], the inlet
    temperature [K] and the Vogel law ``b``, ``t_inf``, ``t_ref`` [K]. An isothermal film
    has rise 0 and ``b = 0`` (factor exactly 1)."""

    rise_per_speed_squared: Float[Array, " n_films"]
    inlet_temperature: Float[Array, " n_films"]
    vogel_b: Float[Array, " n_films"]
    vogel_t_inf: Float[Array, " n_films"]
    vogel_t_ref: Float[Array, " n_films"]

    @classmethod
    def of(cls, films):
        """The thermal bank of a sequence of :class:`rotorjax.Film` (some thermal)."""
        def column(thermal_value, neutral):
            return jnp.stack([jnp.asarray(neutral, dtype=float) if f.thermal is None
                              else thermal_value(f) for f in films])

        return cls(
            rise_per_speed_squared=column(
                lambda f: f.thermal.rise_per_speed_squared(f.couette_coefficient), 0.0),
            inlet_temperature=column(lambda f: f.thermal.inlet_temperature, 1.0),
            vogel_b=column(lambda f: f.thermal.viscosity_law.b, 0.0),
            vogel_t_inf=column(lambda f: f.thermal.viscosity_law.t_inf, 0.0),
            vogel_t_ref=column(lambda f: f.thermal.viscosity_law.t_ref, 1.0),
        )

    def temperature(self, w_a, w_b):
        """``(n_films,)`` film temperatures [K] at the members' spins [rad/s] (an
        isothermal film: its placeholder inlet)."""
        rise = self.rise_per_speed_squared * (w_a - w_b) ** 2
        return heat_balance_temperature(rise, self.inlet_temperature, self.vogel_b,
                                        self.vogel_t_inf, self.vogel_t_ref)

    def viscosity_ratio(self, w_a, w_b):
        """``(n_films,)`` ``mu(T) / mu_ref`` at the members' spins (isothermal: 1)."""
        return vogel_ratio(self.temperature(w_a, w_b), self.vogel_b, self.vogel_t_inf,
                           self.vogel_t_ref)


class FilmBank(eqx.Module):
    """Stacked constants of ``n_films`` films (SI): force coefficients ``k`` [N s],
    Couette coefficients [N m s] and clearances [m] (at the films' ``viscosity``), and
    ``thermal``, their heat balances (None when no film has one: isothermal)."""

    force_coefficient: Float[Array, " n_films"]
    couette_coefficient: Float[Array, " n_films"]
    clearance: Float[Array, " n_films"]
    thermal: ThermalBank | None = None

    @classmethod
    def of(cls, films):
        """The bank of a sequence of :class:`rotorjax.Film`, in that order."""
        films = tuple(films)
        thermal = (ThermalBank.of(films) if any(f.thermal is not None for f in films)
                   else None)
        return cls(
            force_coefficient=jnp.stack([f.force_coefficient for f in films]),
            couette_coefficient=jnp.stack([f.couette_coefficient for f in films]),
            clearance=jnp.stack([f.clearance for f in films]),
            thermal=thermal,
        )

    def outputs(self, Z):
        """``(n_films, 4)`` forces and torques of the ``(n_films, 6)`` kernel inputs ``Z``."""
        outputs, _ = self._isothermal(Z)
        if self.thermal is None:  # static: the isothermal bank does no thermal work
            return outputs
        # Forces and torques are linear in mu (k and the Couette coefficient, and the
        # pressure moment through the force): scaling the outputs is scaling both
        # coefficients, and compiles to much faster code than feeding the factor in.
        return outputs * self.thermal.viscosity_ratio(Z[:, 4], Z[:, 5])[:, None]

    def _isothermal(self, Z):
        """The outputs at the films' own viscosity, and the film force they came from."""
        X, Y, Xd, Yd, w_a, w_b = (Z[:, k] for k in range(KERNEL_INPUTS))
        force = short_bearing_force(X, Y, Xd, Yd, w_a + w_b, self.force_coefficient)
        torque_a, torque_b = film_torques(X, Y, force.force_x, force.force_y, force.inv_sqrt_q,
                                          w_a, w_b, self.couette_coefficient, self.clearance)
        return jnp.stack([force.force_x, force.force_y, torque_a, torque_b], axis=1), force

    def _outputs_and_spin_terms(self, Z):
        """The isothermal outputs, and what their slopes along the spins need
        (:meth:`outputs_and_slopes`): the Couette slope ``C_c / sqrt(q)`` and the offset
        the force sees, ``(shrink X, shrink Y)``."""
        outputs, force = self._isothermal(Z)
        return outputs, (self.couette_coefficient * force.inv_sqrt_q, force.shrink * Z[:, 0],
                         force.shrink * Z[:, 1])

    def temperatures(self, Z):
        """``(n_films,)`` film temperatures [K] of the kernel inputs ``Z`` (thermal banks
        only; an isothermal film of a thermal bank reports a placeholder)."""
        if self.thermal is None:
            raise ValueError("FilmBank.temperatures: no film of this bank has a thermal "
                             "model")
        return self.thermal.temperature(Z[:, 4], Z[:, 5])

    def outputs_and_slopes(self, Z):
        """``(outputs, dG/dZ)``: the outputs and their ``(n_films, 4, 6)`` Jacobian.

        Films are independent, so tangent ``k`` (input ``k`` of every film at once) gives
        column ``k`` of every film's Jacobian. Isothermal films need four tangents, along
        the offsets and their rates; the columns of the two spins follow exactly:

        - the force depends on ``Xd, Yd`` and the spins only through ``u = w X_s - 2 Yd``
          and ``v = w Y_s + 2 Xd`` (:func:`rotorjax.model.films.short_bearing_force`,
          ``w = w_a + w_b``, ``(X_s, Y_s)`` the offset after the contact saturation;
          its squeeze term ``X_s Xd + Y_s Yd = (X_s v - Y_s u) / 2``), so
          ``dF/dw = (Y_s / 2) dF/dXd - (X_s / 2) dF/dYd``; the pressure moment of the
          torques is linear in the force at a given offset and follows the same rule;
        - the Couette torque ``C_c (w_b - w_a) / sqrt(q)`` adds ``-+ C_c / sqrt(q)`` to
          ``dT_a/dw_a``, ``dT_a/dw_b`` and ``+- C_c / sqrt(q)`` to those of ``T_b``
          (:func:`rotorjax.model.films.film_torques`).

        A thermal bank (viscosity a function of the spin difference) takes six tangents.
        tests/test_oil_thermal.py checks both against ``jax.jacfwd`` of :meth:`outputs`.
        """
        if self.thermal is not None:
            (value, _), slopes = self._slopes_by_tangents(lambda z: (self.outputs(z), ()), Z,
                                                          KERNEL_INPUTS)
            return value, slopes
        (value, (couette_slope, x_s, y_s)), slopes = self._slopes_by_tangents(
            self._outputs_and_spin_terms, Z, 4)
        along_spin_sum = 0.5 * (y_s[:, None] * slopes[:, :, 2] - x_s[:, None] * slopes[:, :, 3])
        couette = couette_slope[:, None] * jnp.array([0.0, 0.0, -1.0, 1.0], dtype=Z.dtype)
        spins = jnp.stack([along_spin_sum + couette, along_spin_sum - couette], axis=-1)
        return value, jnp.concatenate([slopes, spins], axis=-1)

    @staticmethod
    def _slopes_by_tangents(function, Z, count):
        """``(function(Z), slopes)`` for ``function(Z) = (outputs, aux)``: the tangents of
        ``outputs`` along the first ``count`` kernel inputs of every film at once,
        ``(n_films, 4, count)``."""
        def along(direction):
            primal, (tangent, _) = jax.jvp(function, (Z,),
                                           (jnp.broadcast_to(direction, Z.shape),))
            return primal, tangent

        directions = jnp.eye(KERNEL_INPUTS, dtype=Z.dtype)[:count]
        value, slopes = jax.vmap(along, out_axes=(None, 0))(directions)
        return value, jnp.moveaxis(slopes, 0, -1)
