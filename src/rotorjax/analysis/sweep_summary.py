"""The per-member numbers of a sweep: run-up summary, Sub 2 band, regimes over speed.

Each member of a sweep is a run-up; its entry in the sweep's summary table is
``{"parameters": {path: value}, "status": ..., <the run-up summary keys>}``
(:func:`rotorjax.analysis.summary.runup_summary`), plus the band of Sub 2 whirl
frequencies it showed. Its regimes over rotor speed (Sub 1/2/3 present or not,
:func:`rotorjax.analysis.subsync.classify_subsynchronous`) go into the stability map:
:func:`stability_dataset` puts every member on one rotor-speed axis.
"""

import json

import numpy as np
import xarray as xr

from rotorjax._version import __version__
from rotorjax.analysis.regimes import REGIMES, Regime
from rotorjax.analysis.subsync import classify_subsynchronous
from rotorjax.analysis.summary import runup_summary
from rotorjax.analysis.waterfall import as_dataset

SUB2_FREQ = "sub2_freq_hz"
"""The stability map's variable of the Sub 2 whirl frequency, next to the regimes'."""


def _bearing_pair(data) -> tuple[str, str]:
    """Compressor- and turbine-side bearing: the first and the last (one bearing: twice,
    so that every whirl counts as cylindrical, as it is on a Jeffcott rotor)."""
    names = [str(b) for b in data["bearing"].values]
    return names[0], names[-1]


def member_summary(result, parameters: dict):
    """``(entry, regimes)`` of one member's run-up ``result``.

    ``entry``: the summary-table row (JSON-able); a run too short to classify gets the
    numbers that exist and ``analysis_error`` saying why. ``regimes``: ``{"speed_hz",
    "sub1", "sub2", "sub3", "sub2_freq_hz"}`` per STFT window, or None.
    """
    data = as_dataset(result)
    info = result.attr("run_info") if "run_info" in data.attrs else {}
    try:
        subsync = classify_subsynchronous(data, bearings=_bearing_pair(data))
        summary = runup_summary(result, subsync)
        sub2 = subsync.freq_hz[Regime.SUB2.row]
        found = np.isfinite(sub2)
        summary["sub2_band_hz"] = ([float(sub2[found].min()), float(sub2[found].max())]
                                   if found.any() else None)
        regimes = {"speed_hz": np.asarray(subsync.speed_hz),
                   **{r.value: np.asarray(subsync.present[r.row], dtype=float)
                      for r in REGIMES},
                   SUB2_FREQ: np.asarray(sub2)}
    except Exception as error:  # noqa: BLE001 -- a run too short or broken to analyse
        speed = data["speed_hz"].values
        summary = {"rotorjax_version": __version__, "status": result.status,
                   "message": info.get("message", ""),
                   "speed_hz_max": float(np.nanmax(speed)) if speed.size else None,
                   "n_steps": info.get("num_steps"), "n_rejected_steps": info.get("num_rejected"),
                   "max_eccentricity_inner": float(data["eccentricity_inner"].max()),
                   "max_eccentricity_outer": float(data["eccentricity_outer"].max()),
                   "analysis_error": f"{type(error).__name__}: {error}"}
        regimes = None
    summary.pop("rotorjax_version", None)
    status = summary.pop("status", result.status)
    return {"parameters": dict(parameters), "status": status, **summary}, regimes


def stability_dataset(regimes, paths, values) -> xr.Dataset:
    """The members' regimes on one rotor-speed axis (the longest member's windows; a
    member's window nearest in speed, NaN beyond the speed it reached).

    Variables ``sub1``, ``sub2``, ``sub3`` (1 present, 0 absent) and ``sub2_freq_hz``
    over ``(member, speed_hz)``; coordinates: the parameter
    paths over ``member`` (attribute ``parameters``: their names, as JSON).
    """
    found = [r for r in regimes if r is not None]
    speed = max((r["speed_hz"] for r in found), key=len) if found else np.zeros(0)
    names = (*(r.value for r in REGIMES), SUB2_FREQ)
    out = {name: np.full((len(regimes), len(speed)), np.nan) for name in names}
    for i, r in enumerate(regimes):
        if r is None or not len(r["speed_hz"]):
            continue
        order = np.argsort(r["speed_hz"])
        s = r["speed_hz"][order]
        nearest = np.clip(np.searchsorted(s, speed), 0, len(s) - 1)
        left = np.clip(nearest - 1, 0, len(s) - 1)
        nearest = np.where(np.abs(s[left] - speed) < np.abs(s[nearest] - speed), left, nearest)
        reached = speed <= s[-1] + 0.5 * (np.median(np.diff(s)) if len(s) > 1 else 0.0)
        for name in names:
            out[name][i] = np.where(reached, r[name][order][nearest], np.nan)
    values = np.asarray(values, dtype=float).reshape(len(regimes), len(paths))
    coords = {"member": np.arange(len(regimes)), "speed_hz": speed,
              **{p: ("member", values[:, j]) for j, p in enumerate(paths)}}
    return xr.Dataset({n: (("member", "speed_hz"), out[n]) for n in names}, coords=coords,
                      attrs={"parameters": json.dumps(list(paths))})
