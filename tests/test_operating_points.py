"""operating_points on synthetic run-ups with a known inner-film whirl (tests/runup_synthetic)."""

import numpy as np
import pytest
from runup_synthetic import Whirl, synthetic_runup

from rotorjax.analysis.operating_points import operating_points

WHIRL = Whirl("inner", "cylindrical", lambda s: 0.45 * s, (300.0, 700.0), 0.4)
WINDOW_S = 0.04


@pytest.fixture(scope="module")
def data():
    return synthetic_runup([WHIRL])  # 0 -> 1000 Hz in 2 s, ring at 0.25 x rotor speed


@pytest.mark.parametrize("one_bearing", [True, False])
def test_whirl_ring_ratio_and_eccentricities_at_chosen_speeds(data, one_bearing):
    if one_bearing:  # a Jeffcott rotor: its one bearing is classified on both sides
        data = data.isel(bearing=[0])
    points = operating_points(data, [200.0, 500.0, 650.0], window_s=WINDOW_S)
    np.testing.assert_allclose(points.ring_speed_ratio, 0.25, rtol=1e-12)
    # eccentricity: the mean of |offset + unbalance + whirl| over the window around t_s
    time, speed = data["time"].values, data["speed_hz"].values
    ecc = data["eccentricity_inner"].values[:, 0]
    for k, s in enumerate(points.speed_hz):
        near = np.abs(time - np.interp(s, speed, time)) <= WINDOW_S / 2
        assert points.eccentricity_inner[k] == pytest.approx(ecc[near].mean(), rel=1e-12)
    assert np.isnan(points.whirl_hz[0]) and np.isnan(points.whirl_amplitude[0])
    # within 0.1 bin: the whirl sweeps 9 Hz (a third of a bin) during a window
    np.testing.assert_allclose(points.whirl_hz[1:], [225.0, 292.5], atol=0.1 / WINDOW_S)
    np.testing.assert_allclose(points.whirl_amplitude[1:], 0.4, rtol=0.02)
    # the whirl stops at 700 Hz; the last window holding it ends within a window of it
    half_window_hz = 0.5 * WINDOW_S * 500.0
    assert 700.0 - half_window_hz <= points.whirl_end_hz <= 700.0 + half_window_hz
    assert "| 500 Hz | 0.2500 |" in points.table()


def test_bad_arguments_name_the_field(data):
    with pytest.raises(ValueError, match="speeds_hz"):
        operating_points(data, [1500.0], window_s=WINDOW_S)
    with pytest.raises(ValueError, match="bearing"):
        operating_points(data, [500.0], bearing="middle", window_s=WINDOW_S)
