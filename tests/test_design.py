"""Housing design against the Sub 2 band: loss, transforms, optimiser, band, physics."""

import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg
from runup_synthetic import Whirl, synthetic_runup

import rotorjax as rj
from rotorjax.analysis.design import (
    ClearanceObjective,
    band_clearance_loss,
    excitation_band,
    followed_modes,
    line_amplitude,
    nearest_sides,
    optimise_housing,
    scaled_params,
    sub2_band,
)
from rotorjax.dynamics.housing_response import HousingResponse
from rotorjax.linalg.eigen import undamped_modes
from rotorjax.model.housing import label_mode_shapes

BAND = (350.0, 400.0)  # around the preset's Mode-in I (371 Hz)
MARGIN_HZ = 5.0
NAMES = ("outlet_width_x", "outlet_wall")  # the outlet duct sets Mode-in I
MODES = ("Mode-in I",)
STEPS = 15


def softplus_hinge(v, s):
    return s * np.logaddexp(0.0, v / s)


def scipy_frequencies_hz(params):
    """Undamped eigenfrequencies of the beam-frame housing by SciPy's generalised eigh."""
    housing = rj.build_housing_frame(params)
    omega2 = scipy.linalg.eigh(np.asarray(housing.K), np.asarray(housing.M), eigvals_only=True)
    return np.sqrt(omega2) / (2.0 * np.pi)


# --- the loss -------------------------------------------------------------------------

def test_loss_is_the_softplus_hinge_of_the_log_distance_to_the_widened_edge():
    f = np.array([300.0, 371.0, 390.0, 917.0])
    s = 0.01
    sides = np.array([-1.0, -1.0, 1.0, 1.0])
    expected = (softplus_hinge(np.log(300.0 / 345.0), s) + softplus_hinge(np.log(371.0 / 345.0), s)
                + softplus_hinge(np.log(405.0 / 390.0), s)
                + softplus_hinge(np.log(405.0 / 917.0), s))
    loss = band_clearance_loss(f, BAND, MARGIN_HZ, sides=sides, sharpness=s)
    assert float(loss) == pytest.approx(expected, rel=1e-12)
    # deep inside: the distance itself; far outside: nothing
    assert float(band_clearance_loss([371.0], BAND, MARGIN_HZ, sides=[-1.0], sharpness=s)) == (
        pytest.approx(np.log(371.0 / 345.0), rel=1e-3))
    assert float(band_clearance_loss([917.0], BAND, MARGIN_HZ, sharpness=s)) < 1e-30


def test_nearest_side_is_taken_in_log_frequency():
    # the switch lies at the geometric mean sqrt(300 * 700) = 458.3 Hz, not at 500 Hz
    sides = nearest_sides(np.array([100.0, 455.0, 462.0, 900.0]), (300.0, 700.0), 0.0)
    np.testing.assert_array_equal(np.asarray(sides), [-1.0, -1.0, 1.0, 1.0])


def test_loss_gradient_matches_central_differences():
    def loss(x):  # x = (four frequencies, band low, band high, margin) [Hz]
        return band_clearance_loss(x[:4], x[4:6], x[6], sharpness=0.02)

    x = jnp.array([340.0, 371.0, 398.0, 917.0, *BAND, MARGIN_HZ])
    gradient = jax.grad(loss)(x)
    for k in range(x.size):
        h = 1e-4 * x[k]
        fd = (loss(x.at[k].add(h)) - loss(x.at[k].add(-h))) / (2.0 * h)
        assert float(gradient[k]) == pytest.approx(float(fd), rel=1e-6, abs=1e-12)
    assert float(gradient[1]) > 0.0 > float(gradient[2])  # towards the nearer edges


def test_loss_jit_and_vmap():
    batch = jnp.array([[340.0, 917.0], [371.0, 917.0], [398.0, 500.0]])
    margins = jnp.array([0.0, 5.0, 20.0])
    eager = [float(band_clearance_loss(f, BAND, m)) for f, m in zip(batch, margins)]
    jitted = jax.jit(band_clearance_loss)(batch[1], jnp.asarray(BAND), margins[1])
    assert float(jitted) == pytest.approx(eager[1], rel=1e-12)
    mapped = jax.vmap(band_clearance_loss, in_axes=(0, None, 0))(batch, jnp.asarray(BAND),
                                                                 margins)
    np.testing.assert_allclose(np.asarray(mapped), eager, rtol=1e-12)
    gradients = jax.vmap(jax.grad(band_clearance_loss), in_axes=(0, None, 0))(
        batch, jnp.asarray(BAND), margins)
    for f, m, g in zip(batch, margins, gradients):
        np.testing.assert_allclose(g, jax.grad(band_clearance_loss)(f, BAND, m), rtol=1e-12)


