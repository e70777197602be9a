"""Order tracks: the amplitude of the 1x line and of each Sub line over rotor speed.

The paper reads its waterfalls (Schweizer et al., Figs. 4-8) along the excitation
lines: the synchronous 1x line of the unbalance and the subsynchronous whirls Sub 1/2/3,
where they cross the housing eigenfrequencies. An order track here is that reading,
taken from the waterfall itself (:mod:`rotorjax.analysis.waterfall`, same windows as
:func:`rotorjax.classify_subsynchronous`): per window, the largest bin within one bin of
the line, refined by the Hann peak interpolation of
:func:`rotorjax.analysis.waterfall.spectral_peak` (Grandke 1983), which removes the
scalloping loss, so a tone of amplitude ``A`` on the line reads ``A``.

- The 1x line is ``f = speed``; a Sub line is the whirl frequency measured by the Sub
  1/2/3 classification (NaN where that regime is absent, and so is its track).
- Rotor probes: the complex whirl ``x + i y`` (docs/results.md); the track is the
  forward-whirl amplitude at ``+f`` [m].
- Housing points and shells: each direction is a real signal, whose line splits into
  two halves at ``+-f``: the track is twice the ``+f`` value, the amplitude of the
  real oscillation [m].

Discrete post-processing of finished results (numpy around the jit-able waterfall).
"""

import equinox as eqx
import numpy as np

from rotorjax.analysis.regimes import REGIMES, Regime
from rotorjax.analysis.subsync import classify_subsynchronous
from rotorjax.analysis.waterfall import (
    DEFAULT_OVERLAP,
    as_dataset,
    default_window_s,
    sample_step,
    signal_waterfall,
    waterfall,
)

SYNCHRONOUS = "1x"
LINES = (SYNCHRONOUS, *(r.label for r in REGIMES))
"""The excitation lines: 1x, then each regime's ``Regime.label`` (``"Sub 1"``, ...)."""
SIGNIFICANT_DIGITS = 5
"""Digits kept in summary.json (the interpolated peak is good to ~1e-3 between bins)."""


class OrderTracks(eqx.Module):
    """Amplitude along the excitation lines, per channel and STFT window.

    ``speed_hz`` / ``time_s`` ``(n_windows,)``: rotor speed and time at each window
    centre; ``line_hz`` ``(n_lines, n_windows)``: the frequency of each line in
    :attr:`lines` order (NaN where absent); ``amplitude`` ``(n_channels, n_lines,
    n_windows)`` [m]: the amplitude read on each line (NaN where the line is absent or no
    spectral maximum lies on it); ``channels``: labels such as
    ``"probe_disp[compressor_nose]"`` or ``"housing_disp[compressor].x"``;
    ``housing_modes_hz``: housing eigenfrequencies for the figure (may be empty).
    """

    speed_hz: np.ndarray
    time_s: np.ndarray
    line_hz: np.ndarray
    amplitude: np.ndarray
    housing_modes_hz: np.ndarray
    channels: tuple[str, ...] = eqx.field(static=True)
    lines: tuple[str, ...] = eqx.field(static=True, default=LINES)

    def track(self, channel: str, line: Regime | str) -> np.ndarray:
        """Amplitude of ``line`` in ``channel`` over the windows (``line``: ``"1x"``, a
        :class:`rotorjax.Regime` or either spelling of its name)."""
        if channel not in self.channels:
            raise ValueError(f"channel: {channel!r}; known: {list(self.channels)}")
        if line not in self.lines:
            try:
                line = Regime.parse(line, "line").label
            except ValueError:
                pass  # the error below lists the known lines
        if line not in self.lines:
            raise ValueError(f"line: {line!r}; known: {list(self.lines)}")
        return self.amplitude[self.channels.index(channel), self.lines.index(line)]

    def as_dict(self) -> dict:
        """JSON-ready: speeds, line frequencies and each channel's tracks (None for NaN),
        to :data:`SIGNIFICANT_DIGITS` significant digits."""

        def listed(values):
            return [None if not np.isfinite(v) else float(f"{v:.{SIGNIFICANT_DIGITS}g}")
                    for v in np.asarray(values)]

        return {
            "speed_hz": listed(self.speed_hz),
            "line_hz": {line: listed(self.line_hz[k]) for k, line in enumerate(self.lines)},
            "amplitude_m": {
                channel: {line: listed(self.amplitude[c, k]) for k, line in enumerate(self.lines)}
                for c, channel in enumerate(self.channels)
            },
            "housing_modes_hz": [float(f) for f in np.asarray(self.housing_modes_hz)],
        }

    def plot(self, target=None, **kwargs):
        """The order-track figure (:func:`rotorjax.plots.orders.plot_order_tracks`)."""
        from rotorjax.plots.orders import plot_order_tracks

        return plot_order_tracks(self, target, **kwargs)


