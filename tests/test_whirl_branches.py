"""Harmonic-balance whirl branches (rotorjax.analysis.whirl_branches).

Check case: the rigid rotor of tests/test_stability_map.py (a 1 kg point mass in a
floating ring bearing whose ring is held nearly fixed). Checks that could fail:

- the branch leaves the Hopf point at its speed and whirl frequency, and the Hopf
  bifurcation's side decides the stability of the small cycles (Hill's method): stable
  where the branch leaves towards the unstable equilibria (supercritical), unstable
  otherwise;
- ``whirl_orbit`` (fixed speed, optimistix Newton, jit) returns the branch's cycle,
  which also balances on a 4x finer sampling of the period, and its derivative in the
  speed (implicit function theorem) matches a central difference.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotorjax as rj
from rotorjax.analysis.whirl_branches import _residual, whirl_branches, whirl_orbit


def _model(gravity):
    inner = rj.Film(radius=0.01, length=0.01, clearance=50e-6, viscosity=0.01)
    outer = rj.Film(radius=0.01, length=0.05, clearance=1e-6, viscosity=0.1)
    bearing = rj.FloatingRingBearing(node=0, inner=inner, outer=outer, ring_mass=0.01,
                                     ring_inertia=1e-3)
    rotor = rj.Rotor.from_matrices(np.eye(2), np.zeros((2, 2)), dof_names=("x0", "y0"))
    return rj.Turbocharger(rotor=rotor, bearings=(bearing,), bearing_names=("bearing",),
                           probe_nodes=(0,), probe_names=("journal",), n_modes=0,
                           gravity=gravity)


@pytest.fixture(scope="module")
def branches():
    return whirl_branches(_model(9.81), speed_range_hz=(20.0, 2000.0), n_speeds=24, step=0.1,
                          max_points=24)


def test_branch_starts_at_the_hopf_point(branches):
    assert len(branches.branches) == 1
    branch = branches.branches[0]
    hopf = branch.hopf
    assert branch.speed_hz[0] == pytest.approx(hopf.speed_hz, rel=1e-3)
    assert branch.frequency_hz[0] == pytest.approx(hopf.frequency_hz, rel=1e-3)
    # exchange of stability: small cycles on the unstable side of the equilibrium
    # (supercritical, above the Hopf speed) are stable, on its stable side unstable
    supercritical = branch.speed_hz[3] > hopf.speed_hz
    assert np.all(branch.stable[1:4] == supercritical)
    amplitude = branch.inner_amplitude[:, 0]
    assert np.all(np.diff(amplitude[:10]) > 0)


@pytest.mark.slow
def test_whirl_orbit_reproduces_the_branch_and_differentiates(branches):
    branch = branches.branches[0]
    k = int(np.argmin(np.abs(branch.inner_amplitude[:, 0] - 0.8)))  # away from the fold
    system = rj.build_system(_model(9.81))
    solve = eqx.filter_jit(whirl_orbit)
    orbit = solve(system, branch.speed_hz[k], jnp.asarray(branch.states[k]), branch.phase_index)
    assert float(orbit.residual) < 1e-10
    assert float(orbit.frequency_hz) == pytest.approx(branch.frequency_hz[k], rel=1e-9)
    assert float(orbit.inner_amplitude[0]) == pytest.approx(branch.inner_amplitude[k, 0],
                                                            rel=1e-8)
    # the cycle satisfies the mean and first-harmonic balance also on a finer sampling
    # (the alternating frequency-time scheme has converged in the number of samples)
    fine = _residual(system, orbit.y, branch.phase_index, 128)
    assert float(jnp.max(jnp.abs(fine))) < 1e-6 * float(jnp.max(jnp.abs(orbit.y)))
    # d(whirl frequency)/d(speed) by the implicit function theorem vs a central difference
    y = orbit.y

    def frequency(speed_hz):
        return whirl_orbit(system, speed_hz, y, branch.phase_index).frequency_hz

    s = float(orbit.speed_hz)
    slope = eqx.filter_jit(jax.grad(frequency))(jnp.asarray(s))
    h = 1e-4 * s
    fd = (solve(system, s + h, y, branch.phase_index).frequency_hz
          - solve(system, s - h, y, branch.phase_index).frequency_hz) / (2 * h)
    assert float(slope) == pytest.approx(float(fd), rel=1e-4, abs=1e-6)


# --- a branch from a simulated whirl (rotorjax.analysis.sampled_cycle) ------------------


def _stable_point(branch):
    stable = [k for k in range(2, len(branch.speed_hz) - 2) if branch.stable[k]]
    assert stable, "the test branch has no stable cycle away from its ends"
    return stable[len(stable) // 2]


@pytest.mark.slow
def test_a_branch_from_a_simulated_whirl_is_the_hopf_branch(branches):
    """The chain a user runs on a run-up state: a constant-speed window started on the
    branch's cycle, the least-squares fit of its samples (frequency found from the
    spectrum), Newton, and the continuation both ways, which retraces the branch that
    the Hopf point gave."""
    from rotorjax.analysis.sampled_cycle import branch_from_state, cycle_from_samples

    branch = branches.branches[0]
    k = _stable_point(branch)
    system = rj.build_system(_model(9.81))
    n = system.layout.size
    speed = float(branch.speed_hz[k])
    start = branch.states[k][:n] + branch.states[k][n:2 * n]  # the cycle at phase 0
    orbit, found = branch_from_state(system, start, speed, settle=0.02, duration=0.05,
                                     n_samples=1001, towards=("down", "up"), step=0.1,
                                     max_points=6, speed_range_hz=(20.0, 2000.0))
    assert float(orbit.residual) < 1e-9
    assert float(orbit.frequency_hz) == pytest.approx(branch.frequency_hz[k], rel=1e-7)
    assert float(orbit.inner_amplitude[0]) == pytest.approx(branch.inner_amplitude[k, 0],
                                                            rel=1e-6)
    for direction, sign in (("down", -1.0), ("up", 1.0)):
        retraced = found[direction]
        assert retraced.hopf is None and len(retraced.speed_hz) > 2
        assert sign * (retraced.speed_hz[2] - speed) > 0  # it went that way first
        s = float(retraced.speed_hz[2])
        expected = branch.interpolate("frequency_hz", s)
        assert expected, f"{s} Hz is off the Hopf branch"
        # both are the same curve; linear interpolation between the Hopf branch's points
        assert min(abs(float(retraced.frequency_hz[2]) - e) for e in expected) < 2e-3 * s
    # the fit alone, under jit with the phase index given, equals the eager fit; on a
    # window from the orbit found, with branch_from_state's profile, span and samples
    # above (settle 0.02 s, 1001 samples in 0.05 s): the same compiled solve
    ts = 0.02 + 0.05 * jnp.arange(1, 1002) / 1001
    window = rj.solve_window(system, rj.ConstantSpeed(speed, duration=0.07), orbit.y[:n]
                             + orbit.y[n:2 * n], 0.0, 0.07, ts)
    y, p = cycle_from_samples(system, window.ts, window.states, speed)
    y_jit, _ = eqx.filter_jit(lambda t, x: cycle_from_samples(system, t, x, speed,
                                                              phase_index=p))(window.ts,
                                                                              window.states)
    np.testing.assert_allclose(np.asarray(y_jit), np.asarray(y), rtol=1e-9, atol=1e-12)
    w_fit = float(y[-2]) * float(rj.dynamics.system.OMEGA_REF) / (2 * np.pi)
    assert w_fit == pytest.approx(float(orbit.frequency_hz), rel=5e-3)  # before Newton


def test_bad_inputs_to_a_branch_from_samples_are_clear_errors(branches):
    from rotorjax.analysis.sampled_cycle import cycle_from_samples
    from rotorjax.analysis.whirl_branches import continue_orbit

    branch = branches.branches[0]
    system = rj.build_system(_model(9.81))
    n = system.layout.size
    ts = np.linspace(0.0, 0.05, 101)
    with pytest.raises(ValueError, match="states of shape"):
        cycle_from_samples(system, ts, np.zeros((100, n)), 500.0)
    with pytest.raises(ValueError, match="not all finite"):
        cycle_from_samples(system, ts, np.full((101, n), np.inf), 500.0)
    with pytest.raises(ValueError, match="fewer than three whirl periods"):
        cycle_from_samples(system, ts[:3], np.zeros((3, n)), 20.0)
    off = np.asarray(branch.states[2]).copy()
    off[n] += 0.1
    with pytest.raises(ValueError, match="not a converged cycle"):
        continue_orbit(system, off, branch.phase_index)
    with pytest.raises(ValueError, match="towards"):
        continue_orbit(system, branch.states[2], branch.phase_index, towards="sideways")
