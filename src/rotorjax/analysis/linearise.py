"""Linearised film stiffness and damping from the Jacobian of the nonlinear film force.

About a static equilibrium, a film's force on its inner member changes as
dF = -K de - C de', with e = r_a - r_b the centre offset (journal minus bore for a
plain film; journal minus ring and ring minus bore for the two films of a floating
ring bearing). K and C are 2x2 in the lab frame (x horizontal, y up) and come from
``jax.jacfwd`` of :func:`rotorjax.model.films.film_state`, so they are exact for the
nonlinear model (see Friswell et al., *Dynamics of Rotating Machines*, sec. 5.5, for
the short-bearing coefficients they must reproduce).

The ring's own dynamics (its mass, and the dependence of the inner-film force on the
ring speed) are left to the caller: the coefficients here are per film.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

from rotorjax.analysis.bearing_equilibrium import FilmEquilibrium, FloatingRingEquilibrium
from rotorjax.model.films import Film, film_state
from rotorjax.model.floating_ring import FloatingRingBearing


class FilmCoefficients(eqx.Module):
    """Lab-frame stiffness [N/m] and damping [N s/m] of one film; unpacks as ``K, C``."""

    stiffness: Float[Array, "2 2"]
    damping: Float[Array, "2 2"]

    def __iter__(self):
        return iter((self.stiffness, self.damping))


class FloatingRingCoefficients(eqx.Module):
    """Coefficients of both films of a floating ring bearing about its equilibrium.

    ``inner`` acts on the journal-ring offset, ``outer`` on the ring-bore offset.
    """

    inner: FilmCoefficients
    outer: FilmCoefficients


def _film_coefficients(film: Film, offset, spin_a, spin_b) -> FilmCoefficients:
    """K, C of ``film`` at centre offset ``offset`` [m] (members at rest), spins [rad/s]."""
    zero = jnp.zeros(2)

    def force(offset_and_rate):
        return film_state(
            film, offset_and_rate[:2], offset_and_rate[2:], spin_a, zero, zero, spin_b
        ).force

    jacobian = jax.jacfwd(force)(jnp.concatenate([offset, zero]))
    return FilmCoefficients(stiffness=-jacobian[:, :2], damping=-jacobian[:, 2:])


def linearise(
    model: Film | FloatingRingBearing, equilibrium: FilmEquilibrium | FloatingRingEquilibrium
) -> FilmCoefficients | FloatingRingCoefficients:
    """Stiffness and damping of a film, or of both films of a bearing, at ``equilibrium``.

    ``equilibrium`` is the result of :func:`static_equilibrium` for the same model.
    For a :class:`Film` the result unpacks as ``K, C = linearise(film, eq)``.
    """
    if isinstance(model, FloatingRingBearing):
        ring_spin = equilibrium.ring_omega
        return FloatingRingCoefficients(
            inner=_film_coefficients(
                model.inner,
                equilibrium.journal_position - equilibrium.ring_position,
                equilibrium.journal_omega,
                ring_spin,
            ),
            outer=_film_coefficients(model.outer, equilibrium.ring_position, ring_spin, 0.0),
        )
    if isinstance(model, Film):
        return _film_coefficients(model, equilibrium.position, equilibrium.omega, 0.0)
    raise TypeError(f"linearise: expected a Film or FloatingRingBearing, got {model!r}")