def test_bad_band_and_margin_are_rejected():
    with pytest.raises(ValueError, match="band"):
        band_clearance_loss([371.0], (400.0, 350.0))
    with pytest.raises(ValueError, match="margin_hz"):
        band_clearance_loss([371.0], BAND, 400.0)


# --- the housing objective and the optimiser ----------------------------------------------

@pytest.fixture(scope="module")
def objective():
    return ClearanceObjective(rj.HousingFrameParams(), BAND, names=NAMES, modes=MODES,
                              margin_hz=MARGIN_HZ)


@pytest.fixture(scope="module")
def design():
    return optimise_housing(rj.HousingFrameParams(), BAND, names=NAMES, modes=MODES,
                            margin_hz=MARGIN_HZ, steps=STEPS, learning_rate=0.008)


def test_objective_gradient_matches_central_differences_and_vmap(objective):
    def value(x):
        return objective.value_and_grad(x)[0][0]

    x = jnp.array([0.01, -0.02])
    (loss, terms), gradient = objective.value_and_grad(x)
    for k in range(2):
        h = 1e-4
        fd = (value(x.at[k].add(h)) - value(x.at[k].add(-h))) / (2 * h)
        assert float(gradient[k]) == pytest.approx(float(fd), rel=1e-5)
    assert float(gradient[0]) > 0.0  # a wider outlet duct raises Mode-in I, deeper in the band
    assert float(loss) == pytest.approx(float(terms.clearance + terms.regularisation))
    # vmap of the objective (vmap of its gradient: tests/test_batched_design_gradients.py)
    batch = jnp.stack([x, -x])
    mapped = jax.jit(jax.vmap(lambda y: objective(y)[0]))(batch)
    for b in range(2):
        assert float(mapped[b]) == pytest.approx(float(value(batch[b])), rel=1e-7)


def test_objective_rejects_bad_input():
    params = rj.HousingFrameParams()
    with pytest.raises(ValueError, match="shell_z"):
        ClearanceObjective(params, BAND, names=("shell_z",), modes=MODES)
    with pytest.raises(ValueError, match="sides"):
        ClearanceObjective(params, BAND, names=NAMES, modes=MODES, sides=[0.5])
    with pytest.raises(ValueError, match="bounds"):
        optimise_housing(params, BAND, names=NAMES, modes=MODES, bounds=(1.5, 2.0))


def test_optimiser_moves_mode_in_1_out_of_the_band(design):
    assert design.loss.shape == (STEPS + 1,) and design.frequencies_hz.shape == (STEPS + 1, 1)
    assert float(design.loss[-1]) < 0.1 * float(design.loss[0])
    assert float(design.frequencies_hz[0, 0]) == pytest.approx(371.0, rel=1e-6)
    row = design.table()[0]
    assert row["side"] == "below"  # 371 Hz: 7 % above 345 Hz, 9 % below 405 Hz
    assert row["cleared"] and row["after_hz"] < BAND[0] - MARGIN_HZ
    # an independent eigen-analysis of the optimised housing confirms the frequency
    assert scipy_frequencies_hz(design.params)[0] == pytest.approx(row["after_hz"], rel=1e-9)
    ratios = [r["ratio"] for r in design.parameter_table()]
    assert all(0.5 <= r < 1.0 for r in ratios)  # a thinner outlet duct, within the bounds
    assert float(design.mass_kg[-1]) < float(design.mass_kg[0])


def test_modes_are_followed_by_shape_through_a_crossing():
    # widen the outlet and the neck: Mode-in I (x) rises past Mode-in II (y, 526 Hz)
    params = rj.HousingFrameParams()
    objective = ClearanceObjective(params, (123.0, 734.0), modes=("Mode-in I", "Mode-in II"))
    stiff = scaled_params(params, ("outlet_width_x", "neck_width_x"), jnp.log(jnp.array([1.8,
                                                                                       1.4])))
    frequencies, index = followed_modes(stiff, objective.reference_shapes)
    np.testing.assert_array_equal(np.asarray(index), [1, 0])
    housing = rj.build_housing_frame(stiff)
    omega, shapes = undamped_modes(housing.M, housing.K)
    labels = label_mode_shapes(housing, np.asarray(omega) / (2 * np.pi), np.asarray(shapes))
    assert labels.direction[1] == "x" and labels.direction[0] == "y"
    np.testing.assert_allclose(np.asarray(frequencies), scipy_frequencies_hz(stiff)[[1, 0]],
                               rtol=1e-9)
    assert float(frequencies[0]) > float(frequencies[1]) > 500.0


# --- the band of a run-up -------------------------------------------------------------------

def sub2_freq_hz(speed_hz):
    return 200.0 + 0.2 * speed_hz


