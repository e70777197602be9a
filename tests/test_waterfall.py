"""STFT / waterfall: amplitude scaling, forward vs backward whirl, speed mapping, transforms."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from runup_synthetic import C_INNER, PROBE_LEVER, Whirl, synthetic_runup

import rotorjax  # noqa: F401  (float64)
from rotorjax.analysis.waterfall import (
    WaterfallResult,
    default_window_s,
    frame_layout,
    signal_waterfall,
    spectral_peak,
    stft,
    waterfall,
    whirl_signal,
)

FS = 4096.0
DT = 1 / FS
WINDOW_S = 0.125  # 512 samples, 8 Hz bins
TIME = np.arange(4096) * DT


def circular(radius, freq_hz, phase0=0.0):
    return radius * np.exp(1j * (2 * np.pi * freq_hz * TIME + phase0))


def value_at(freq, spectrum, f):
    return spectrum[np.argmin(np.abs(np.asarray(freq) - f))]


def test_forward_whirl_on_a_bin_has_its_radius_at_plus_f_and_nothing_at_minus_f():
    radius = 3.7e-6
    _, freq, coefficients = stft(circular(radius, 200.0), DT, WINDOW_S)
    amplitude = np.abs(coefficients)
    assert freq[1] - freq[0] == pytest.approx(8.0)
    np.testing.assert_allclose(value_at(freq, amplitude.T, 200.0), radius, rtol=1e-12)
    assert np.all(value_at(freq, amplitude.T, -200.0) < 1e-12 * radius)
    # the Hann main lobe: half the amplitude one bin off, nothing two bins off (Harris 1978)
    np.testing.assert_allclose(value_at(freq, amplitude.T, 208.0), radius / 2, rtol=1e-12)
    assert np.all(value_at(freq, amplitude.T, 216.0) < 1e-12 * radius)


def test_backward_whirl_lies_at_negative_frequency():
    radius = 2e-6
    _, freq, coefficients = stft(np.conj(circular(radius, 200.0)), DT, WINDOW_S)
    amplitude = np.abs(coefficients)
    np.testing.assert_allclose(value_at(freq, amplitude.T, -200.0), radius, rtol=1e-12)
    assert np.all(value_at(freq, amplitude.T, 200.0) < 1e-12 * radius)


def test_real_signal_splits_into_two_half_amplitude_lines():
    _, freq, coefficients = stft(np.cos(2 * np.pi * 96.0 * TIME), DT, WINDOW_S)
    amplitude = np.abs(coefficients)
    np.testing.assert_allclose(value_at(freq, amplitude.T, 96.0), 0.5, rtol=1e-12)
    np.testing.assert_allclose(value_at(freq, amplitude.T, -96.0), 0.5, rtol=1e-12)


def test_coefficient_phase_is_the_phase_at_the_window_centre():
    time_s, freq, coefficients = stft(circular(1.0, 200.0, phase0=0.4), DT, WINDOW_S)
    measured = np.angle(value_at(freq, coefficients.T, 200.0))
    expected = 2 * np.pi * 200.0 * np.asarray(time_s) + 0.4
    np.testing.assert_allclose(np.angle(np.exp(1j * (measured - expected))), 0.0, atol=1e-10)


@pytest.mark.parametrize("freq_hz", [201.0, 203.3, 204.0, 207.9])
def test_peak_between_bins_is_refined_to_the_true_frequency_and_radius(freq_hz):
    radius = 1.3e-6
    _, freq, coefficients = stft(circular(radius, freq_hz), DT, WINDOW_S)
    raw = np.abs(coefficients).max(axis=1)
    peak = spectral_peak(jnp.abs(coefficients), freq, 0.0, 1000.0)
    assert np.all(peak.found)
    np.testing.assert_allclose(peak.freq_hz, freq_hz, atol=1e-6)
    np.testing.assert_allclose(peak.amplitude, radius, rtol=1e-6)
    assert np.all(raw >= 10 ** (-1.43 / 20) * radius)  # the Hann scalloping loss bound


def test_detrend_removes_a_static_offset_only_near_0_hz():
    signal = circular(1.0, 200.0) + (0.5 - 2.0j)
    _, freq, kept = stft(signal, DT, WINDOW_S, detrend=False)
    _, _, removed = stft(signal, DT, WINDOW_S)
    np.testing.assert_allclose(np.abs(value_at(freq, kept.T, 0.0)), abs(0.5 - 2.0j), rtol=1e-12)
    assert np.all(np.abs(value_at(freq, removed.T, 0.0)) < 1e-12)
    far = np.abs(np.asarray(freq)) > 16.0
    np.testing.assert_allclose(np.asarray(removed)[:, far], np.asarray(kept)[:, far], atol=1e-12)


def framed_numpy_stft(signal, dt, window_s, overlap, detrend):
    """The STFT written out in NumPy (frames, Hann window, weighted-mean removal, FFT,
    phase moved to the window centre), as rotorjax computed it before it called
    jax.scipy.signal.stft."""
    n_window, hop, n_windows = frame_layout(signal.size, dt, window_s, overlap)
    frames = signal[hop * np.arange(n_windows)[:, None] + np.arange(n_window)]
    window = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n_window) / n_window)
    if detrend:
        frames = frames - (frames @ window / window.sum())[:, None]
    spectra = np.fft.fft(frames * window, axis=1) * ((-1.0) ** np.arange(n_window) / window.sum())
    time_s = (hop * np.arange(n_windows) + n_window // 2) * dt
    return time_s, np.fft.fftshift(np.fft.fftfreq(n_window, dt)), np.fft.fftshift(spectra, axes=1)


@pytest.mark.parametrize("overlap, detrend", [(0.75, True), (0.75, False), (0.3, True)])
def test_the_library_stft_gives_the_numpy_spectrogram_to_rounding(overlap, detrend):
    rng = np.random.default_rng(7)
    signal = (circular(2.0, 203.3) + 0.4 * np.conj(circular(1.0, 57.1)) + (0.5 - 2.0j)
              + 0.1 * (rng.standard_normal(TIME.size) + 1j * rng.standard_normal(TIME.size)))
    for z in (signal, signal.real):  # a complex whirl and a real signal
        time_s, freq, coefficients = stft(z, DT, WINDOW_S, overlap, detrend=detrend)
        ref_time, ref_freq, ref = framed_numpy_stft(z, DT, WINDOW_S, overlap, detrend)
        assert coefficients.shape == ref.shape
        np.testing.assert_allclose(time_s, ref_time, rtol=1e-14)
        np.testing.assert_allclose(freq, ref_freq, rtol=1e-14, atol=1e-10)
        np.testing.assert_allclose(coefficients, ref, rtol=0, atol=1e-13 * np.abs(ref).max())
    _, band, kept = stft(signal, DT, WINDOW_S, overlap, detrend=detrend, freq_max_hz=300.0)
    inside = np.abs(ref_freq) <= 300.0
    np.testing.assert_allclose(band, ref_freq[inside], atol=1e-10)
    _, _, ref = framed_numpy_stft(signal, DT, WINDOW_S, overlap, detrend)
    np.testing.assert_allclose(kept, ref[:, inside], rtol=0, atol=1e-13 * np.abs(ref).max())


def test_frame_layout_and_window_centre_times():
    n_window, hop, n_windows = frame_layout(4096, DT, WINDOW_S, 0.75)
    assert (n_window, hop, n_windows) == (512, 128, 29)
    time_s, _, coefficients = stft(circular(1.0, 200.0), DT, WINDOW_S)
    assert coefficients.shape == (29, 512)
    np.testing.assert_allclose(time_s, (128 * np.arange(29) + 256) * DT)


def test_freq_max_keeps_the_band():
    _, freq, coefficients = stft(circular(1.0, 200.0), DT, WINDOW_S, freq_max_hz=300.0)
    assert np.all(np.abs(freq) <= 300.0) and freq.size == coefficients.shape[1] == 75


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"window_s": 2.0}, "window_s"),
        ({"window_s": -0.1}, "window_s"),
        ({"overlap": 1.0}, "overlap"),
        ({"dt": 0.0}, "dt"),
    ],
)
def test_invalid_layout_names_the_field(kwargs, field):
    arguments = {"dt": DT, "window_s": WINDOW_S, "overlap": 0.75} | kwargs
    with pytest.raises(ValueError, match=field):
        stft(circular(1.0, 200.0), **arguments)


def test_chirp_is_tracked_within_a_small_fraction_of_a_bin():
    sample_rate, rate_hz_s = 8000.0, 400.0
    time = np.arange(16000) / sample_rate
    speed = 50.0 + rate_hz_s * time
    signal = 1e-6 * np.exp(1j * 2 * np.pi * (50.0 * time + 0.5 * rate_hz_s * time**2))
    result = signal_waterfall(signal, speed, 1 / sample_rate, default_window_s(time, speed))
    assert float(result.freq_resolution_hz) == pytest.approx(20.0)  # 1 / sqrt(400) s
    peak = result.peak(0.0, 2000.0)
    expected = 50.0 + rate_hz_s * np.asarray(result.time_s)
    assert np.max(np.abs(peak.freq_hz - expected)) < 0.05 * 20.0
    np.testing.assert_allclose(result.order_track(1.0), 1e-6, rtol=0.02)
    assert np.all(result.order_track(-1.0) == 0.0)


def test_each_window_gets_the_speed_at_its_centre():
    sample_rate = 2000.0
    time = 0.3 + np.arange(6000) / sample_rate
    speed = 100.0 + 50.0 * time + 20.0 * time**2
    burst_time = 1.7
    burst = np.exp(-(((time - burst_time) / 0.01) ** 2)) * np.exp(1j * 2 * np.pi * 300.0 * time)
    result = signal_waterfall(burst, speed, 1 / sample_rate, 0.1, start_time_s=0.3)
    centres = np.asarray(result.time_s)
    np.testing.assert_allclose(result.speed_hz, 100.0 + 50.0 * centres + 20.0 * centres**2)
    np.testing.assert_allclose(centres[0], 0.3 + 100 / sample_rate)  # 200 samples, centre 100
    loudest = np.argmax(np.asarray(result.amplitude).max(axis=1))
    assert abs(centres[loudest] - burst_time) <= 0.5 * (centres[1] - centres[0])


def test_stft_under_jit_vmap_and_grad():
    jitted = eqx.filter_jit(stft)
    signal = circular(2.0, 203.3)
    for eager, compiled in zip(stft(signal, DT, WINDOW_S), jitted(signal, DT, WINDOW_S)):
        np.testing.assert_allclose(compiled, eager, rtol=1e-12, atol=1e-15)
    batch = jnp.stack([signal, 2 * signal])
    coefficients = jax.vmap(lambda s: stft(s, DT, WINDOW_S)[2])(batch)
    np.testing.assert_allclose(coefficients[1], 2 * coefficients[0], rtol=1e-12, atol=1e-14)

    def refined_radius(radius):
        z = radius * jnp.exp(1j * 2 * jnp.pi * 203.3 * TIME)
        speed = jnp.full(TIME.shape, 203.3)
        return signal_waterfall(z, speed, DT, WINDOW_S).order_track(1.0)[3]

    np.testing.assert_allclose(jax.grad(refined_radius)(1.5), 1.0, rtol=1e-6)
    with pytest.raises(TypeError, match="dt"):
        jax.jit(stft)(signal, DT, WINDOW_S)


def test_signal_waterfall_under_jax_jit():
    speed = np.full(TIME.shape, 200.0)
    compiled = jax.jit(signal_waterfall, static_argnames=("dt", "window_s", "overlap"))
    result = compiled(circular(1e-6, 200.0), speed, dt=DT, window_s=WINDOW_S, overlap=0.5)
    assert isinstance(result, WaterfallResult)
    assert result.coefficients.shape == (15, 512)
    np.testing.assert_allclose(result.order_track(1.0), 1e-6, rtol=1e-10)


def test_result_checks_shapes():
    with pytest.raises(ValueError, match="speed_hz"):
        WaterfallResult(jnp.zeros(3), jnp.zeros(4), jnp.zeros(5), jnp.zeros((3, 5), complex))


@pytest.fixture(scope="module")
def runup():
    cylindrical = Whirl("inner", "cylindrical", lambda s: 0.45 * s, (200.0, 1e9), 0.4)
    return synthetic_runup([cylindrical], duration_s=1.0, speed_max_hz=800.0, noise=0.0)


def test_dataset_channels(runup):
    time, speed = runup["time"].values, runup["speed_hz"].values
    assert default_window_s(time, speed) == pytest.approx(1 / np.sqrt(800.0))
    inner = waterfall(runup, "inner", "turbine")
    assert inner.channel == "inner[turbine]" and inner.unit == "C_i"
    fast = np.asarray(inner.speed_hz) > 400
    sub = inner.band_peak(0.25, 0.8)
    np.testing.assert_allclose(np.asarray(sub.amplitude)[fast], 0.4, rtol=0.02)
    np.testing.assert_allclose(
        np.asarray(sub.freq_hz)[fast] / inner.speed_hz[fast], 0.45, rtol=0.02
    )
    np.testing.assert_allclose(np.asarray(inner.order_track(1.0))[fast], 0.05, rtol=0.02)
    outer = waterfall(runup, "outer", "turbine")
    index = np.asarray(sub.index)[fast, None]
    assert np.all(np.take_along_axis(np.asarray(outer.amplitude)[fast], index, 1) < 1e-3)
    probe = waterfall(runup, "probe_disp")
    assert probe.channel == "probe_disp[compressor_nose]" and probe.unit == "m"
    np.testing.assert_allclose(
        np.asarray(probe.band_peak(0.25, 0.8).amplitude)[fast],
        0.4 * PROBE_LEVER * C_INNER,
        rtol=0.02,
    )
    np.testing.assert_allclose(
        whirl_signal(runup, "journal_disp", "turbine"),
        runup["journal_disp"].sel(bearing="turbine", axis="x")
        + 1j * runup["journal_disp"].sel(bearing="turbine", axis="y"),
    )


def test_dataset_errors(runup):
    with pytest.raises(ValueError, match="channel"):
        waterfall(runup, "speed_hz")
    with pytest.raises(ValueError, match="selector"):
        waterfall(runup, "inner", "middle")
    uneven = runup.assign_coords(time=runup["time"].values ** 1.01)
    with pytest.raises(ValueError, match="time"):
        waterfall(uneven, "inner")


def test_plots_write_png_files(tmp_path, runup):
    result = waterfall(runup, "probe_disp")
    top, three_d = tmp_path / "top.png", tmp_path / "3d.png"
    result.plot_top(top, scale=1e6, unit="um")
    result.plot_3d(three_d, freq_range_hz=(0.0, 900.0))
    for path in (top, three_d):
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
    flat = result.plot_top(None)
    with pytest.raises(ValueError, match="3d"):
        result.plot_3d(flat)


@pytest.mark.parametrize("time", [[0.0], [0.5, 0.5]])
def test_a_record_without_a_time_span_is_refused_by_name(time):
    """One sample (a run stopped in its first segment) has no ramp rate and no window:
    a clear error, not a least-squares fit of one point."""
    with pytest.raises(ValueError, match="time span"):
        default_window_s(np.asarray(time), np.full(len(time), 100.0))
