"""Resonance peaks of a housing response over a run-up (paper Sec. 3.1.2, Figs. 4 and 5).

A housing resonance is where an excitation line of the oil-film forces (the 1x line of
the unbalance, or a sub-synchronous whirl Sub 1/2/3) meets a housing eigenfrequency.
Method: the waterfall (STFT, :func:`rotorjax.analysis.waterfall.signal_waterfall`) of
one shell-displacement channel normalised by C_o (the paper reads the peaks off the
waterfall of the x displacement); per window the dominant spectral line (largest
positive-frequency peak, interpolated); the resonances are the prominent maxima of its
amplitude over the run-up (``scipy.signal.find_peaks``). Each peak is classified by its
response frequency: ``"1x"`` if it lies on the rotor speed, else the sub-synchronous
track it lies on (``subsync_tracks``: whirl frequency over rotor speed, e.g. from
``rotorjax.classify_subsynchronous``), and assigned the nearest housing eigenfrequency.
The shell deformation at a peak is the largest ``100 |(x, y)| / C_o`` of each shell
inside the peak's STFT window.

A weaker line can resonate while a stronger one dominates the spectrum (the paper's
1x x Mode-out I at ~910 Hz, under the Sub 2 whirl): so the amplitude along each
excitation line (1x and every sub-synchronous track) is tracked too, and its prominent
maxima where the line lies within ``mode_tolerance`` of a housing eigenfrequency are
resonances as well, unless the dominant-line search already found that (order, mode)
there.
"""

import equinox as eqx
import numpy as np
from jaxtyping import Array, Float

from rotorjax.analysis.regimes import REGIMES
from rotorjax.analysis.waterfall import (
    DEFAULT_OVERLAP,
    default_window_s,
    signal_waterfall,
)
from rotorjax.model.validation import sample_step

DEFAULT_MIN_PROMINENCE = 0.1  # of the largest dominant-line amplitude
DEFAULT_ORDER_TOLERANCE = 0.04  # relative frequency mismatch to call a line 1x or Sub n
DEFAULT_MODE_TOLERANCE = 0.05  # a tracked line resonates within this of an eigenfrequency
DEFAULT_LINE_FLOOR = 0.02  # of the largest dominant-line amplitude: below, a line is noise
SUBSYNC_NAMES = tuple(r.label for r in REGIMES)
"""The order names of the sub-synchronous tracks of a classification: ``Regime.label``."""


class HousingResonances(eqx.Module):
    """The resonance peaks found in a housing response, in order of rotor speed.

    Per peak: ``speed_hz``, ``time_s`` (window centre), ``amplitude`` (of the analysed
    channel, units of C_o, the real signal's amplitude), ``frequency_hz`` (response
    frequency), ``order`` (``"1x"``, ``"Sub 2"``, ... or ``"?"``), ``mode_index`` /
    ``mode_name`` / ``mode_frequency_hz`` (nearest housing mode) and
    ``shell_deformation_percent`` ``(n_peaks, n_bearing)``. ``background_percent``
    ``(n_bearing,)``: the median over all windows of each window's largest shell
    deformation (resonances fill only a small part of a run-up, so this is the level
    away from them).
    """

    speed_hz: Float[Array, " n_peaks"]
    time_s: Float[Array, " n_peaks"]
    amplitude: Float[Array, " n_peaks"]
    frequency_hz: Float[Array, " n_peaks"]
    mode_frequency_hz: Float[Array, " n_peaks"]
    shell_deformation_percent: Float[Array, "n_peaks n_bearing"]
    background_percent: Float[Array, " n_bearing"]
    order: tuple[str, ...] = eqx.field(static=True)
    mode_index: tuple[int, ...] = eqx.field(static=True)
    mode_name: tuple[str, ...] = eqx.field(static=True)
    bearing_names: tuple[str, ...] = eqx.field(static=True)

    def table(self):
        """One dict per peak (JSON-ready), e.g. for ``summary.json``."""
        return [
            {
                "speed_hz": float(self.speed_hz[k]),
                "time_s": float(self.time_s[k]),
                "order": self.order[k],
                "frequency_hz": float(self.frequency_hz[k]),
                "mode": self.mode_name[k],
                "mode_frequency_hz": float(self.mode_frequency_hz[k]),
                "amplitude_C_o": float(self.amplitude[k]),
                "shell_deformation_percent": {
                    name: float(self.shell_deformation_percent[k, b])
                    for b, name in enumerate(self.bearing_names)
                },
            }
            for k in range(len(self.order))
        ]


