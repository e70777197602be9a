"""Floquet stability of the synchronous orbit (rotorjax.analysis.orbit_stability).

Independent checks: a linear time-invariant system, whose monodromy matrix is
expm(A T) and whose periodic response is the harmonic solution (i W - A)^-1 b; a
balanced rotor, whose orbit is its static equilibrium and whose multipliers are
exp(lambda T) of the Jacobian there; and direct constant-speed simulations with the
run-up's solver below and above the threshold of issue 16's Jeffcott system.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import expm

from rotorjax.analysis.orbit_stability import (
    floquet_analysis,
    free_state_mask,
    shoot,
    synchronous_orbit,
    synchronous_stability_threshold,
)
from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.dynamics.speed import ConstantSpeed
from rotorjax.dynamics.system import build_system

# -- a linear time-invariant system: y' = A y + b cos(W t) ----------------------------

SPEED_HZ = 10.0
MODES_HZ = (7.0, 23.0)  # above W / 2 and above W: arg(mu) alone gives 3 and 3 Hz
DAMPING = (0.05, 0.02)


def _lti_matrix():
    blocks = []
    for f, zeta in zip(MODES_HZ, DAMPING):
        w = 2 * np.pi * f
        blocks.append(np.array([[0.0, w], [-w, -2 * zeta * w]]))  # (x, x' / w)
    A = np.zeros((4, 4))
    A[:2, :2], A[2:, 2:] = blocks
    Q, _ = np.linalg.qr(np.random.default_rng(1).normal(size=(4, 4)))
    return Q @ A @ Q.T


def _lti_field(t, y, args):
    A, b = args
    return A @ y + b * jnp.cos(2 * np.pi * SPEED_HZ * t)


@pytest.fixture(scope="module")
def lti():
    A = jnp.asarray(_lti_matrix())
    b = jnp.array([1.0, -0.5, 0.3, 2.0])
    dA = jnp.asarray(np.random.default_rng(2).normal(size=(4, 4)))
    db = jnp.array([0.2, 0.1, -0.4, 0.0])

    @jax.jit
    def solve(A, b):
        return shoot(_lti_field, jnp.zeros(4), 1.0 / SPEED_HZ, (A, b), settle_periods=2)

    solution, tangent = jax.jvp(solve, (A, b), (dA, db))
    return A, b, dA, db, solution, tangent


def test_lti_monodromy_is_the_matrix_exponential(lti):
    A, _, _, _, solution, _ = lti
    T = 1.0 / SPEED_HZ
    assert bool(solution.converged)
    np.testing.assert_allclose(solution.monodromy, expm(np.asarray(A) * T), atol=1e-7)
    mu, lam, freq_hz, _ = floquet_analysis(solution)
    expected = np.exp(np.linalg.eigvals(np.asarray(A)) * T)
    np.testing.assert_allclose(np.sort_complex(np.asarray(mu)), np.sort_complex(expected),
                               atol=1e-7)
    growth = [-2 * np.pi * f * z for f, z in zip(MODES_HZ, DAMPING)]
    np.testing.assert_allclose(np.sort(np.asarray(lam.real)), np.sort(np.repeat(growth, 2)),
                               rtol=1e-6)
    assert np.all(np.asarray(freq_hz) > 0)


def test_lti_whirl_frequencies_are_resolved_beyond_the_aliasing(lti):
    """arg(mu) / (2 pi T) is ~3 Hz for both modes; the eigenvector rule gives ~7 and ~23 Hz."""
    _, _, _, _, solution, _ = lti
    mu, _, freq_hz, _ = floquet_analysis(solution)
    damped = [f * np.sqrt(1 - z * z) for f, z in zip(MODES_HZ, DAMPING)]
    aliased = np.abs(np.angle(np.asarray(mu))) * SPEED_HZ / (2 * np.pi)
    np.testing.assert_allclose(np.sort(aliased), np.sort(np.repeat(
        [SPEED_HZ - damped[0], damped[1] - 2 * SPEED_HZ], 2)), rtol=1e-6)
    slower = np.abs(np.asarray(mu)) > np.exp(-2 * np.pi * 23.0 * 0.02 / SPEED_HZ) + 1e-9
    np.testing.assert_allclose(np.asarray(freq_hz)[slower], damped[0], rtol=1e-6)
    np.testing.assert_allclose(np.asarray(freq_hz)[~slower], damped[1], rtol=1e-6)


def test_lti_orbit_and_its_implicit_derivative_match_the_harmonic_response(lti):
    A, b, dA, db, solution, tangent = lti
    w = 2 * np.pi * SPEED_HZ
    resolvent = np.linalg.inv(1j * w * np.eye(4) - np.asarray(A))
    X = resolvent @ np.asarray(b)
    np.testing.assert_allclose(solution.y0, X.real, rtol=1e-6, atol=1e-9 * np.abs(X).max())
    dX = resolvent @ (np.asarray(dA) @ X + np.asarray(db))  # d[(iW - A)^-1 b]
    np.testing.assert_allclose(tangent.y0, dX.real, rtol=1e-5, atol=1e-8 * np.abs(dX).max())


# -- issue 16's Jeffcott rotor in a floating ring bearing -----------------------------

@pytest.fixture(scope="module")
def jeffcott():
    from rotorjax.presets import jeffcott_floating_ring

    model = jeffcott_floating_ring()
    system = build_system(model)
    threshold = synchronous_stability_threshold(system, (310.0, 325.0), n_grid=2, xtol_hz=0.5)
    return model, system, threshold


@pytest.mark.slow
def test_jeffcott_orbit_stable_at_310_hz_unstable_at_325_hz(jeffcott):
    """Issue 16: 'the orbit stable at 310 Hz and growing from ~325 Hz'."""
    _, _, threshold = jeffcott
    assert threshold.status == "crossing"
    np.testing.assert_allclose(threshold.grid_speeds_hz, [310.0, 325.0])
    assert threshold.grid_spectral_radius[0] < 0.99 and threshold.grid_spectral_radius[1] > 1.0
    assert 315.0 < threshold.speed_hz < 325.0
    # an inner-film oil whirl: forward, near (Omega + w_R) / 2 = 0.57 x
    assert threshold.forward
    assert 0.5 < threshold.whirl_ratio < 0.6
    assert abs(abs(threshold.multiplier) - 1.0) < 1e-3
    assert threshold.bifurcation.startswith("Neimark-Sacker")


def _strobe(system, speed_hz, y0, periods):
    """States at whole periods from y0, by the run-up's own solve (no AD, no shooting)."""
    T = 1.0 / speed_hz
    settings = SolverSettings(rtol=1e-9, atol=1e-11, detect_contact=False)
    profile = ConstantSpeed(speed_hz)  # a traced leaf: both speeds below, one compiled solve
    states, y = [], jnp.asarray(y0)
    for k in range(periods):
        y = solve_window(system, profile, y, k * T, (k + 1) * T, jnp.array([(k + 1) * T]),
                         settings).y_end
        states.append(np.asarray(y))
    return np.array(states)


