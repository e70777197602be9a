"""Sub 1 / 2 / 3 classification of synthetic run-ups with known whirl content."""

import warnings

import numpy as np
import pytest
import xarray as xr
from runup_synthetic import Whirl, synthetic_runup

import rotorjax  # noqa: F401  (float64)
from rotorjax.analysis.subsync import classify_subsynchronous, persistent

DURATION_S, SPEED_MAX_HZ = 2.0, 1000.0  # a 500 Hz/s ramp: 45 ms windows, 5.6 Hz of speed per hop


def sub2_freq_hz(speed_hz):
    return 200.0 + 0.2 * speed_hz  # 0.7x at 400 Hz falling to 0.4x at 1000 Hz, like Sub 2


SEQUENCE = [
    Whirl("inner", "conical", lambda s: 0.45 * s, (150.0, 400.0), 0.5),
    Whirl("inner", "cylindrical", sub2_freq_hz, (400.0, 1e9), 0.4),
    Whirl("outer", "conical", lambda s: 0.12 * s, (700.0, 1e9), 0.3),
]


@pytest.fixture(scope="module")
def sequence():
    return classify_subsynchronous(synthetic_runup(SEQUENCE))


def hop_speed_hz(result):
    return float(np.median(np.diff(result.speed_hz)))


def test_sequence_sub1_sub2_sub3_onsets_within_two_hops(sequence):
    tolerance = 2 * hop_speed_hz(sequence)
    assert hop_speed_hz(sequence) == pytest.approx(5.6, rel=0.01)
    assert sequence.sub1_onset_hz == pytest.approx(150.0, abs=tolerance)
    assert sequence.sub1_to_sub2_hz == pytest.approx(400.0, abs=tolerance)
    assert sequence.sub3_onset_hz == pytest.approx(700.0, abs=tolerance)
    assert sequence.offset_hz("sub1") == pytest.approx(400.0, abs=tolerance)
    assert sequence.offset_hz("sub2") == pytest.approx(sequence.speed_hz[-1], abs=tolerance)
    for regime in ("sub1", "sub2", "sub3"):
        assert len(sequence.intervals(regime)) == 1


def test_sequence_frequencies_and_amplitudes(sequence):
    assert sequence.frequency_at("sub2", 630.0) == pytest.approx(sub2_freq_hz(630.0), abs=0.5)
    assert sequence.frequency_at("sub2", 950.0) == pytest.approx(sub2_freq_hz(950.0), abs=0.5)
    assert sequence.frequency_at("sub1", 300.0) == pytest.approx(135.0, abs=0.5)
    assert sequence.frequency_at("sub3", 900.0) == pytest.approx(108.0, abs=0.5)
    assert sequence.frequency_at("sub1", 600.0) is None
    assert sequence.frequency_at("sub3", 500.0) is None
    inside = sequence.speed_hz > 720.0
    for row, amplitude in ((1, 0.4), (2, 0.3)):
        np.testing.assert_allclose(sequence.amplitude[row, inside], amplitude, rtol=0.03)
    absent = ~sequence.present
    assert np.all(np.isnan(sequence.freq_hz[absent]))
    assert np.all(np.isnan(sequence.amplitude[absent]))


ONSET_HZ = 400.0  # 0.15 x 400 Hz = 60 Hz lies clear of the 0 Hz main lobe (2 bins, 45 Hz)


def single(film, mode, ratio, amplitude=0.4):
    data = synthetic_runup([Whirl(film, mode, lambda s: ratio * s, (ONSET_HZ, 1e9), amplitude)])
    result = classify_subsynchronous(data)
    return result, result.speed_hz > ONSET_HZ + 50.0


@pytest.mark.parametrize(
    "mode, phase_deg, regime", [("conical", 180.0, 1), ("cylindrical", 0.0, 2)]
)
def test_mode_shape_from_the_journal_phase(mode, phase_deg, regime):
    result, inside = single("inner", mode, 0.45)
    np.testing.assert_allclose(result.inner_band.phase_deg[inside], phase_deg, atol=1.0)
    assert np.all(result.inner_band.regime[inside] == regime)
    assert np.all(result.inner_band.film_ratio[inside] > 100)
    assert result.onset_hz(f"sub{regime}") == pytest.approx(ONSET_HZ, abs=2 * hop_speed_hz(result))
    assert result.onset_hz(f"sub{3 - regime}") is None and result.sub3_onset_hz is None


