"""Short-bearing (Ocvirk) oil film with half-Sommerfeld (Guembel) cavitation.

A film lies between an inner member ``a`` and an outer member ``b`` (journal/ring
or ring/bearing bore, see docs/conventions.md). With e = r_a - r_b the centre
offset, X = e_x / C, Y = e_y / C, the film thickness is h = C (1 - X cos th - Y sin th).
The short-bearing Reynolds equation (DuBois & Ocvirk 1953; Childs 1993, ch. 3)

    d/dz (h^3 dp/dz) = 6 mu w dh/dth + 12 mu dh/dt,    w = w_a + w_b,

with p = 0 at z = +-L/2 gives p = (3 mu / h^3)(z^2 - L^2/4)(w dh/dth + 2 dh/dt).
Guembel's condition keeps p+ = max(p, 0), a positive arc exactly pi wide, and the
force on ``a`` is F = -R int int p+ (cos th, sin th) dth dz. Its closed form in
Cartesian variables (Capone; Adiletta et al.), free of any 1/eps, is
(derived in Adiletta et al. 1996; checked against quadrature in tests/test_films.py)::

    u = w X - 2 Yd,  v = w Y + 2 Xd,  rho = sqrt(u^2 + v^2)
    s1 = 2 (X Xd + Y Yd) / rho,  s2 = -(X u + Y v) / rho,  q = 1 - eps^2
    G = (2 / sqrt q)(pi/2 + atan(s1 / sqrt q)),  V = (2 + s1 G) / q,  S = s2 / (1 - s2^2)
    F_x = -k (3 X rho V + v G + 2 u S) / q,  F_y = -k (3 Y rho V - u G + 2 v S) / q,
    k = mu R L^3 / (4 C^2).

The friction torques about each member's own centre are the Couette shear of a
full film plus the moment of the Poiseuille shear (docs/physics.md, "Friction torques")::

    T_a = 2 pi mu R^3 L (w_b - w_a) / (C sqrt q) - (C/2)(X F_y - Y F_x)
    T_b = 2 pi mu R^3 L (w_a - w_b) / (C sqrt q) - (C/2)(X F_y - Y F_x)

so that T_a + T_b = -(e x F)_z (the massless film carries no net moment).

Oil temperature (optional, ``Film.thermal``): forces and torques are linear in mu, so
a thermal film scales k and the Couette coefficient by mu(T)/mu_ref, T the film
temperature of a lumped heat balance at the members' relative spin
(rotorjax.model.film_thermal; docs/physics.md, "Oil temperature").

Special points:
- rho = 0 (pure rotation at eps = 0, standstill, exact half-frequency circular
  whirl): F = 0 there, continuously. ``1/rho`` is taken through the double-``where``
  pattern so values and gradients stay finite.
- eps >= 1 is metal contact. The kernel never returns NaN: above
  ``SATURATION_ECCENTRICITY`` the offset used in the formula is pulled smoothly
  (C^1) back inside the clearance, q_used = q_s^2 / (2 q_s - q) with
  q_s = 1 - SATURATION_ECCENTRICITY^2, so the force keeps growing steeply like a
  contact penalty (q_used -> 0 as eps -> infinity) and stays finite. Below the
  saturation eccentricity the formula is exact. Callers detect contact from the true
  eccentricity (``film_state`` reports it; see ``floating_ring.check_contact``).
"""

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from rotorjax.model.film_thermal import FilmThermal
from rotorjax.model.validation import as_float, require_positive

SATURATION_ECCENTRICITY = 0.995
"""Above this eccentricity the kernel evaluates a smoothly saturated offset (contact)."""

_Q_SATURATION = 1.0 - SATURATION_ECCENTRICITY**2
_RHO_SQ_TINY = 1e-200
"""rho^2 below this counts as the rho = 0 point (where the force vanishes)."""


class Film(eqx.Module):
    """Geometry and oil of one short-bearing film (SI units).

    ``radius`` R [m], axial ``length`` L [m], radial ``clearance`` C [m], dynamic
    ``viscosity`` mu [Pa s]. All four are float leaves: vmap over a batch of films
    or differentiate with respect to any of them.

    ``thermal`` (optional, default None: an isothermal film of constant ``viscosity``):
    a :class:`rotorjax.FilmThermal`, the oil temperature of the film from a lumped heat
    balance; ``viscosity`` is then the oil's at the reference temperature of its
    viscosity law, and the film's forces and torques take the viscosity at the film
    temperature of the current spins (:func:`film_viscosity`, docs/physics.md, "Oil
    temperature").
    """

    radius: Float[Array, "..."] = eqx.field(converter=as_float)
    length: Float[Array, "..."] = eqx.field(converter=as_float)
    clearance: Float[Array, "..."] = eqx.field(converter=as_float)
    viscosity: Float[Array, "..."] = eqx.field(converter=as_float)
    thermal: FilmThermal | None = None

    def __check_init__(self):
        for name in ("radius", "length", "clearance", "viscosity"):
            require_positive(f"Film.{name}", getattr(self, name))
        if self.thermal is not None and not isinstance(self.thermal, FilmThermal):
            raise TypeError(f"Film.thermal must be a FilmThermal or None, got "
                            f"{type(self.thermal).__name__}")

    @property
    def force_coefficient(self) -> Float[Array, "..."]:
        """k = mu R L^3 / (4 C^2) [N s]: the film force is k times a rate [1/s]
        (at ``viscosity``: for a thermal film, the reference viscosity)."""
        return self.viscosity * self.radius * self.length**3 / (4.0 * self.clearance**2)

    @property
    def couette_coefficient(self) -> Float[Array, "..."]:
        """2 pi mu R^3 L / C [N m s]: the Couette torque of the centred film per rad/s
        (at ``viscosity``: for a thermal film, the reference viscosity)."""
        return 2.0 * np.pi * self.viscosity * self.radius**3 * self.length / self.clearance