@pytest.mark.slow
@pytest.mark.parametrize("speed_hz", [310.0, 325.0])
def test_direct_simulation_grows_or_decays_by_the_critical_multiplier(jeffcott, speed_hz):
    """A small perturbation along the critical Floquet vector, simulated at constant speed:
    its component on that mode changes by mu per period (decays at 310, grows at 325 Hz)."""
    _, system, threshold = jeffcott
    orbit = next(o for o in threshold.orbits if float(o.speed_hz) == speed_hz)
    free = free_state_mask(system)
    mu, vectors = np.linalg.eig(np.asarray(orbit.monodromy))
    critical = np.argmax(np.abs(mu))
    left = np.linalg.inv(vectors)[critical]
    y0 = np.asarray(orbit.y0)
    start = y0.copy()
    start[free] += 1e-4 * vectors[:, critical].real / np.abs(vectors[:, critical]).max()
    periods = 30
    deviation = (_strobe(system, speed_hz, start, periods) - y0)[:, free]
    amplitude = np.abs(deviation @ left)
    # growth per period from a least-squares line through log amplitude (periods 5..30)
    k = np.arange(1, periods + 1)[4:]
    rate = np.exp(np.polyfit(k, np.log(amplitude[4:]), 1)[0])
    assert rate == pytest.approx(abs(mu[critical]), abs=2e-3)
    assert rate == pytest.approx(float(orbit.spectral_radius), abs=2e-3)
    assert (rate > 1.0) == (speed_hz > threshold.speed_hz)


@pytest.mark.slow
def test_balanced_rotor_multipliers_are_the_exponentials_of_the_linearisation(jeffcott):
    """No unbalance: the orbit is the static equilibrium and the system is autonomous, so
    M = expm(J T) and each multiplier is exp(lambda T) with its whirl frequency
    Im(lambda) / 2 pi, beyond the aliasing of arg(mu)."""
    model, _, _ = jeffcott
    balanced = build_system(eqx.tree_at(lambda m: m.rotor.unbalances[0].mass_radius, model, 0.0))
    speed_hz = 325.0
    orbit = synchronous_orbit(balanced, speed_hz)
    assert bool(orbit.converged)
    spread = np.ptp(np.asarray(orbit.orbit), axis=0)
    assert spread.max() < 1e-8  # a constant state
    profile = ConstantSpeed(speed_hz)
    J = np.asarray(jax.jacfwd(lambda y: balanced.vector_field(0.0, y, profile))(orbit.y0))
    free = free_state_mask(balanced)
    lam = np.linalg.eigvals(J[np.ix_(free, free)])
    T = 1.0 / speed_hz
    np.testing.assert_allclose(np.asarray(orbit.monodromy), expm(J[np.ix_(free, free)] * T),
                               atol=1e-6)
    strong = np.abs(np.exp(lam * T)) > 0.05
    for value in lam[strong]:
        match = np.argmin(np.abs(np.asarray(orbit.multipliers) - np.exp(value * T)))
        assert abs(complex(orbit.multipliers[match]) - np.exp(value * T)) < 1e-6
        assert float(orbit.frequencies_hz[match]) == pytest.approx(abs(value.imag) / (2 * np.pi),
                                                                   rel=1e-4, abs=1e-3)


class _Result:
    def __init__(self, attrs):
        self._attrs = attrs

    def attr(self, name):
        return self._attrs.get(name)


@pytest.mark.slow
def test_summary_onsets_carry_their_tolerance_and_the_threshold(jeffcott):
    import json

    from rotorjax.analysis.summary import onset_tolerance, threshold_summary

    solver = {"solver": "Rodas5P", "rtol": 1e-6, "atol": 1e-8, "dtmin": 1e-10}
    assert onset_tolerance(_Result({"solver": solver})) == {
        "solver": "Rodas5P", "rtol": 1e-6, "atol": 1e-8}
    assert onset_tolerance(_Result({})) == {"solver": None, "rtol": None, "atol": None}
    assert threshold_summary(None) == {"sub1_threshold": None}
    entry = json.loads(json.dumps(threshold_summary(jeffcott[2])))["sub1_threshold"]
    assert entry["speed_hz"] == pytest.approx(jeffcott[2].speed_hz)
    assert entry["rtol"] == 1e-8 and entry["forward_whirl"] is True
