"""Decoupled housing response: the exact modal recursion against an ODE solve."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr
from scipy.integrate import solve_ivp
from shared_models import make_housing

from rotorjax.analysis.housing_summary import decoupled_housing_response
from rotorjax.dynamics.housing_response import housing_response
from rotorjax.reduction.housing import reduce_housing

DT = 1.0 / 20_000.0
N_T = 600
C_O = 30e-6


@pytest.fixture(scope="module")
def reduced():
    return reduce_housing(make_housing(damping_ratio=0.03), cutoff_hz=4000.0)


def synthetic_forces(t):
    """Weight, a growing 1x line and a sub-synchronous whirl on both shells [N]."""
    whirl = 2 * np.pi * (300.0 * t + 0.5 * 4000.0 * t**2)  # chirp 300 -> ~420 Hz
    sub = 2 * np.pi * 140.0 * t
    fx = np.stack([3.0 * np.cos(whirl) + 1.5 * np.cos(sub), 2.0 * np.cos(whirl + 1.0)], 1)
    fy = np.stack([-2.0 + 3.0 * np.sin(whirl) + 1.5 * np.sin(sub), -3.0 + 2.0 * np.sin(whirl + 1.0)], 1)
    return np.stack([fx, fy], axis=2)  # (time, bearing, axis)


def ode_reference(reduced, forces, t):
    """solve_ivp of M q'' + C q' + K q = force_map F(t), F linear between samples.

    Integrated sample by sample (the force is smooth inside each interval), from the
    static equilibrium with the first sample.
    """
    M, C, K = (np.asarray(a) for a in (reduced.M, reduced.C, reduced.K))
    B = np.asarray(reduced.force_map).reshape(M.shape[0], -1)
    Minv = np.linalg.inv(M)
    flat = forces.reshape(len(t), -1)
    n = M.shape[0]
    y = np.concatenate([np.linalg.solve(K, B @ flat[0]), np.zeros(n)])
    q = [y[:n]]
    for k in range(len(t) - 1):
        f0, slope = flat[k], (flat[k + 1] - flat[k]) / (t[k + 1] - t[k])

        def rhs(s, y, f0=f0, slope=slope, t0=t[k]):
            f = f0 + slope * (s - t0)
            return np.concatenate([y[n:], Minv @ (B @ f - C @ y[n:] - K @ y[:n])])

        y = solve_ivp(rhs, (t[k], t[k + 1]), y, method="DOP853", rtol=1e-12, atol=1e-18).y[:, -1]
        q.append(y[:n])
    q = np.asarray(q)
    shell = np.einsum("bar,tr->tba", np.asarray(reduced.shell_map), q)
    probe = np.einsum("par,tr->tpa", np.asarray(reduced.probe_map), q)
    return shell, probe


def test_modal_recursion_equals_an_ode_solve(reduced):
    t = np.arange(N_T) * DT
    forces = synthetic_forces(t)
    response = housing_response(reduced, forces, DT, clearance_outer=C_O)
    shell, probe = ode_reference(reduced, forces, t)
    scale = np.abs(shell).max()
    np.testing.assert_allclose(np.asarray(response.shell_disp), shell, atol=1e-7 * scale)
    np.testing.assert_allclose(np.asarray(response.probe_disp), probe,
                               atol=1e-7 * np.abs(probe).max())
    np.testing.assert_allclose(np.asarray(response.shell_disp_normalised), shell / C_O,
                               atol=1e-7 * scale / C_O)
    assert np.all(np.asarray(response.shell_deformation_percent) >= 0)


def test_static_start_and_rest_start(reduced):
    t = np.arange(N_T) * DT
    weight = np.broadcast_to(np.array([[0.0, -2.0], [0.0, -3.0]]), (N_T, 2, 2))
    static = housing_response(reduced, weight, times=t, clearance_outer=C_O)
    sag = np.linalg.solve(np.asarray(reduced.K),
                          np.asarray(reduced.force_map).reshape(reduced.n_dof, -1) @ weight[0].ravel())
    expected = np.einsum("bar,r->ba", np.asarray(reduced.shell_map), sag)
    np.testing.assert_allclose(np.asarray(static.shell_disp), np.broadcast_to(expected, (N_T, 2, 2)),
                               rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    rest = housing_response(reduced, weight, times=t, clearance_outer=C_O, initial="rest")
    assert np.allclose(np.asarray(rest.shell_disp[0]), 0.0)
    assert np.abs(np.asarray(rest.shell_disp[1:]) - expected).max() > 0.1 * np.abs(expected).max()


def test_dataset_input_jit_and_grad(reduced):
    t = np.arange(N_T) * DT
    forces = synthetic_forces(t)
    data = xr.Dataset(
        {"shell_force": (("time", "bearing", "axis"), forces),
         "clearance_outer": (("bearing",), [C_O, C_O]),
         "speed_hz": (("time",), 300.0 + 4000.0 * t)},
        coords={"time": t, "bearing": ["compressor", "turbine"], "axis": ["x", "y"]},
    )
    from_data = decoupled_housing_response(reduced, data)
    direct = housing_response(reduced, forces, DT, clearance_outer=C_O)
    scale = float(jnp.abs(direct.shell_disp).max())
    np.testing.assert_allclose(from_data.shell_disp, direct.shell_disp, atol=1e-9 * scale)
    assert from_data.speed_hz is not None
    ds = from_data.to_dataset()
    assert ds["shell_disp"].dims == ("time", "bearing", "axis")
    assert ds["housing_disp"].sizes["direction"] == 3

    def energy(zeta):
        response = housing_response(eqx_replace(reduced, zeta), forces, DT, clearance_outer=C_O)
        return jnp.sum(response.shell_disp[:, 0, 0] ** 2)

    jitted = jax.jit(energy)
    assert float(jitted(0.03)) == pytest.approx(float(jnp.sum(direct.shell_disp[:, 0, 0] ** 2)),
                                                rel=1e-10)
    grad = jax.jit(jax.grad(energy))(0.03)
    h = 1e-6
    fd = (jitted(0.03 + h) - jitted(0.03 - h)) / (2 * h)
    assert float(grad) == pytest.approx(float(fd), rel=1e-5)
    assert float(grad) < 0  # more damping, less response
    # linear in the forces
    doubled = housing_response(reduced, 2.0 * forces, DT, clearance_outer=C_O)
    np.testing.assert_allclose(doubled.shell_disp, 2.0 * direct.shell_disp, rtol=1e-12,
                               atol=1e-15 * scale)


def eqx_replace(reduced, zeta):
    return eqx.tree_at(lambda r: r.damping_ratio, reduced, jnp.asarray(zeta, dtype=float))


def test_bad_input():
    housing = reduce_housing(make_housing(), n_modes=4)
    with pytest.raises(ValueError, match="shape"):
        housing_response(housing, np.zeros((10, 3, 2)), DT, clearance_outer=C_O)
    with pytest.raises(ValueError, match="clearance_outer"):
        housing_response(housing, np.zeros((10, 2, 2)), DT)
    with pytest.raises(ValueError, match="dt or times"):
        housing_response(housing, np.zeros((10, 2, 2)), clearance_outer=C_O)
    with pytest.raises(ValueError, match="uniformly"):
        housing_response(housing, np.zeros((3, 2, 2)), times=[0.0, 1e-4, 3e-4], clearance_outer=C_O)
    with pytest.raises(ValueError, match="initial"):
        housing_response(housing, np.zeros((10, 2, 2)), DT, clearance_outer=C_O, initial="warm")


def test_response_figures(reduced, tmp_path):
    t = np.arange(N_T) * DT
    response = housing_response(reduced, synthetic_forces(t), DT, clearance_outer=C_O,
                                speed_hz=300.0 + 4000.0 * t)
    fig = response.plot(tmp_path / "fig4.png")
    assert (tmp_path / "fig4.png").exists() and len(fig.axes) >= 4
    fig = response.plot(tmp_path / "fig5.png", kind="probes", window_s=0.005)
    assert (tmp_path / "fig5.png").exists()
    with pytest.raises(ValueError, match="kind"):
        response.plot(kind="rotor")


def test_hold_coefficients_match_scipy_expm_and_stay_finite_for_stiff_modes():
    import scipy.linalg

    from rotorjax.dynamics.housing_response import hold_coefficients

    omega, zeta, dt = 2 * np.pi * 800.0, 0.02, 1e-3  # omega dt = 5
    F = np.zeros((4, 4))
    F[0, 1], F[1, 0], F[1, 1], F[1, 2], F[2, 3] = 1.0, -omega**2, -2 * zeta * omega, 1.0, 1.0
    E = scipy.linalg.expm(F * dt)
    phi, gamma0, gamma1 = hold_coefficients(omega, zeta, dt)
    np.testing.assert_allclose(phi, E[:2, :2], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(gamma1, E[:2, 3] / dt, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(gamma0, E[:2, 2] - E[:2, 3] / dt, rtol=1e-9, atol=1e-15)
    # A stiff mode sampled coarsely (omega dt = 66): finite, and its static gain is exact.
    phi, gamma0, gamma1 = hold_coefficients(137_906.0, 0.02, 4.8e-4)
    assert np.all(np.isfinite(np.asarray(phi))) and np.all(np.isfinite(np.asarray(gamma0)))
    np.testing.assert_allclose(float(gamma0[0] + gamma1[0]),
                               (1 - float(phi[0, 0])) / 137_906.0**2, rtol=1e-6)
