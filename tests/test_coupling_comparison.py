"""Decoupled vs coupled comparison tables from two run-up summaries."""

import pytest

from rotorjax.analysis.coupling_comparison import (
    compare_couplings,
    comparison_markdown,
    pair_resonances,
)


def _peak(speed, order, mode, amplitude, frequency=None):
    return {"speed_hz": speed, "time_s": speed / 350.0, "order": order, "mode": mode,
            "frequency_hz": speed if frequency is None else frequency,
            "mode_frequency_hz": 0.0, "amplitude_C_o": amplitude,
            "shell_deformation_percent": {"compressor": 1.0, "turbine": 0.5}}


DECOUPLED = {
    "sub1_onset_hz": 94.0, "sub1_to_sub2_hz": 482.0, "max_eccentricity_inner": 0.70,
    "housing_resonances": [
        _peak(385.0, "1x", "Mode-in I", 0.02),
        _peak(630.0, "Sub 2", "Mode-in I", 0.13, 371.0),
        _peak(2170.0, "Sub 2", "Mode-out I", 0.05, 917.0),
        _peak(910.0, "1x", "Mode-out I", 0.01),
    ],
}
COUPLED = {
    "sub1_onset_hz": 95.0, "sub1_to_sub2_hz": 480.0, "max_eccentricity_inner": 0.71,
    "housing_resonances": [
        _peak(386.0, "1x", "Mode-in I", 0.019),
        _peak(648.0, "Sub 2", "Mode-in I", 0.11, 369.0),
        _peak(2275.0, "Sub 2", "Mode-out I", 0.04, 915.0),
    ],
}


def test_peaks_pair_by_order_and_mode_despite_speed_shifts():
    pairs = pair_resonances(DECOUPLED["housing_resonances"], COUPLED["housing_resonances"])
    assert [(p["order"], p["mode"]) for p in pairs] == [
        ("1x", "Mode-in I"), ("Sub 2", "Mode-in I"), ("1x", "Mode-out I"),
        ("Sub 2", "Mode-out I")]
    missing = pairs[2]
    assert missing["decoupled"]["speed_hz"] == 910.0 and missing["coupled"] is None


def test_comparison_gives_shifts_ratios_and_rotor_numbers():
    comparison = compare_couplings(DECOUPLED, COUPLED)
    sub2_in = comparison["resonances"][1]
    assert sub2_in["speed_shift_hz"] == pytest.approx(18.0)
    assert sub2_in["amplitude_ratio"] == pytest.approx(0.11 / 0.13)
    assert sub2_in["frequency_hz_coupled"] == 369.0
    assert comparison["resonances"][2]["speed_shift_hz"] is None
    assert comparison["rotor"]["sub1_to_sub2_hz"] == {"decoupled": 482.0, "coupled": 480.0}
    assert comparison["rotor"]["sub3_onset_hz"] == {"decoupled": None, "coupled": None}
    table = comparison_markdown(comparison)
    assert "| Sub 2 x Mode-out I | 2170 | 2275 | 105 |" in table
    assert "| 1x x Mode-out I | 910 | - | - |" in table
    assert "| max_eccentricity_inner | 0.700 | 0.710 |" in table


def test_a_summary_without_housing_resonances_is_refused():
    with pytest.raises(ValueError, match="coupled summary has no housing_resonances"):
        compare_couplings(DECOUPLED, {"sub1_onset_hz": 94.0})