def _tracks(subsync_tracks):
    """``{name: (speed_hz, whirl_freq_hz)}`` from a mapping or a Sub 1/2/3 classification."""
    if subsync_tracks is None:
        return {}
    if hasattr(subsync_tracks, "freq_hz") and hasattr(subsync_tracks, "speed_hz"):
        freq = np.asarray(subsync_tracks.freq_hz)
        return {name: (np.asarray(subsync_tracks.speed_hz), freq[r])
                for r, name in enumerate(SUBSYNC_NAMES[: freq.shape[0]])}
    return {name: (np.asarray(s, dtype=float), np.asarray(f, dtype=float))
            for name, (s, f) in dict(subsync_tracks).items()}


def classify_order(frequency_hz, speed_hz, tracks, tolerance=DEFAULT_ORDER_TOLERANCE):
    """``"1x"``, the name of the nearest sub-synchronous track within ``tolerance``, or ``"?"``.

    A track's whirl frequency is interpolated at ``speed_hz`` (NaN where it is absent).
    """
    if abs(frequency_hz / speed_hz - 1.0) < tolerance:
        return "1x"
    best, best_error = "?", tolerance
    for name, track in tracks.items():
        whirl_here = _track_at(track, speed_hz)
        error = abs(frequency_hz / whirl_here - 1.0) if np.isfinite(whirl_here) else np.inf
        if error < best_error:
            best, best_error = name, error
    return best


def _track_at(track, speed_hz):
    """Whirl frequency of a ``(speed_hz, whirl_freq_hz)`` track at ``speed_hz`` (NaN outside)."""
    speeds, whirl = track
    order = np.argsort(speeds)
    return np.interp(speed_hz, speeds[order], whirl[order], left=np.nan, right=np.nan)


def shell_waterfall(response, bearing="compressor", axis="x", window_s=None):
    """Waterfall of one shell channel of a HousingResponse, normalised by C_o (the
    channel the paper reads its peaks from), with the default window
    ``1/sqrt(ramp rate)``. Plain numpy inputs (concrete values)."""
    time_s = np.asarray(response.time, dtype=float)
    speed_hz = np.asarray(response.speed_hz, dtype=float)
    dt = sample_step(time_s)
    window_s = float(default_window_s(time_s, speed_hz) if window_s is None else window_s)
    b = response.bearing_names.index(bearing)
    signal = np.asarray(response.shell_disp_normalised)[:, b, "xy".index(axis)]
    return signal_waterfall(signal + 0j, speed_hz, dt, window_s, start_time_s=time_s[0],
                            channel=f"{bearing} shell {axis}", unit="C_o")


def _line_resonances(result, window_speed, tracks, modes_hz, floor, min_prominence,
                     mode_tolerance):
    """``(window, order, frequency_hz, amplitude)`` of the resonances along each line."""
    import scipy.signal  # here: its import costs 0.65 s of every process's start

    found = []
    for name in ("1x", *tracks):
        line = window_speed if name == "1x" else _track_at(tracks[name], window_speed)
        peak = result.line_peak(line, half_width_bins=1.5)
        amplitude = np.where(np.asarray(peak.found), 2.0 * np.asarray(peak.amplitude), 0.0)
        if amplitude.max() <= floor:
            continue
        index, _ = scipy.signal.find_peaks(
            amplitude, height=floor, prominence=min_prominence * amplitude.max())
        for w in index:
            f = float(np.asarray(peak.freq_hz)[w])
            if np.min(np.abs(modes_hz - f) / modes_hz) < mode_tolerance:
                found.append((int(w), name, f, float(amplitude[w])))
    return found


