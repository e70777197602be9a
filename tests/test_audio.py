"""Listen: the WAV of a housing response has its strongest component at the housing mode
that the Sub 2 line crosses (the paper's Sub 2 x Mode-in I resonance)."""

import numpy as np
import pytest
import scipy.io.wavfile
from typer.testing import CliRunner

import rotorjax as rj
from rotorjax.cli import app

runner = CliRunner()
RATE_HZ = 70_000.0  # the run-up CLI's output rate
DURATION_S = 0.6
SPEED = (500.0, 1100.0)  # rotor speed over the record [Hz]
SUB2_RATIO = (0.5, 0.45)  # Sub 2 whirl / rotor speed: 250 -> 495 Hz


def sub2_hz(t):
    speed = SPEED[0] + (SPEED[1] - SPEED[0]) * t / DURATION_S
    ratio = SUB2_RATIO[0] + (SUB2_RATIO[1] - SUB2_RATIO[0]) * t / DURATION_S
    return speed, ratio * speed


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """The preset housing (Mode-in I at 371 Hz) driven by synthetic shell forces: weight,
    a 1x line and a Sub 2 whirl sweeping through Mode-in I; written as a results folder."""
    reduced = rj.reduce_housing(rj.passenger_car_housing())
    t = np.arange(round(DURATION_S * RATE_HZ)) / RATE_HZ
    speed, whirl = sub2_hz(t)
    phase_1x = 2 * np.pi * np.cumsum(speed) / RATE_HZ
    phase_sub2 = 2 * np.pi * np.cumsum(whirl) / RATE_HZ
    force = np.zeros((t.size, 2, 2))
    for b, share in enumerate((0.6, 0.4)):
        force[:, b, 0] = share * (0.3 * np.cos(phase_1x) + 4.0 * np.cos(phase_sub2))
        force[:, b, 1] = share * (-10.0 + 0.3 * np.sin(phase_1x) + 4.0 * np.sin(phase_sub2))
    response = rj.housing_response(reduced, force, times=t, clearance_outer=25e-6,
                                   speed_hz=speed)
    folder = tmp_path_factory.mktemp("listen")
    rj.write_housing_response(response, folder / "housing.h5")
    mode_hz = float(reduced.modes().omega[0] / (2 * np.pi))
    return folder, response, mode_hz


def _strongest_hz(samples, rate, centre_s, half_s=0.05):
    """Frequency of the largest bin of a Hann-windowed, zero-padded spectrum around a time."""
    piece = samples[int((centre_s - half_s) * rate): int((centre_s + half_s) * rate)]
    spectrum = np.abs(np.fft.rfft(piece * np.hanning(piece.size), n=16 * piece.size))
    return np.fft.rfftfreq(16 * piece.size, 1.0 / rate)[np.argmax(spectrum)]


@pytest.mark.parametrize("rate", [44100, 48000])
def test_wav_peaks_at_the_mode_where_sub2_crosses_it(case, tmp_path, rate):
    folder, _, mode_hz = case
    assert mode_hz == pytest.approx(371.0, abs=1.0)  # the preset's Mode-in I
    out = tmp_path / "tone.wav"
    result = runner.invoke(app, ["listen", str(folder), "--out", str(out), "--rate", str(rate)])
    assert result.exit_code == 0, result.output
    assert "housing:compressor:x acceleration" in result.output
    read_rate, pcm = scipy.io.wavfile.read(out)
    assert read_rate == rate and pcm.dtype == np.int16
    assert pcm.size == pytest.approx(DURATION_S * rate, abs=1)  # the run's real duration
    assert np.abs(pcm).max() == round(0.9 * 32767)  # normalised, no clipping
    t = np.arange(pcm.size) / rate
    crossing_s = t[np.argmin(np.abs(sub2_hz(t)[1] - mode_hz))]
    assert 0.2 < crossing_s < 0.4
    strongest = _strongest_hz(pcm.astype(float), rate, crossing_s)
    # within half the 0.1 s window's resolution (10 Hz) of the mode ...
    assert strongest == pytest.approx(mode_hz, abs=5.0)
    # ... and where the 70 kHz acceleration itself has it (the resampling moves nothing)
    _, response, _ = case
    acceleration = np.gradient(np.gradient(np.asarray(response.probe_disp)[:, 0, 0],
                                           1 / RATE_HZ), 1 / RATE_HZ)
    assert strongest == pytest.approx(_strongest_hz(acceleration, RATE_HZ, crossing_s),
                                      abs=0.5)
    # away from the resonance the response follows the Sub 2 line instead
    assert _strongest_hz(pcm.astype(float), rate, 0.1) == pytest.approx(sub2_hz(0.1)[1], abs=6.0)


def test_render_audio_matches_the_acceleration_and_channels(case):
    _, response, _ = case
    clip = rj.render_audio(housing=response, quantity="displacement", rate=44100)
    x = np.asarray(response.probe_disp)[:, 0, 0]
    assert clip.channel == "housing:compressor:x" and clip.unit == "m"
    # full scale is the peak of the (mean-free) record over 0.9
    assert clip.scale * 0.9 == pytest.approx(np.abs(x - x.mean()).max(), rel=0.01)
    shell = rj.render_audio("shell:turbine:y", housing=response, rate=48000)
    assert shell.rate == 48000 and shell.duration_s == pytest.approx(DURATION_S, abs=1e-4)
    with pytest.raises(ValueError, match="expected housing"):
        rj.render_audio("housing:compressor", housing=response)
    with pytest.raises(ValueError, match="no housing 'nose'"):
        rj.render_audio("housing:nose:x", housing=response)
    with pytest.raises(ValueError, match="rate"):
        rj.render_audio(housing=response, rate=22050)


def test_listen_errors_are_one_line(tmp_path):
    result = runner.invoke(app, ["listen", str(tmp_path), "--out", str(tmp_path / "a.wav")])
    assert result.exit_code == 2 and "Error: " in result.output and "not a results folder" in \
        result.output
    result = runner.invoke(app, ["listen", str(tmp_path / "nope")])
    assert result.exit_code == 2 and "is not a folder" in result.output