def film_temperature(film: Film, w_a, w_b) -> Float[Array, "..."]:
    """The effective oil temperature [K] of a thermal ``film`` at the spins ``w_a`` of
    its inner and ``w_b`` of its outer member [rad/s] (the lumped heat balance of
    rotorjax.model.film_thermal; broadcasts, jit/vmap/grad-able).

    For a run-up result: the inner film of bearing i at ``w_a = 2 pi speed_hz``,
    ``w_b = 2 pi ring_speed_hz[:, i]``, the outer film at ``w_a = 2 pi
    ring_speed_hz[:, i]``, ``w_b = 0`` (or :meth:`rotorjax.FloatingRingBearing.film_temperatures`).
    """
    if film.thermal is None:
        raise ValueError("film_temperature: this film has no thermal model (Film.thermal "
                         "is None: an isothermal film of constant viscosity)")
    relative = jnp.asarray(w_a, dtype=float) - jnp.asarray(w_b, dtype=float)
    return film.thermal.temperature(film.couette_coefficient, relative)


def film_viscosity(film: Film, w_a, w_b) -> Float[Array, "..."]:
    """The film's dynamic viscosity [Pa s] at the spins ``w_a``, ``w_b`` [rad/s]: the
    constant ``viscosity`` of an isothermal film, the viscosity at
    :func:`film_temperature` of a thermal one."""
    relative = jnp.asarray(w_a, dtype=float) - jnp.asarray(w_b, dtype=float)
    if film.thermal is None:
        return film.viscosity * jnp.ones_like(relative)
    return film.viscosity * film.thermal.viscosity_ratio(film.couette_coefficient, relative)


def film_coefficients(film: Film, w_a, w_b):
    """``(k, C_c)``: the force and Couette coefficients of ``film`` at the spins ``w_a``,
    ``w_b`` [rad/s]; those of ``viscosity`` for an isothermal film (no extra work), scaled
    by ``mu(T) / mu_ref`` for a thermal one."""
    if film.thermal is None:
        return film.force_coefficient, film.couette_coefficient
    relative = jnp.asarray(w_a, dtype=float) - jnp.asarray(w_b, dtype=float)
    ratio = film.thermal.viscosity_ratio(film.couette_coefficient, relative)
    return film.force_coefficient * ratio, film.couette_coefficient * ratio


class ShortBearingForce(NamedTuple):
    """Output of :func:`short_bearing_force`."""

    force_x: Array
    """Force on the inner member along x [units of k times 1/s, N for k in N s]."""
    force_y: Array
    """Force on the inner member along y."""
    inv_sqrt_q: Array
    """1 / sqrt(1 - eps^2) at the (saturated) offset used; reuse it for the torques."""
    shrink: Array
    """The contact saturation's factor on the offset (1 below it): the force sees the
    offset ``(shrink X, shrink Y)``."""


