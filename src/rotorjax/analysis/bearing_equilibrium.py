"""Static equilibrium of a film or of a floating ring bearing under a static load.

Static short-bearing relations (Xd = Yd = 0 in rotorjax.model.films;
Childs 1993, ch. 3): the load capacity W = k |w| eps sqrt(pi^2 q + 16 eps^2)
/ q^2 with k = mu R L^3 / (4 C^2), q = 1 - eps^2, and the attitude angle between the load
line and the eccentricity, tan(phi) = pi sqrt(q) / (4 eps), the eccentricity leading the
load by phi in the spin direction. In the variable s = eps / sqrt(q) (eps = s / sqrt(1 + s^2))
the load relation becomes

    W / (k |w|) = s (1 + s^2) sqrt(pi^2 + 16 s^2),    tan(phi) = pi / (4 s),

whose right-hand side is a product of positive, increasing, convex functions of s >= 0:
Newton's method started above the root converges monotonically. Frames: x horizontal,
y up; ``load`` [N] > 0 is a downward (-y) force on the journal (its weight share).

For a floating ring bearing the journal load passes through the inner film, and load
plus ring weight through the outer film; the ring spins at the speed where the film
torques on it cancel. For a trial ring speed ratio both films are put in static
equilibrium by the relation above, the ring torque is taken from the film kernel at
those positions, and the ratio is found by bisection on (0, 1], where that torque
changes sign (guaranteed convergence, ~45 cheap iterations). Implicit differentiation
(optimistix) makes both solves differentiable with respect to every float parameter;
both jit and vmap.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jaxtyping import Array, Float

from rotorjax.model.films import Film
from rotorjax.model.floating_ring import FloatingRingBearing
from rotorjax.model.turbocharger import GRAVITY

"""Standard acceleration of gravity [m/s^2] (CGPM 1901), for the ring weight."""

_TWO_PI = 2.0 * np.pi


class FilmEquilibrium(eqx.Module):
    """Static equilibrium of a journal in one film (bore fixed, not rotating)."""

    eccentricity: Float[Array, "..."]
    """|e| / C [-]."""
    attitude_angle: Float[Array, "..."]
    """Angle between load line and eccentricity [rad], in [0, pi/2]."""
    position: Float[Array, "... 2"]
    """Journal centre relative to the bore centre, lab frame (x, y) [m]."""
    omega: Float[Array, "..."]
    """Journal spin [rad/s] (the film's effective speed)."""
    load: Float[Array, "..."]
    """Static load [N], > 0 downward."""


class FloatingRingEquilibrium(eqx.Module):
    """Static equilibrium of a journal and its floating ring (shell fixed at the origin)."""

    journal_position: Float[Array, "... 2"]
    """Journal centre relative to the bore centre [m]."""
    ring_position: Float[Array, "... 2"]
    """Ring centre relative to the bore centre [m]."""
    eccentricity_inner: Float[Array, "..."]
    eccentricity_outer: Float[Array, "..."]
    attitude_angle_inner: Float[Array, "..."]
    """[rad] between the inner-film load line and the journal-ring offset."""
    attitude_angle_outer: Float[Array, "..."]
    """[rad] between the outer-film load line and the ring-bore offset."""
    ring_speed_ratio: Float[Array, "..."]
    """w_R / w_J at equilibrium."""
    journal_omega: Float[Array, "..."]
    """Journal spin w_J [rad/s]."""
    load: Float[Array, "..."]
    """Static journal load [N], > 0 downward (the ring weight comes on top in the outer film)."""

    @property
    def ring_omega(self) -> Float[Array, "..."]:
        """Ring spin w_R [rad/s]."""
        return self.ring_speed_ratio * self.journal_omega


def _load_function(s):
    """W / (k |w|) as a function of s = eps / sqrt(1 - eps^2) (module docstring)."""
    return s * (1.0 + s * s) * jnp.sqrt(np.pi**2 + 16.0 * s * s)


def _initial_s(t):
    """A start above the root of _load_function(s) = t, which exceeds both pi s and 4 s^4."""
    return jax.lax.stop_gradient(jnp.minimum(t / np.pi, (t / 4.0) ** 0.25))


def _eccentricity(s):
    return s / jnp.sqrt(1.0 + s * s)


def _attitude_angle(s):
    return jnp.arctan2(np.pi, 4.0 * s)


def _offset(clearance, s, downward_load, omega):
    """Film offset e (2,) [m]: eps C along the load direction turned by phi with the spin."""
    turn = jnp.sign(omega) * _attitude_angle(s)
    down = jnp.sign(downward_load)
    # load direction (0, -down) rotated by `turn` about +z
    direction = jnp.stack([down * jnp.sin(turn), -down * jnp.cos(turn)], axis=-1)
    return (clearance * _eccentricity(s))[..., None] * direction


def _check_spinning(speed_hz, what):
    if isinstance(speed_hz, jax.core.Tracer):
        return
    if np.any(np.asarray(speed_hz) == 0.0):
        raise ValueError(f"static_equilibrium: {what} at zero speed carries no static load")


def _solve_s(target, rtol, atol, max_steps):
    """Root s >= 0 of _load_function(s) = target (monotone Newton from above)."""
    scale = jnp.where(target > 0.0, target, 1.0)

    def residual(s, args):
        return (_load_function(s) - target) / scale

    solver = optx.Newton(rtol=rtol, atol=atol)
    return optx.root_find(residual, solver, _initial_s(target), max_steps=max_steps).value


def _film_equilibrium(film: Film, load, speed_hz, rtol, atol, max_steps) -> FilmEquilibrium:
    _check_spinning(speed_hz, "a film")
    load = jnp.asarray(load, dtype=float)
    omega = _TWO_PI * jnp.asarray(speed_hz, dtype=float)
    target = jnp.abs(load) / (film.force_coefficient * jnp.abs(omega))
    s = _solve_s(target, rtol, atol, max_steps)
    return FilmEquilibrium(
        eccentricity=_eccentricity(s),
        attitude_angle=_attitude_angle(s),
        position=_offset(film.clearance, s, load, omega),
        omega=omega,
        load=load,
    )


_SMALLEST_RING_SPEED_RATIO = 1e-9
"""Lower end of the bracket for the ring speed ratio (the ring torque is > 0 there)."""


def _ring_equilibrium(
    bearing: FloatingRingBearing, load, speed_hz, gravity, rtol, atol, max_steps
) -> FloatingRingEquilibrium:
    if bearing.semi_floating:
        raise ValueError(
            "static_equilibrium: a semi-floating ring does not spin, so its outer film "
            "(a squeeze-film damper) carries no static load; the ring position is undefined"
        )
    _check_spinning(speed_hz, "a floating ring bearing")
    load = jnp.asarray(load, dtype=float)
    omega = _TWO_PI * jnp.asarray(speed_hz, dtype=float)
    ring_load = load + bearing.ring_mass * gravity
    k_inner = bearing.inner.force_coefficient * jnp.abs(omega)
    k_outer = bearing.outer.force_coefficient * jnp.abs(omega)
    torque_scale = bearing.inner.couette_coefficient * jnp.abs(omega)

    def films_at(ratio):
        """Both films in static equilibrium for a given ring speed ratio."""
        s_inner = _solve_s(jnp.abs(load) / (k_inner * (1.0 + ratio)), rtol, atol, max_steps)
        s_outer = _solve_s(jnp.abs(ring_load) / (k_outer * ratio), rtol, atol, max_steps)
        ring = _offset(bearing.outer.clearance, s_outer, ring_load, ratio * omega)
        journal = ring + _offset(bearing.inner.clearance, s_inner, load, (1.0 + ratio) * omega)
        return s_inner, s_outer, journal, ring

    def ring_torque(ratio, args):
        _, _, journal, ring = films_at(ratio)
        zero = jnp.zeros(2)
        forces = bearing.forces(journal, zero, omega, ring, zero, ratio * omega)
        return forces.ring_torque / torque_scale

    # The ring torque falls with the ratio and is < 0 at ratio 1 (no inner drag left).
    # Unless the load is so heavy that the pressure moments beat the inner drag even on
    # a ring at rest, it is > 0 as the ratio -> 0 and bisection brackets the root.
    start = eqx.error_if(
        jax.lax.stop_gradient(bearing.centred_ring_speed_ratio),
        jax.lax.stop_gradient(ring_torque(_SMALLEST_RING_SPEED_RATIO, None)) <= 0.0,
        "static_equilibrium: the inner film cannot drive the ring at this load and speed "
        "(the films are near contact); no spinning equilibrium exists",
    )
    solution = optx.root_find(
        ring_torque,
        optx.Bisection(rtol=rtol, atol=atol, flip=True),
        start,
        options={"lower": _SMALLEST_RING_SPEED_RATIO, "upper": 1.0},
        max_steps=4 * max_steps,
    )
    ratio = solution.value
    s_inner, s_outer, journal, ring = films_at(ratio)
    return FloatingRingEquilibrium(
        journal_position=journal,
        ring_position=ring,
        eccentricity_inner=_eccentricity(s_inner),
        eccentricity_outer=_eccentricity(s_outer),
        attitude_angle_inner=_attitude_angle(s_inner),
        attitude_angle_outer=_attitude_angle(s_outer),
        ring_speed_ratio=ratio,
        journal_omega=omega,
        load=load,
    )


def static_equilibrium(
    model: Film | FloatingRingBearing,
    load,
    speed_hz,
    *,
    gravity: float = GRAVITY,
    rtol: float = 1e-12,
    atol: float = 1e-12,
    max_steps: int = 64,
) -> FilmEquilibrium | FloatingRingEquilibrium:
    """Static equilibrium of a journal at ``speed_hz`` [rev/s] under ``load`` [N] (> 0: -y).

    For a :class:`Film` (bore fixed): eccentricity, attitude angle and journal position.
    For a :class:`FloatingRingBearing` (bore fixed): journal and ring positions, both
    eccentricities and attitude angles and the ring speed ratio; the ring weight
    ``ring_mass * gravity`` adds to the outer-film load (``gravity=0`` leaves it out).
    ``rtol``/``atol`` are the Newton tolerances (dimensionless residuals). A solve that
    does not converge raises (optimistix ``throw=True``).
    """
    if isinstance(model, FloatingRingBearing):
        return _ring_equilibrium(model, load, speed_hz, gravity, rtol, atol, max_steps)
    if isinstance(model, Film):
        return _film_equilibrium(model, load, speed_hz, rtol, atol, max_steps)
    raise TypeError(f"static_equilibrium: expected a Film or FloatingRingBearing, got {model!r}")