def line_amplitudes(result, line_hz, real_signal=False) -> np.ndarray:
    """``(n_lines, n_windows)`` amplitudes of a :class:`WaterfallResult` along each line
    (NaN where absent or no maximum lies within one bin of it); ``real_signal`` doubles
    them (the ``+f`` half of a real line)."""
    rows = []
    for line in np.asarray(line_hz):
        peak = result.line_peak(np.asarray(line, dtype=float))
        amplitude = np.where(np.asarray(peak.found), np.asarray(peak.amplitude), np.nan)
        rows.append((2.0 if real_signal else 1.0) * amplitude)
    return np.stack(rows)


def order_tracks(
    data,
    subsync=None,
    housing=None,
    *,
    housing_modes_hz=(),
    window_s: float | None = None,
    overlap: float = DEFAULT_OVERLAP,
) -> OrderTracks:
    """Order tracks of a run-up result (see the module docstring).

    ``data``: a run-up ``xarray.Dataset`` or ``RunUpResult``; ``subsync``: its
    :class:`rotorjax.SubsyncResult` (computed with the same ``window_s`` when None);
    ``housing``: a :class:`rotorjax.HousingResponse` of the same record (decoupled or
    coupled), whose measurement points (x, y, z) and bearing shells (x, y) are tracked
    too; ``housing_modes_hz``: housing eigenfrequencies for the figure.
    """
    data = as_dataset(data)
    time_s = np.asarray(data["time"].values, dtype=float)
    speed = np.asarray(data["speed_hz"].values, dtype=float)
    window_s = float(default_window_s(time_s, speed) if window_s is None else window_s)
    overlap = float(overlap)
    if subsync is None:
        subsync = classify_subsynchronous(data, window_s=window_s, overlap=overlap)
    freq_max_hz = 1.1 * float(np.max(speed))
    channels, amplitudes = [], []
    window_speed = window_time = line_hz = None
    for probe in [str(p) for p in data["probe"].values]:
        result = waterfall(data, "probe_disp", probe, window_s, overlap, freq_max_hz=freq_max_hz)
        if line_hz is None:
            window_speed, window_time = np.asarray(result.speed_hz), np.asarray(result.time_s)
            if np.asarray(subsync.speed_hz).shape != window_speed.shape:
                raise ValueError("subsync: its windows are not this waterfall's (another "
                                 "window_s or overlap?)")
            line_hz = np.vstack([window_speed[None, :], np.asarray(subsync.freq_hz)])
        channels.append(f"probe_disp[{probe}]")
        amplitudes.append(line_amplitudes(result, line_hz))
    if housing is not None:
        dt = sample_step(np.asarray(housing.time))
        signals = [(f"housing_disp[{name}].{d}", np.asarray(housing.probe_disp)[:, p, k])
                   for p, name in enumerate(housing.probe_names) for k, d in enumerate("xyz")]
        signals += [(f"shell_disp[{name}].{d}", np.asarray(housing.shell_disp)[:, b, k])
                    for b, name in enumerate(housing.bearing_names) for k, d in enumerate("xy")]
        for label, signal in signals:
            result = signal_waterfall(signal + 0j, speed, float(dt), window_s, overlap,
                                      freq_max_hz=freq_max_hz)
            channels.append(label)
            amplitudes.append(line_amplitudes(result, line_hz, real_signal=True))
    return OrderTracks(
        speed_hz=window_speed,
        time_s=window_time,
        line_hz=line_hz,
        amplitude=np.stack(amplitudes),
        housing_modes_hz=np.asarray(housing_modes_hz, dtype=float),
        channels=tuple(channels),
    )
