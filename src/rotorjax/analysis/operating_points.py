"""Run-up quantities at chosen rotor speeds: ring speed ratio, eccentricities, inner whirl.

For each speed ``s`` of a run-up (rotor speed increasing), the moment ``t_s`` the rotor
passes ``s`` and the interval ``|t - t_s| <= T / 2`` of one STFT window length ``T``
around it give (one bearing):

- ring speed ratio: the median of ``ring_speed_hz / speed_hz`` over the samples of
  the interval;
- mean inner and outer eccentricity: the means over those samples;
- inner-film whirl: frequency [Hz] and amplitude (inner-film relative motion
  ``(journal - ring) / C_i`` at the whirl's bin) as classified by
  :func:`rotorjax.analysis.subsync.classify_subsynchronous` (the peak of the journal
  whirl ``x + i y`` in the inner-film band, Hann window of length ``T``, 75 % overlap),
  the median over the windows centred in the interval; NaN where the inner-film whirl
  (Sub 1 or Sub 2) is absent from the majority of those windows;
- whirl end: the last rotor speed of the last persistent inner-film whirl run.

A machine with one bearing (a Jeffcott rotor whose bearing stands for both) is
classified with that bearing on both sides: the whirl of two identical journals moving
together is cylindrical, so its inner-film whirl counts as Sub 2.

Numpy code over finished results (not jit-able), like :mod:`rotorjax.analysis.subsync`.
"""

import equinox as eqx
import numpy as np

from rotorjax.analysis.regimes import Regime
from rotorjax.analysis.subsync import DEFAULT_THRESHOLD, classify_subsynchronous
from rotorjax.analysis.waterfall import as_dataset, default_window_s

INNER_REGIMES = (Regime.SUB1, Regime.SUB2)
"""The inner-film whirls (conical and cylindrical)."""
TABLE_HEADER = ["| rotor speed | ring speed ratio | mean inner ecc. | mean outer ecc. | "
                "inner-film whirl | its amplitude / C_i |", "| --- | --- | --- | --- | --- | --- |"]
"""The Markdown header of :meth:`OperatingPoints.table`."""


class OperatingPoints(eqx.Module):
    """The quantities of the module docstring, one entry per requested rotor speed."""

    speed_hz: np.ndarray
    ring_speed_ratio: np.ndarray
    eccentricity_inner: np.ndarray
    eccentricity_outer: np.ndarray
    whirl_hz: np.ndarray
    """Inner-film whirl frequency [Hz], NaN where there is none."""
    whirl_amplitude: np.ndarray
    """Its inner-film relative amplitude [C_i], NaN where there is none."""
    whirl_end_hz: float | None
    """Last rotor speed of the last persistent inner-film whirl (None without one)."""
    window_s: float

    def table(self) -> str:
        """A Markdown table of the points and the whirl end."""
        lines = list(TABLE_HEADER)
        for k, speed in enumerate(self.speed_hz):
            whirl = self.whirl_hz[k]
            whirl_text = "-" if np.isnan(whirl) else f"{whirl:.1f} Hz ({whirl / speed:.3f}x)"
            amp = self.whirl_amplitude[k]
            amp_text = "-" if np.isnan(amp) else f"{amp:.3f}"
            lines.append(f"| {speed:g} Hz | {self.ring_speed_ratio[k]:.4f} | "
                         f"{self.eccentricity_inner[k]:.3f} | {self.eccentricity_outer[k]:.3f} | "
                         f"{whirl_text} | {amp_text} |")
        end = "none" if self.whirl_end_hz is None else f"{self.whirl_end_hz:.1f} Hz"
        lines.append(f"\nInner-film whirl ends at {end} ({1e3 * self.window_s:.0f} ms Hann STFT).")
        return "\n".join(lines)


