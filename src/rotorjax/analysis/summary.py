"""The key numbers of a run-up, as the main command reports them in summary.json."""

import numpy as np

from rotorjax._version import __version__
from rotorjax.analysis.regimes import Regime
from rotorjax.analysis.subsync import classify_subsynchronous
from rotorjax.analysis.waterfall import as_dataset
from rotorjax.dynamics.coupling import Coupling

# Rotor speeds [Hz] at which the paper quotes the Sub 2 whirl frequency (docs/targets.md).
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


THRESHOLD_LOW_HZ = 10.0
"""Lowest speed of the threshold search [Hz] (the preset's orbit is stable there)."""


def onset_tolerance(result) -> dict:
    """The solver and tolerances of a run-up, which its onset speeds depend on.

    A run-up onset is where a growing whirl first reaches the detection amplitude; near
    a slow loss of stability the integration error seeds the whirl, so the onset moves
    with (rtol, atol) (issue 16: 372, 403, 416 Hz for 1e-4, 1e-6, 1e-8 on its Jeffcott
    system). ``None`` values where the result does not record its settings.
    """
    solver = result.attr("solver") if hasattr(result, "attr") else None
    solver = solver if isinstance(solver, dict) else {}
    return {key: solver.get(key) for key in ("solver", "rtol", "atol")}


def threshold_summary(threshold) -> dict:
    """summary.json entries of a :class:`~rotorjax.analysis.orbit_stability.StabilityThreshold`:
    the tolerance-free Sub 1 threshold (the synchronous orbit's Floquet stability)."""
    return {"sub1_threshold": None if threshold is None else threshold.as_dict()}


def synchronous_threshold_for_summary(model, speed_max_hz, coupling=Coupling.RIGID):
    """The synchronous orbit's stability threshold over THRESHOLD_LOW_HZ .. ``speed_max_hz``
    (:func:`rotorjax.analysis.orbit_stability.synchronous_stability_threshold`, default
    settings: 8 grid speeds, Brent to 0.1 Hz); ``threshold_summary`` of it."""
    from rotorjax.analysis.orbit_stability import synchronous_stability_threshold

    return threshold_summary(synchronous_stability_threshold(
        model, (THRESHOLD_LOW_HZ, speed_max_hz), coupling=coupling))


def runup_summary(result, subsync=None, threshold=None) -> dict:
    """summary.json of a run-up: status, run statistics, Sub 1/2/3 speeds, eccentricities.

    ``subsync``: a :class:`SubsyncResult` of ``result`` (computed when not given).
    ``threshold``: a :class:`~rotorjax.analysis.orbit_stability.StabilityThreshold` of
    the model (``sub1_threshold``: None when not given). The run-up onsets come with
    ``onset_tolerance``, the solver settings they depend on (:func:`onset_tolerance`).
    Values are SI / Hz / dimensionless; ``None`` where a regime does not occur or the
    run did not reach the speed.
    """
    data = as_dataset(result)
    subsync = classify_subsynchronous(data) if subsync is None else subsync
    info = result.attr("run_info") if hasattr(result, "attr") else {}
    speed = data["speed_hz"].values

    def freq(speed_hz):
        return subsync.frequency_at(Regime.SUB2, speed_hz) if speed.max() >= speed_hz else None

    summary = {
        "rotorjax_version": __version__,
        "speed_hz_max": float(speed.max()),
        "wall_time_s": info.get("wall_time_s"),
        "n_steps": info.get("num_steps"),
        "n_rejected_steps": info.get("num_rejected"),
        "status": data.attrs.get("status", info.get("status")),
        "message": info.get("message", ""),
        "sub1_onset_hz": subsync.sub1_onset_hz,
        "onset_tolerance": onset_tolerance(result),
        **threshold_summary(threshold),
        "sub1_to_sub2_hz": subsync.sub1_to_sub2_hz,
        "sub3_onset_hz": subsync.sub3_onset_hz,
        "sub2_freq_at_630hz": freq(SUB2_REPORT_SPEEDS_HZ[0]),
        "sub2_freq_at_2170hz": freq(SUB2_REPORT_SPEEDS_HZ[1]),
        "max_eccentricity_inner": float(data["eccentricity_inner"].max()),
        "max_eccentricity_outer": float(data["eccentricity_outer"].max()),
        "ring_speed_ratio_at_1000hz": _ring_speed_ratio_near(data, RING_SPEED_REPORT_HZ),
    }
    return {k: (float(v) if isinstance(v, np.floating) else v) for k, v in summary.items()}
