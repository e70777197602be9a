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