def _passing_time(time_s, speed_hz, speed) -> float:
    above = np.flatnonzero(speed_hz >= speed)
    if above.size == 0 or (above[0] == 0 and speed_hz[0] > speed):
        raise ValueError(f"speeds_hz: the run-up does not pass {speed} Hz "
                         f"(it covers {speed_hz.min():g} .. {speed_hz.max():g} Hz)")
    k = above[0]
    if k == 0:
        return float(time_s[0])
    s0, s1 = speed_hz[k - 1], speed_hz[k]
    return float(time_s[k - 1] + (speed - s0) / (s1 - s0) * (time_s[k] - time_s[k - 1]))


def operating_points(data, speeds_hz, *, bearing: str | None = None,
                     window_s: float | None = None,
                     threshold: float = DEFAULT_THRESHOLD) -> OperatingPoints:
    """The module docstring's quantities of ``bearing`` (default the first) at ``speeds_hz``.

    ``data``: a run-up ``xarray.Dataset`` or ``RunUpResult`` (speed increasing through
    each requested speed); ``window_s=None`` uses
    :func:`rotorjax.analysis.waterfall.default_window_s`; ``threshold``: the whirl
    amplitude [clearance] counted as present (as in ``classify_subsynchronous``).
    """
    data = as_dataset(data)
    names = [str(b) for b in data["bearing"].values]
    bearing = names[0] if bearing is None else bearing
    if bearing not in names:
        raise ValueError(f"bearing: {bearing!r} is not a bearing of the run; known: {names}")
    if len(names) == 1:
        pair = (bearing, bearing)
    elif len(names) == 2:
        pair = tuple(names)
    else:
        raise ValueError(f"data: operating_points handles one or two bearings, got {names}")
    time_s = np.asarray(data["time"].values, dtype=float)
    speed_hz = np.asarray(data["speed_hz"].values, dtype=float)
    if window_s is None:
        window_s = default_window_s(time_s, speed_hz)
    window_s = float(window_s)
    sub = classify_subsynchronous(data, window_s=window_s, bearings=pair, threshold=threshold)
    rows = [r.row for r in INNER_REGIMES]
    inner_present = sub.present[rows].any(axis=0)
    whirl_freq = np.where(sub.present[rows[0]], sub.freq_hz[rows[0]], sub.freq_hz[rows[1]])
    whirl_amp = np.where(sub.present[rows[0]], sub.amplitude[rows[0]], sub.amplitude[rows[1]])

    at = data.sel(bearing=bearing)
    ring_ratio = np.asarray(at["ring_speed_hz"].values) / np.where(speed_hz > 0, speed_hz, np.nan)
    ecc_inner = np.asarray(at["eccentricity_inner"].values)
    ecc_outer = np.asarray(at["eccentricity_outer"].values)
    speeds = np.atleast_1d(np.asarray(speeds_hz, dtype=float))
    out = {k: np.full(speeds.shape, np.nan) for k in
           ("ring", "inner", "outer", "whirl_hz", "whirl_amp")}
    for k, speed in enumerate(speeds):
        t_s = _passing_time(time_s, speed_hz, speed)
        samples = np.abs(time_s - t_s) <= 0.5 * window_s
        out["ring"][k] = np.nanmedian(ring_ratio[samples])
        out["inner"][k] = ecc_inner[samples].mean()
        out["outer"][k] = ecc_outer[samples].mean()
        windows = np.abs(sub.time_s - t_s) <= 0.5 * window_s
        found = windows & inner_present & np.isfinite(whirl_freq)
        if found.sum() > 0.5 * windows.sum():
            out["whirl_hz"][k] = np.median(whirl_freq[found])
            out["whirl_amp"][k] = np.median(whirl_amp[found])
    ends = [sub.offset_hz(r) for r in INNER_REGIMES]
    ends = [e for e in ends if e is not None]
    return OperatingPoints(
        speed_hz=speeds, ring_speed_ratio=out["ring"], eccentricity_inner=out["inner"],
        eccentricity_outer=out["outer"], whirl_hz=out["whirl_hz"], whirl_amplitude=out["whirl_amp"],
        whirl_end_hz=max(ends) if ends else None, window_s=window_s,
    )