def find_housing_resonances(
    response,
    housing_frequencies_hz,
    *,
    mode_names=None,
    subsync_tracks=None,
    bearing="compressor",
    axis="x",
    window_s=None,
    min_prominence=DEFAULT_MIN_PROMINENCE,
    order_tolerance=DEFAULT_ORDER_TOLERANCE,
    mode_tolerance=DEFAULT_MODE_TOLERANCE,
    line_floor=DEFAULT_LINE_FLOOR,
) -> HousingResonances:
    """Resonance peaks of a :class:`rotorjax.dynamics.housing_response.HousingResponse`.

    ``housing_frequencies_hz``: the housing eigenfrequencies (or a
    :class:`rotorjax.model.housing.HousingModeLabels`, which also gives the names);
    ``subsync_tracks``: ``{"Sub 2": (speed_hz, whirl_freq_hz), ...}`` or a
    ``SubsyncResult``; ``bearing`` / ``axis``: the analysed shell channel;
    ``window_s``: STFT window (default ``1/sqrt(ramp rate)``); ``min_prominence``:
    a peak must rise this fraction of the largest amplitude (of the dominant line, or
    of the tracked line) above its surroundings; ``mode_tolerance`` / ``line_floor``:
    a tracked line's peak counts within this relative distance of an eigenfrequency
    and above this fraction of the largest dominant-line amplitude.
    Needs the rotor speed in the response. Plain numpy (concrete values).
    """
    import scipy.signal  # here: its import costs 0.65 s of every process's start

    if response.speed_hz is None:
        raise ValueError("find_housing_resonances: the response has no speed_hz")
    if hasattr(housing_frequencies_hz, "frequencies_hz"):
        mode_names = housing_frequencies_hz.name if mode_names is None else mode_names
        housing_frequencies_hz = housing_frequencies_hz.frequencies_hz
    modes_hz = np.asarray(housing_frequencies_hz, dtype=float)
    names = tuple(mode_names) if mode_names is not None else tuple(
        f"mode {k}" for k in range(len(modes_hz)))
    time_s = np.asarray(response.time, dtype=float)
    dt = sample_step(time_s)
    window_s = float(default_window_s(time_s, np.asarray(response.speed_hz, dtype=float))
                     if window_s is None else window_s)
    result = shell_waterfall(response, bearing, axis, window_s)
    freq = np.asarray(result.freq_hz)
    df = freq[1] - freq[0]
    n_windows = len(result.speed_hz)
    # positive frequencies, clear of the static offset and its window leakage
    peak = result.peak(np.full(n_windows, 2.0 * df), np.full(n_windows, freq.max()))
    amplitude = 2.0 * np.asarray(peak.amplitude)  # a real line splits into +-f halves
    amplitude = np.where(np.asarray(peak.found), amplitude, 0.0)
    window_speed = np.asarray(result.speed_hz)
    index, _ = scipy.signal.find_peaks(amplitude, prominence=min_prominence * amplitude.max())
    deformation = np.asarray(response.shell_deformation_percent)  # (time, bearing)
    half = int(round(0.5 * window_s / dt))
    centre = np.searchsorted(time_s, np.asarray(result.time_s))
    per_window = np.stack([deformation[max(c - half, 0): c + half + 1].max(axis=0)
                           for c in centre])
    tracks = _tracks(subsync_tracks)
    peaks = []  # (window, order, frequency, amplitude, mode)
    for w in index:
        f = float(np.asarray(peak.freq_hz)[w])
        peaks.append((int(w), classify_order(f, window_speed[w], tracks, order_tolerance), f,
                      float(amplitude[w]), int(np.argmin(np.abs(modes_hz - f)))))
    window_step = max(int(np.ceil(1.0 / (1.0 - DEFAULT_OVERLAP))), 1)
    for w, order, f, a in _line_resonances(result, window_speed, tracks, modes_hz,
                                           line_floor * amplitude.max(), min_prominence,
                                           mode_tolerance):
        mode = int(np.argmin(np.abs(modes_hz - f)))
        if not any(o == order and m == mode and abs(v - w) <= window_step
                   for v, o, _, _, m in peaks):
            peaks.append((w, order, f, a, mode))
    peaks.sort()
    index = np.array([p[0] for p in peaks], dtype=int)
    orders = [p[1] for p in peaks]
    mode_index = [p[4] for p in peaks]
    return HousingResonances(
        speed_hz=window_speed[index],
        time_s=np.asarray(result.time_s)[index],
        amplitude=np.array([p[3] for p in peaks]),
        frequency_hz=np.array([p[2] for p in peaks]),
        mode_frequency_hz=modes_hz[mode_index],
        shell_deformation_percent=per_window[index],
        background_percent=np.median(per_window, axis=0),
        order=tuple(orders),
        mode_index=tuple(mode_index),
        mode_name=tuple(names[k] for k in mode_index),
        bearing_names=response.bearing_names,
    )
