"""The Fig. 3-like run-up figure and the envelope decimation it draws with."""

import numpy as np
import pytest
from runup_synthetic import Whirl, synthetic_runup

import rotorjax  # noqa: F401  (float64)
from rotorjax.plots.runup import envelope_decimate, plot_runup

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def test_envelope_decimation_keeps_every_bucket_extreme():
    rng = np.random.default_rng(1)
    time = np.arange(200_001) * 1e-5
    values = np.sin(2 * np.pi * 3000 * time) * (1 + time) + 0.01 * rng.standard_normal(time.size)
    thin_time, thin_values = envelope_decimate(time, values, 4000)
    assert thin_values.size <= 4000 and np.all(np.diff(thin_time) >= 0)
    assert thin_values.max() == values.max() and thin_values.min() == values.min()
    edges = np.linspace(0, values.size, 2001).astype(int)
    for bucket in (0, 777, 1999):
        piece = values[edges[bucket] : edges[bucket + 1]]
        pair = thin_values[2 * bucket : 2 * bucket + 2]
        assert sorted(pair) == [piece.min(), piece.max()]
    short_time, short_values = envelope_decimate(time[:100], values[:100], 4000)
    np.testing.assert_array_equal(short_values, values[:100])
    with pytest.raises(ValueError, match="max_points"):
        envelope_decimate(time, values, 1)


def test_plot_runup_writes_a_png(tmp_path):
    data = synthetic_runup(
        [
            Whirl("inner", "conical", lambda s: 0.45 * s, (150.0, 400.0), 0.5),
            Whirl("inner", "cylindrical", lambda s: 200.0 + 0.2 * s, (400.0, 1e9), 0.4),
        ],
        duration_s=1.0,
        speed_max_hz=800.0,
    )
    path = tmp_path / "runup.png"
    assert plot_runup(data, path) == path
    assert path.read_bytes()[:8] == PNG_SIGNATURE and path.stat().st_size > 50_000
    with pytest.raises(ValueError, match="probe"):
        plot_runup(data, tmp_path / "other.png", probe="turbine_nut")
