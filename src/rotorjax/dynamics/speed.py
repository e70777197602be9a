"""Prescribed rotor speed profiles for run-up simulations.

A profile gives, at time ``t``, the spin speed ``omega`` [rad/s], the angular
acceleration ``domega`` [rad/s^2] and the rotation angle ``angle`` [rad]
(the integral of omega from t = 0). All three enter the equations of motion:
``Omega G`` (gyroscopic), ``dOmega/dt K_acc`` (angular acceleration) and the
unbalance force ``U (Omega^2 (cos, sin)(phi) + dOmega/dt (sin, -cos)(phi))``
(derivation of the unbalance force in rotorjax.model.disk).

The parameters of every profile are float64 arrays, leaves that ``jax.jit`` and
``equinox.filter_jit`` trace: run-ups and windows at another speed, ramp rate or
duration reuse the compiled solve (with Python floats, ``filter_jit`` compiled the solve
again for each value), and a profile parameter can be vmapped or differentiated.
"""

import abc

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from rotorjax.model.validation import as_float, is_concrete

TWO_PI = 2.0 * np.pi


def _as_time(value):
    """A concrete time as a Python float (the run-up driver plans segments with it)."""
    return float(value) if is_concrete(value) else value


class AbstractSpeedProfile(eqx.Module):
    """Extension point: a rotor speed prescribed as a function of time."""

    @abc.abstractmethod
    def omega(self, t) -> Float[Array, ""]:
        """Spin speed [rad/s] at time t [s]."""

    @abc.abstractmethod
    def domega(self, t) -> Float[Array, ""]:
        """Angular acceleration [rad/s^2] at time t [s]."""

    @abc.abstractmethod
    def angle(self, t) -> Float[Array, ""]:
        """Rotation angle [rad] at time t [s], zero at t = 0."""

    @property
    @abc.abstractmethod
    def t_end(self) -> float:
        """Default end time [s] of a run with this profile."""

    def speed_hz(self, t) -> Float[Array, ""]:
        return self.omega(t) / TWO_PI


class LinearRamp(AbstractSpeedProfile):
    """Speed rising linearly from ``speed_hz_start`` to ``speed_hz_end`` over ``duration`` s.

    The default is the paper's run-up: 0 -> 3500 Hz in 10 s (350 Hz/s). After
    ``duration`` the speed stays constant at ``speed_hz_end``.
    """

    speed_hz_start: Float[Array, ""] = eqx.field(default=0.0, converter=as_float)
    speed_hz_end: Float[Array, ""] = eqx.field(default=3500.0, converter=as_float)
    duration: Float[Array, ""] = eqx.field(default=10.0, converter=as_float)

    def __check_init__(self):
        if is_concrete(self.duration) and not float(self.duration) > 0:
            raise ValueError(f"LinearRamp.duration must be positive, got {float(self.duration)}")

    @property
    def rate_hz_per_s(self):
        return (self.speed_hz_end - self.speed_hz_start) / self.duration

    def omega(self, t):
        tc = jnp.clip(t, 0.0, self.duration)
        return TWO_PI * (self.speed_hz_start + self.rate_hz_per_s * tc)

    def domega(self, t):
        inside = (t >= 0.0) & (t <= self.duration)
        return jnp.where(inside, TWO_PI * self.rate_hz_per_s, 0.0)

    def angle(self, t):
        tc = jnp.clip(t, 0.0, self.duration)
        ramp = TWO_PI * (self.speed_hz_start * tc + 0.5 * self.rate_hz_per_s * tc**2)
        return ramp + TWO_PI * self.speed_hz_end * jnp.maximum(t - self.duration, 0.0)

    @property
    def t_end(self):
        return _as_time(self.duration)


class ConstantSpeed(AbstractSpeedProfile):
    """Constant rotor speed ``speed_hz`` for ``duration`` s."""

    speed_hz_value: Float[Array, ""] = eqx.field(converter=as_float)
    duration: Float[Array, ""] = eqx.field(default=1.0, converter=as_float)

    def omega(self, t):
        return TWO_PI * self.speed_hz_value * jnp.ones_like(jnp.asarray(t, dtype=float))

    def domega(self, t):
        return jnp.zeros_like(jnp.asarray(t, dtype=float))

    def angle(self, t):
        return TWO_PI * self.speed_hz_value * t

    @property
    def t_end(self):
        return _as_time(self.duration)


class TabulatedSpeed(AbstractSpeedProfile):
    """Speed interpolated linearly in a table ``(times [s], speeds_hz [Hz])``.

    Between the table points the speed is linear, so the angle (its integral) is
    piecewise quadratic and exact; the acceleration is piecewise constant.
    """

    times: Float[Array, " n"]
    speeds_hz: Float[Array, " n"]

    def __init__(self, times, speeds_hz):
        times = np.asarray(times, dtype=float)
        speeds_hz = np.asarray(speeds_hz, dtype=float)
        if times.ndim != 1 or times.shape != speeds_hz.shape or times.size < 2:
            raise ValueError("TabulatedSpeed.times and speeds_hz must be 1-D of equal length >= 2")
        if np.any(np.diff(times) <= 0):
            raise ValueError("TabulatedSpeed.times must be strictly increasing")
        if times[0] != 0.0:
            raise ValueError("TabulatedSpeed.times must start at 0")
        self.times = jnp.asarray(times)
        self.speeds_hz = jnp.asarray(speeds_hz)

    def _segment(self, t):
        k = jnp.clip(jnp.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2)
        slope = (self.speeds_hz[k + 1] - self.speeds_hz[k]) / (self.times[k + 1] - self.times[k])
        return k, slope

    def omega(self, t):
        tc = jnp.clip(t, self.times[0], self.times[-1])
        return TWO_PI * jnp.interp(tc, self.times, self.speeds_hz)

    def domega(self, t):
        _, slope = self._segment(t)
        inside = (t >= self.times[0]) & (t <= self.times[-1])
        return jnp.where(inside, TWO_PI * slope, 0.0)

    def angle(self, t):
        dt = jnp.diff(self.times)
        cumulative = jnp.concatenate(
            [jnp.zeros(1), jnp.cumsum(0.5 * (self.speeds_hz[1:] + self.speeds_hz[:-1]) * dt)]
        )
        tc = jnp.clip(t, self.times[0], self.times[-1])
        k, slope = self._segment(tc)
        tau = tc - self.times[k]
        revolutions = cumulative[k] + self.speeds_hz[k] * tau + 0.5 * slope * tau**2
        beyond = jnp.maximum(t - self.times[-1], 0.0) * self.speeds_hz[-1]
        return TWO_PI * (revolutions + beyond)

    @property
    def t_end(self):
        return float(self.times[-1])
