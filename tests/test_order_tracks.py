"""Order tracks: the 1x and Sub-line amplitudes against known whirls and the waterfall itself."""

import numpy as np
import pytest
from runup_synthetic import C_INNER, PROBE_LEVER, Whirl, synthetic_runup

import rotorjax as rj
from rotorjax.analysis.order_tracks import order_tracks

UNBALANCE = 0.05  # synthetic_runup's default synchronous whirl, units of C_i
SUB1 = Whirl("inner", "conical", lambda s: 0.45 * s, (150.0, 400.0), 0.5)
SUB2 = Whirl("inner", "cylindrical", lambda s: 0.3 * s + 70.0, (400.0, 1e9), 0.4)
HOUSING_1X, HOUSING_SUB2 = 2e-6, 5e-6  # m


@pytest.fixture(scope="module")
def case():
    data = synthetic_runup([SUB1, SUB2], noise=1e-4)
    subsync = rj.classify_subsynchronous(data)
    # a housing point moving in x with a 1x line and a line on the Sub 2 whirl, known amplitudes
    time, speed = data["time"].values, data["speed_hz"].values
    dt = time[1] - time[0]
    sub2_phase = 2 * np.pi * np.cumsum(SUB2.freq_hz(speed)) * dt
    x = (HOUSING_1X * np.cos(data["rotation_angle"].values)
         + HOUSING_SUB2 * (speed >= 400.0) * np.cos(sub2_phase))
    n = time.size
    housing = rj.HousingResponse(
        time=time, shell_disp=np.zeros((n, 2, 2)),
        probe_disp=np.stack([x, 0 * x, 0 * x], axis=1)[:, None, :],
        clearance_outer=np.array([3e-5, 3e-5]), speed_hz=speed,
        bearing_names=("compressor", "turbine"), probe_names=("compressor",))
    tracks = order_tracks(data, subsync, housing, housing_modes_hz=[371.0, 917.0])
    return data, subsync, tracks


def _inside(tracks, low, high):
    return (tracks.speed_hz > low) & (tracks.speed_hz < high)


def test_tracks_read_the_known_amplitudes(case):
    _, _, tracks = case
    probe = "probe_disp[compressor_nose]"
    one_x = tracks.track(probe, "1x")
    # away from the whirls' switch-on at 150 and 400 Hz (a step inside a window smears)
    clear = (_inside(tracks, 60.0, 960.0) & ~_inside(tracks, 130.0, 170.0)
             & ~_inside(tracks, 380.0, 420.0))
    np.testing.assert_allclose(one_x[clear], PROBE_LEVER * UNBALANCE * C_INNER, rtol=0.02)
    for whirl, line, (low, high) in ((SUB1, "Sub 1", (200, 380)), (SUB2, "Sub 2", (450, 960))):
        values = tracks.track(probe, line)[_inside(tracks, low, high)]
        assert np.isfinite(values).mean() > 0.9
        np.testing.assert_allclose(values[np.isfinite(values)],
                                   PROBE_LEVER * whirl.amplitude * C_INNER, rtol=0.02)
    # no Sub 2 track before Sub 2 sets in, no Sub 3 at all
    assert np.isnan(tracks.track(probe, "Sub 2")[_inside(tracks, 60.0, 380.0)]).all()
    assert np.isnan(tracks.track(probe, "Sub 3")).all()
    point = "housing_disp[compressor].x"
    np.testing.assert_allclose(tracks.track(point, "1x")[clear], HOUSING_1X, rtol=0.02)
    sub2 = tracks.track(point, "Sub 2")[_inside(tracks, 450.0, 960.0)]
    np.testing.assert_allclose(sub2[np.isfinite(sub2)], HOUSING_SUB2, rtol=0.02)


def test_tracks_equal_the_waterfall_along_its_lines(case):
    data, subsync, tracks = case
    result = rj.waterfall(data, "probe_disp", "compressor_nose",
                          freq_max_hz=1.1 * float(data["speed_hz"].max()))
    np.testing.assert_array_equal(tracks.speed_hz, np.asarray(result.speed_hz))
    one_x = np.asarray(result.order_track(1.0))
    ours = tracks.track("probe_disp[compressor_nose]", "1x")
    np.testing.assert_allclose(np.nan_to_num(ours), one_x, rtol=1e-12)
    peak = result.line_peak(subsync.freq_hz[1])
    expected = np.where(np.asarray(peak.found), np.asarray(peak.amplitude), np.nan)
    np.testing.assert_allclose(tracks.track("probe_disp[compressor_nose]", "Sub 2"), expected,
                               rtol=1e-12)
    np.testing.assert_array_equal(tracks.line_hz[2], subsync.freq_hz[1])


def test_summary_dict_and_figure(case, tmp_path):
    data, _, tracks = case
    table = tracks.as_dict()
    assert len(table["speed_hz"]) == tracks.speed_hz.size
    assert set(table["amplitude_m"]) == set(tracks.channels)
    assert table["amplitude_m"]["probe_disp[compressor_nose]"]["Sub 3"][0] is None
    assert table["housing_modes_hz"] == [371.0, 917.0]
    result = rj.waterfall(data, "probe_disp", "compressor_nose")
    tracks.plot(tmp_path / "orders.png", waterfall=result)
    assert (tmp_path / "orders.png").stat().st_size > 20_000
    with pytest.raises(ValueError, match="line"):
        tracks.track("probe_disp[compressor_nose]", "Sub 4")
