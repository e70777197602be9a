"""Decoupled (sequential) housing response: recorded shell forces drive the linear housing.

The paper's Sec. 3.1.2: the oil-film forces of a rigid-shell run-up act on the bearing
shells of the housing alone. The reduced housing is linear with classical damping, so
in its modal form (:meth:`rotorjax.reduction.housing.ReducedHousing.modes`) each mode is one
damped oscillator

    eta'' + 2 zeta w eta' + w^2 eta = p(t),   p = sum_(b, a) gain[b, a] F[b, a](t),

and with the force taken piecewise linear between samples (first-order hold) the
state ``x = (eta, eta')`` propagates *exactly* from sample to sample:

    x_(k+1) = Phi x_k + Gamma_0 p_k + Gamma_1 p_(k+1).

``Phi = exp(A h)`` and the hold integrals come from one matrix exponential of an
augmented matrix (Van Loan, "Computing integrals involving the matrix exponential",
IEEE Trans. Autom. Control 23, 1978, Theorem 1; the triangle-hold equivalent of
Franklin, Powell and Workman, *Digital Control of Dynamic Systems*, 3rd ed., 1998,
Sec. 6.3.2). This is the "piecewise exact" method of Chopra, *Dynamics of Structures*,
4th ed., 2012, Sec. 5.2, extended from piecewise constant slopes of the force to
linear interpolation, with no step-size limit: no ODE solver is involved. The
recursion is a ``jax.lax.scan`` over the samples, jit-compiled and differentiable with
respect to the housing (frequencies, damping, mode shapes) and the forces.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr
from jaxtyping import Array, Float

from rotorjax.model.validation import is_concrete, sample_step

DIRECTIONS = ("x", "y", "z")
INITIAL_STATES = ("static", "rest")


def hold_coefficients(omega, damping_ratio, dt):
    """``(Phi (2, 2), Gamma_0 (2,), Gamma_1 (2,))`` of one mode for a first-order hold.

    With ``A = [[0, 1], [-w^2, -2 zeta w]]``, ``b = (0, 1)``, the augmented system
    ``z = (x, p, s)``, ``p' = s``, ``s' = 0`` has ``exp(F h) = [[Phi, G_a, G_b], ...]``
    with ``G_a = int_0^h e^(A tau) b dtau``, ``G_b = int_0^h e^(A (h - tau)) b tau dtau``,
    so ``Gamma_0 = G_a - G_b / h`` and ``Gamma_1 = G_b / h`` (Van Loan 1978).
    """
    # Balanced by S = diag(w, 1, 1, 1) (E = S^-1 expm(S F S^-1 h) S): the entry w^2
    # of F would otherwise make expm fail (NaN) for stiff modes with w h >~ 20.
    F = jnp.zeros((4, 4))
    F = F.at[0, 1].set(omega)
    F = F.at[1, 0].set(-omega)
    F = F.at[1, 1].set(-2.0 * damping_ratio * omega)
    F = F.at[1, 2].set(1.0)
    F = F.at[2, 3].set(1.0)
    S = jnp.stack([omega, 1.0, 1.0, 1.0])
    E = jax.scipy.linalg.expm(F * dt) * S[None, :] / S[:, None]
    g_a, g_b = E[:2, 2], E[:2, 3]
    return E[:2, :2], g_a - g_b / dt, g_b / dt


@eqx.filter_jit
def modal_response(modes, forces, dt, static_start=True):
    """Shell and probe displacements ``(n_t, n_b, 2)``, ``(n_t, n_p, 3)`` of one record.

    ``modes``: :class:`rotorjax.model.housing.HousingModes`; ``forces``
    ``(n_t, n_bearing, 2)`` [N], uniformly sampled with step ``dt`` [s]. The first
    sample starts at rest or, with ``static_start``, in static equilibrium with the
    first force sample (``eta = p_0 / w^2``), so a constant load (the rotor's weight)
    starts no transient.
    """
    p = jnp.einsum("bam,tba->tm", modes.shell_gain, forces)
    Phi, G0, G1 = jax.vmap(hold_coefficients, in_axes=(0, 0, None))(
        modes.omega, modes.damping_ratio, dt
    )
    eta0 = jnp.where(static_start, p[0] / modes.omega**2, 0.0)
    x0 = jnp.stack([eta0, jnp.zeros_like(eta0)], axis=1)

    def outputs(eta):
        return modes.shell_gain @ eta, modes.probe_gain @ eta

    def step(x, p_pair):
        p_now, p_next = p_pair
        x_next = jnp.einsum("mij,mj->mi", Phi, x) + G0 * p_now[:, None] + G1 * p_next[:, None]
        return x_next, outputs(x_next[:, 0])

    _, (shell, probe) = jax.lax.scan(step, x0, (p[:-1], p[1:]), unroll=4)
    shell0, probe0 = outputs(x0[:, 0])
    return (jnp.concatenate([shell0[None], shell]), jnp.concatenate([probe0[None], probe]))


class HousingResponse(eqx.Module):
    """Housing displacements over a record [m] and the outer clearances for normalising.

    ``shell_disp`` ``(time, bearing, axis)``: the bearing-shell centres in x, y;
    ``probe_disp`` ``(time, probe, direction)``: the measurement points in x, y, z;
    ``clearance_outer`` ``(bearing,)`` C_o; ``speed_hz`` the rotor speed (or None).
    """

    time: Float[Array, " n_t"]
    shell_disp: Float[Array, "n_t n_bearing 2"]
    probe_disp: Float[Array, "n_t n_probe 3"]
    clearance_outer: Float[Array, " n_bearing"]
    speed_hz: Float[Array, " n_t"] | None
    bearing_names: tuple[str, ...] = eqx.field(static=True)
    probe_names: tuple[str, ...] = eqx.field(static=True)

    @property
    def shell_disp_normalised(self):
        """Shell displacements divided by each bearing's C_o (the paper's Fig. 4)."""
        return self.shell_disp / self.clearance_outer[None, :, None]

    @property
    def probe_disp_normalised(self):
        """Probe displacements divided by the mean C_o (the paper's Fig. 5)."""
        return self.probe_disp / jnp.mean(self.clearance_outer)

    @property
    def shell_deformation_percent(self):
        """``100 |(x, y)| / C_o`` of each shell: the deformation in % of the clearance."""
        return 100.0 * jnp.linalg.norm(self.shell_disp_normalised, axis=-1)

    def to_dataset(self) -> xr.Dataset:
        """An ``xarray.Dataset``: ``shell_disp`` (time, bearing, axis) as in docs/results.md,
        ``housing_disp`` (time, point, direction), ``clearance_outer``, ``speed_hz``."""
        data = {
            "shell_disp": (("time", "bearing", "axis"), np.asarray(self.shell_disp)),
            "housing_disp": (("time", "point", "direction"), np.asarray(self.probe_disp)),
            "clearance_outer": (("bearing",), np.asarray(self.clearance_outer)),
        }
        if self.speed_hz is not None:
            data["speed_hz"] = (("time",), np.asarray(self.speed_hz))
        coords = {"time": np.asarray(self.time), "bearing": list(self.bearing_names),
                  "axis": ["x", "y"], "point": list(self.probe_names),
                  "direction": list(DIRECTIONS)}
        return xr.Dataset(data, coords=coords, attrs={"units": "m"})

    def plot(self, path_or_figure=None, *, kind="shells", **kwargs):
        """The paper's Fig. 4 (``kind="shells"``) or Fig. 5 (``kind="probes"``).

        See :func:`rotorjax.plots.housing.plot_housing_response`.
        """
        from rotorjax.plots.housing import plot_housing_response

        return plot_housing_response(self, path_or_figure, kind=kind, **kwargs)


def _sampling(forces, dt, times):
    """(times, dt) of uniformly sampled forces from ``dt`` or ``times``."""
    if times is not None:
        times = jnp.asarray(times, dtype=float)
        dt = sample_step(np.asarray(times)) if is_concrete(times) else times[1] - times[0]
    elif dt is None:
        raise ValueError("housing_response: give dt or times")
    else:
        times = jnp.arange(forces.shape[0]) * dt
    return times, dt


def housing_response(reduced_housing, shell_forces, dt=None, *, times=None,
                     clearance_outer=None, speed_hz=None, initial="static") -> HousingResponse:
    """Drive ``reduced_housing`` with recorded shell forces; see the module docstring.

    ``shell_forces``: an array ``(time, bearing, axis)`` [N] of the outer film's force
    ON each bearing shell (of a run-up result:
    :func:`rotorjax.analysis.housing_summary.decoupled_housing_response`). Sampling:
    ``dt`` or ``times`` (uniform). ``clearance_outer`` C_o, a scalar or one per bearing.
    ``initial``: ``"static"`` (equilibrium with the first force sample) or ``"rest"``.
    jit-able and differentiable with respect to the housing and the forces.
    """
    if initial not in INITIAL_STATES:
        raise ValueError(f"initial: {initial!r}, expected one of {INITIAL_STATES}")
    forces = jnp.asarray(shell_forces, dtype=float)
    if forces.ndim != 3:
        raise ValueError(f"shell_forces: shape {forces.shape}, expected (n_time, bearing, 2)")
    times, dt = _sampling(forces, dt, times)
    if clearance_outer is None:
        raise ValueError("housing_response: clearance_outer (C_o) is needed to normalise")
    n_bearing = len(reduced_housing.bearing_names)
    if forces.ndim != 3 or forces.shape[1:] != (n_bearing, 2) or forces.shape[0] < 2:
        raise ValueError(f"shell_forces: shape {forces.shape}, expected (n_time >= 2, "
                         f"{n_bearing}, 2)")
    if times.shape != forces.shape[:1]:
        raise ValueError(f"times: {times.shape[0]} samples for {forces.shape[0]} force samples")
    clearance = jnp.broadcast_to(jnp.asarray(clearance_outer, dtype=float), (n_bearing,))
    shell, probe = modal_response(reduced_housing.modes(), forces, dt, initial == "static")
    return HousingResponse(
        time=times,
        shell_disp=shell,
        probe_disp=probe,
        clearance_outer=clearance,
        speed_hz=None if speed_hz is None else jnp.asarray(speed_hz, dtype=float),
        bearing_names=reduced_housing.bearing_names,
        probe_names=reduced_housing.probe_names,
    )