def short_bearing_force(X, Y, Xd, Yd, w, k, *, xp=jnp) -> ShortBearingForce:
    """Film force on the inner member in clearance-scaled variables (the run-up hot path).

    Args:
        X, Y: centre offset e = r_a - r_b divided by the clearance C [-].
        Xd, Yd: de/dt divided by C [1/s].
        w: effective speed w_a + w_b [rad/s].
        k: force coefficient mu R L^3 / (4 C^2) [N s] (``Film.force_coefficient``).
        xp: array namespace, ``jax.numpy`` (default) or ``numpy``; the same formula
            then runs in NumPy (used by the benchmark as the NumPy reference).

    All arguments broadcast against each other. No branch depends on values: it is
    one fused elementwise expression under jit. Formula: module docstring.
    """
    eps_sq = X * X + Y * Y
    # Contact saturation (module docstring): pull the offset back to eps_used < 1, with
    # q_used = q_s^2 / d, d = 2 q_s - 1 + eps^2, and 1 - q_used = (eps^2 - (1 - q_s)^2) / d.
    saturated = eps_sq > SATURATION_ECCENTRICITY**2
    eps_sq_hi = xp.where(saturated, eps_sq, 1.0)
    inv_d_eps_sq = 1.0 / ((2.0 * _Q_SATURATION - 1.0 + eps_sq_hi) * eps_sq_hi)
    q_used = _Q_SATURATION**2 * eps_sq_hi * inv_d_eps_sq
    shrink_sq = (eps_sq_hi - (1.0 - _Q_SATURATION) ** 2) * inv_d_eps_sq  # (1 - q_used) / eps^2
    shrink = xp.where(saturated, xp.sqrt(shrink_sq), 1.0)
    X = shrink * X
    Y = shrink * Y
    q = xp.where(saturated, q_used, 1.0 - eps_sq)

    # Written with few divisions and roots, each shared by products: a compiled step
    # costs per fused operation, and each of them that several terms share is one.
    u = w * X - 2.0 * Yd
    v = w * Y + 2.0 * Xd
    rho_sq = u * u + v * v
    regular = rho_sq > _RHO_SQ_TINY
    inv_rho = 1.0 / xp.sqrt(xp.where(regular, rho_sq, 1.0))
    rho = xp.where(regular, rho_sq * inv_rho, 0.0)
    s1 = 2.0 * (X * Xd + Y * Yd) * inv_rho
    s2 = -(X * u + Y * v) * inv_rho

    inv_sqrt_q = 1.0 / xp.sqrt(q)
    inv_q = inv_sqrt_q * inv_sqrt_q
    G = (2.0 * inv_sqrt_q) * (0.5 * np.pi + xp.arctan(s1 * inv_sqrt_q))
    V = (2.0 + s1 * G) * inv_q
    S = s2 / (1.0 - s2 * s2)
    radial = 3.0 * rho * V
    scale = -k * inv_q
    force_x = scale * (X * radial + v * G + 2.0 * u * S)
    force_y = scale * (Y * radial - u * G + 2.0 * v * S)
    return ShortBearingForce(force_x, force_y, inv_sqrt_q, shrink)


def film_torques(X, Y, force_x, force_y, inv_sqrt_q, w_a, w_b, couette_coefficient, clearance):
    """Friction torques (T_a, T_b) [N m] about each member's own centre (module docstring).

    ``X, Y`` are the true scaled offsets, ``force_*`` and ``inv_sqrt_q`` the output of
    :func:`short_bearing_force`, ``w_a, w_b`` the members' spins [rad/s]. Pure
    arithmetic, so it works on NumPy arrays as well.
    """
    pressure_moment = -0.5 * clearance * (X * force_y - Y * force_x)
    couette = couette_coefficient * (w_b - w_a) * inv_sqrt_q
    return couette + pressure_moment, pressure_moment - couette


def safe_norm(x, y):
    """sqrt(x^2 + y^2) with a finite (zero) gradient at the origin."""
    r_sq = x * x + y * y
    nonzero = r_sq > 0.0
    return jnp.where(nonzero, jnp.sqrt(jnp.where(nonzero, r_sq, 1.0)), 0.0)


class FilmResult(eqx.Module):
    """Forces and torques of one film, dimensional."""

    force: Float[Array, "... 2"]
    """Force on the inner member a [N]; the outer member b gets -force."""
    torque_a: Float[Array, "..."]
    """Friction torque about +z on a, about its own centre [N m]."""
    torque_b: Float[Array, "..."]
    """Friction torque about +z on b, about its own centre [N m]."""
    eccentricity: Float[Array, "..."]
    """True |r_a - r_b| / C (not saturated): >= 1 means contact."""


def film_state(film: Film, r_a, v_a, w_a, r_b, v_b, w_b) -> FilmResult:
    """Force and torques of ``film`` for members a (inner) and b (outer).

    Args:
        film: the film.
        r_a, v_a: position [m] and velocity [m/s] of the centre of a, shape (2,) (x, y).
        w_a: spin of a about +z [rad/s].
        r_b, v_b, w_b: the same for b.
    """
    r_a, v_a, r_b, v_b = (jnp.asarray(a, dtype=float) for a in (r_a, v_a, r_b, v_b))
    C = film.clearance
    X = (r_a[..., 0] - r_b[..., 0]) / C
    Y = (r_a[..., 1] - r_b[..., 1]) / C
    Xd = (v_a[..., 0] - v_b[..., 0]) / C
    Yd = (v_a[..., 1] - v_b[..., 1]) / C
    force_coefficient, couette_coefficient = film_coefficients(film, w_a, w_b)
    out = short_bearing_force(X, Y, Xd, Yd, w_a + w_b, force_coefficient)
    torque_a, torque_b = film_torques(
        X, Y, out.force_x, out.force_y, out.inv_sqrt_q, w_a, w_b, couette_coefficient, C
    )
    return FilmResult(
        force=jnp.stack([out.force_x, out.force_y], axis=-1),
        torque_a=torque_a,
        torque_b=torque_b,
        eccentricity=safe_norm(X, Y),
    )