@pytest.mark.parametrize("film, regime", [("outer", "sub3"), ("inner", "sub1")])
def test_film_from_the_relative_motions_not_from_the_band(film, regime):
    """A conical whirl at 0.15x: outer film is Sub 3; the same whirl in the inner film is Sub 1."""
    result, inside = single(film, "conical", 0.15)
    outer_band = result.outer_band
    assert np.all((outer_band.film_ratio[inside] > 1) == (film == "inner"))
    assert np.all(result.present[["sub1", "sub2", "sub3"].index(regime), inside])
    assert result.onset_hz(regime) == pytest.approx(ONSET_HZ, abs=2 * hop_speed_hz(result))
    assert result.sub1_to_sub2_hz is None


def test_cylindrical_outer_whirl_and_weak_whirls_are_no_regime():
    result, inside = single("outer", "cylindrical", 0.15)
    assert np.all(result.outer_band.regime[inside] == 0) and not result.present.any()
    weak, _ = single("inner", "conical", 0.45, amplitude=0.03)  # below the 5 % threshold
    assert not weak.present.any() and weak.sub1_onset_hz is None
    lowered = classify_subsynchronous(
        synthetic_runup([Whirl("inner", "conical", lambda s: 0.45 * s, (ONSET_HZ, 1e9), 0.03)]),
        threshold=0.02,
    )
    assert lowered.sub1_onset_hz == pytest.approx(ONSET_HZ, abs=2 * hop_speed_hz(lowered))


def test_persistence_bridges_gaps_and_drops_short_runs():
    mask = np.array([1, 0, 0, 1, 1, 0, 1, 1, 0, 0, 1, 1, 1, 1, 0, 1], dtype=bool)
    expected = np.array([0, 0, 0, 1, 1, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1, 1], dtype=bool)
    np.testing.assert_array_equal(persistent(mask, 4, 1), expected)
    np.testing.assert_array_equal(persistent(mask, 1, 0), mask)


def test_short_episode_is_dropped_by_the_persistence_requirement():
    episode = [Whirl("outer", "conical", lambda s: 0.12 * s, (700.0, 740.0), 0.3)]
    data = synthetic_runup(episode)
    assert classify_subsynchronous(data).sub3_onset_hz == pytest.approx(700.0, abs=12.0)
    assert classify_subsynchronous(data, min_windows=14).sub3_onset_hz is None


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"threshold": 0.0}, "threshold"),
        ({"min_windows": 0}, "min_windows"),
        ({"inner_band": (0.8, 0.25)}, "inner_band"),
    ],
)
def test_invalid_settings_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        classify_subsynchronous(synthetic_runup(duration_s=0.5), **kwargs)


def test_unknown_regime_and_plot(sequence, tmp_path):
    with pytest.raises(ValueError, match="regime"):
        sequence.onset_hz("sub4")
    path = tmp_path / "subsync.png"
    sequence.plot(path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


def test_accepts_a_saved_and_loaded_runup_result(tmp_path):
    from rotorjax.io.results import RunUpResult

    data = synthetic_runup(SEQUENCE[:2], duration_s=1.0)
    path = tmp_path / "runup.h5"
    RunUpResult(data).save(path)
    loaded = classify_subsynchronous(RunUpResult.load(path))
    direct = classify_subsynchronous(data)
    assert loaded.sub1_to_sub2_hz == direct.sub1_to_sub2_hz is not None
    np.testing.assert_array_equal(loaded.present, direct.present)
    with pytest.raises(ValueError, match="data"):
        classify_subsynchronous({"time": [0.0]})


def test_a_rotor_at_rest_has_no_regime_and_no_numerical_warning():
    """No motion at all (journals, rings and shells at the origin): every band's journal
    sum is zero, and the classification neither divides by it nor reports a whirl."""
    data = synthetic_runup(unbalance=0.0, noise=0.0)
    for name in ("journal_disp", "ring_disp", "probe_disp"):
        data[name] = xr.zeros_like(data[name])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        result = classify_subsynchronous(data)
    assert not result.present.any() and result.sub1_onset_hz is None