def test_sub2_band_of_a_synthetic_runup():
    whirls = [Whirl("inner", "conical", lambda s: 0.45 * s, (150.0, 400.0), 0.5),
              Whirl("inner", "cylindrical", sub2_freq_hz, (400.0, 1e9), 0.4),
              Whirl("outer", "conical", lambda s: 0.12 * s, (700.0, 1e9), 0.3)]
    subsync = rj.classify_subsynchronous(synthetic_runup(whirls))
    # the first window of a run straddles the onset: its peak is off by a fraction of the
    # bin 1 / T (T = 1 / sqrt(500 Hz/s) = 45 ms, the default window)
    tolerance = 0.25 * np.sqrt(500.0)
    low, high = sub2_band(subsync)
    assert low == pytest.approx(sub2_freq_hz(400.0), abs=tolerance)
    assert high == pytest.approx(sub2_freq_hz(float(subsync.speed_hz[-1])), abs=1.0)
    low_23, high_23 = excitation_band(subsync, ("sub2", "sub3"))
    assert low_23 == pytest.approx(0.12 * 700.0, abs=tolerance)
    assert high_23 == high


def test_sub2_band_percentiles_and_absence():
    freq = np.full((3, 101), np.nan)
    freq[1] = np.linspace(300.0, 700.0, 101)
    freq[1, 50] = 2000.0  # an isolated misdetection
    tracks = types.SimpleNamespace(freq_hz=freq)
    assert sub2_band(tracks) == (300.0, 2000.0)
    low, high = sub2_band(tracks, percentiles=(0.0, 99.0))
    assert low == 300.0 and high == pytest.approx(700.0, abs=4.0)
    with pytest.raises(ValueError, match="sub3"):
        excitation_band(tracks, ("sub3",))


def test_line_amplitude_reads_a_tone_on_the_track():
    dt, duration = 1.0 / 8000.0, 2.0
    time = np.arange(round(duration / dt)) * dt
    speed = 1000.0 * time / duration
    amplitude = 0.03  # of C_o
    shell = np.zeros((time.size, 2, 2))
    shell[:, 0, 0] = amplitude * np.cos(2 * np.pi * np.cumsum(sub2_freq_hz(speed)) * dt)
    response = HousingResponse(time=time, shell_disp=shell, probe_disp=np.zeros((time.size, 0, 3)),
                               clearance_outer=np.ones(2), speed_hz=speed,
                               bearing_names=("compressor", "turbine"), probe_names=())
    windows = np.linspace(0.0, duration, 200)
    freq = np.full((3, windows.size), np.nan)
    window_speed = 1000.0 * windows / duration
    freq[1] = np.where(window_speed > 400.0, sub2_freq_hz(window_speed), np.nan)
    tracks = types.SimpleNamespace(time_s=windows, freq_hz=freq)
    speed_hz, line = line_amplitude(response, tracks)
    inside = speed_hz > 450.0
    np.testing.assert_allclose(line[inside], amplitude, rtol=0.02)
    assert np.all(np.isnan(line[speed_hz < 390.0]))


# --- the physics: a mode out of the band no longer magnifies a tone inside it ---------------

def steady_amplitude(housing, force_hz, dt, n_t):
    """Compressor-shell x amplitude under a harmonic x force there, after the transient.

    Decoupled response of the reduced housing (exact modal recursion) and, independently,
    the harmonic solution of the full housing, (K - w^2 M + i w C) X = F.
    """
    t = np.arange(n_t) * dt
    forces = np.zeros((n_t, 2, 2))
    forces[:, 0, 0] = np.sin(2 * np.pi * force_hz * t)  # 1 N
    response = rj.housing_response(rj.reduce_housing(housing), forces, dt,
                                   clearance_outer=1.0, initial="rest")
    last = np.asarray(response.shell_disp)[-n_t // 4:, 0, 0]
    omega = 2 * np.pi * force_hz
    M, K, C = (np.asarray(a) for a in (housing.M, housing.K, housing.C))
    F = np.zeros(housing.n_dof)
    F[housing.shell_dofs[0][0]] = 1.0
    X = np.linalg.solve(K - omega**2 * M + 1j * omega * C, F)
    return np.abs(last).max(), np.abs(X[housing.shell_dofs[0][0]])


def test_moving_the_mode_out_lowers_the_response_to_a_tone_inside_the_band(design):
    force_hz = 371.0  # the original Mode-in I, inside the band
    dt, n_t = 1.0 / 20_000.0, 8000  # 0.4 s: over 14 decay times 1 / (zeta omega) of the mode
    before, before_frf = steady_amplitude(rj.build_housing_frame(design.initial_params),
                                          force_hz, dt, n_t)
    after, after_frf = steady_amplitude(rj.build_housing_frame(design.params), force_hz, dt, n_t)
    assert before == pytest.approx(before_frf, rel=0.01)
    assert after == pytest.approx(after_frf, rel=0.01)
    # 2 % damping: ~1 / (2 zeta) = 25 at resonance, 1 / |1 - r^2| ~ 5 detuned by 10 %
    assert after < 0.35 * before
