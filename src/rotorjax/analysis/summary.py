"""The key numbers of a run-up, as the main command reports them in summary.json."""

import numpy as np

from rotorjax._version import __version__
from rotorjax.analysis.subsync import classify_subsynchronous
from rotorjax.analysis.waterfall import as_dataset

# Rotor speeds [Hz] at which the paper quotes the Sub 2 whirl frequency (TARGETS.md).
SUB2_REPORT_SPEEDS_HZ = (630.0, 2170.0)
RING_SPEED_REPORT_HZ = 1000.0


def _ring_speed_ratio_near(data, target_hz, half_width_hz=25.0):
    """Mean ring speed ratio of all bearings over the samples within target +- half width."""
    speed = data["speed_hz"].values
    near = np.abs(speed - target_hz) <= half_width_hz
    if not near.any():
        return None
    ring = data["ring_speed_hz"].values[near].mean(axis=1)
    return float(np.mean(ring / speed[near]))


def runup_summary(result, subsync=None) -> dict:
    """summary.json of a run-up: status, run statistics, Sub 1/2/3 speeds, eccentricities.

    ``subsync``: a :class:`SubsyncResult` of ``result`` (computed when not given).
    Values are SI / Hz / dimensionless; ``None`` where a regime does not occur or the
    run did not reach the speed.
    """
    data = as_dataset(result)
    subsync = classify_subsynchronous(data) if subsync is None else subsync
    info = result.attr("run_info") if hasattr(result, "attr") else {}
    speed = data["speed_hz"].values

    def freq(speed_hz):
        return subsync.frequency_at("sub2", speed_hz) if speed.max() >= speed_hz else None

    summary = {
        "rotorjax_version": __version__,
        "speed_hz_max": float(speed.max()),
        "wall_time_s": info.get("wall_time_s"),
        "n_steps": info.get("num_steps"),
        "n_rejected_steps": info.get("num_rejected"),
        "status": data.attrs.get("status", info.get("status")),
        "message": info.get("message", ""),
        "sub1_onset_hz": subsync.sub1_onset_hz,
        "sub1_to_sub2_hz": subsync.sub1_to_sub2_hz,
        "sub3_onset_hz": subsync.sub3_onset_hz,
        "sub2_freq_at_630hz": freq(SUB2_REPORT_SPEEDS_HZ[0]),
        "sub2_freq_at_2170hz": freq(SUB2_REPORT_SPEEDS_HZ[1]),
        "max_eccentricity_inner": float(data["eccentricity_inner"].max()),
        "max_eccentricity_outer": float(data["eccentricity_outer"].max()),
        "ring_speed_ratio_at_1000hz": _ring_speed_ratio_near(data, RING_SPEED_REPORT_HZ),
    }
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in summary.items()}
