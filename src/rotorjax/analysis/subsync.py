"""Sub 1 / Sub 2 / Sub 3: the subsynchronous regimes of a floating-ring-bearing run-up.

Method (described below) after Schweizer et al., Sec. 3.1.1 and Fig. 3, and Schweizer
(2009), "Dynamics and stability of turbocharger rotors", Arch. Appl. Mech. 80:

1. Waterfalls (same windows for all, :mod:`rotorjax.analysis.waterfall`) of the
   compressor and turbine journal whirl, of the inner-film relative motion
   (journal - ring) / C_i and of the outer-film relative motion (ring - shell) / C_o.
2. Per window, the peak of the summed journal amplitude spectra in the inner-film band
   (:data:`INNER_BAND`, x rotor speed) and, separately, in the outer-film band
   (:data:`OUTER_BAND`); the bins of the static offset and of the 1x line are left out
   (:func:`rotorjax.analysis.waterfall.band_peak`).
3. Mode shape at the peak bin: the phase between the compressor-side and turbine-side
   journal coefficients, below :data:`CONICAL_PHASE_DEG` cylindrical, above conical.
4. Film at the peak bin: inner if the inner relative-motion amplitudes (summed over
   both bearings, in units of C_i) exceed the outer ones (in units of C_o).
5. Sub 1 = conical + inner, Sub 2 = cylindrical + inner, Sub 3 = conical + outer
   (:data:`REGIME_OF`); a regime is present in a window when its peak amplitude, the
   larger of the two bearings' relative motion in the deciding film (in units of that
   film's clearance), reaches ``threshold`` (default :data:`DEFAULT_THRESHOLD`, 5 % of
   the clearance). A cylindrical outer-film whirl is none of the three.
6. Persistence: gaps of at most ``max_gap_windows`` windows are bridged, then runs
   shorter than ``min_windows`` windows are dropped as spurious. With the default
   window (1/sqrt(ramp rate)) and 75 % overlap, 4 windows are one window length, about
   20 Hz of rotor speed at 350 Hz/s.

This is discrete classification over finished results: numpy code, not jit-able (the
waterfalls it uses are).
"""

import equinox as eqx
import numpy as np
import scipy.ndimage

from rotorjax.analysis.regimes import REGIMES, Regime
from rotorjax.analysis.waterfall import (
    DEFAULT_OVERLAP,
    as_dataset,
    band_peak,
    default_window_s,
    waterfall,
)

INNER_BAND = (0.25, 0.8)
"""Inner-film whirl band, x rotor speed: near (Omega + w_R) / 2 (docs/physics.md)."""
OUTER_BAND = (0.04, 0.22)
"""Outer-film whirl band, x rotor speed: near w_R / 2 (docs/physics.md)."""
CONICAL_PHASE_DEG = 90.0
DEFAULT_THRESHOLD = 0.05
DEFAULT_MIN_WINDOWS = 4
DEFAULT_MAX_GAP_WINDOWS = 1
REGIME_OF = {("conical", "inner"): Regime.SUB1.code, ("cylindrical", "inner"): Regime.SUB2.code,
             ("conical", "outer"): Regime.SUB3.code}
"""Regime code (1, 2, 3 for Sub 1, 2, 3; 0 none) of each (mode shape, film)."""


class BandClassification(eqx.Module):
    """Per-window peak of one band and how it was classified (for diagnosis).

    ``freq_hz``: peak whirl frequency; ``amplitude``: the larger bearing's relative
    motion at the peak in the deciding film, in units of its clearance; ``phase_deg``:
    |phase(compressor journal) - phase(turbine journal)| in [0, 180];
    ``film_ratio``: summed inner (/C_i) over summed outer (/C_o) amplitude;
    ``regime``: 1, 2, 3 for Sub 1, 2, 3 and 0 where no regime is present.
    """

    freq_hz: np.ndarray
    amplitude: np.ndarray
    phase_deg: np.ndarray
    film_ratio: np.ndarray
    regime: np.ndarray


class SubsyncResult(eqx.Module):
    """Sub 1 / 2 / 3 over the windows of a run-up.

    ``present[r]``, ``freq_hz[r]``, ``amplitude[r]`` for regime ``r`` in
    :data:`REGIMES` order (row ``Regime.row``): presence after the persistence filter,
    and the measured whirl frequency [Hz] and amplitude (units of the deciding film's
    clearance) where the regime was detected in a persistent run, NaN elsewhere (also
    in bridged gaps). The methods take a :class:`rotorjax.Regime` or either spelling
    of its name (``"sub2"`` or ``"Sub 2"``).
    """

    time_s: np.ndarray
    speed_hz: np.ndarray
    present: np.ndarray
    freq_hz: np.ndarray
    amplitude: np.ndarray
    inner_band: BandClassification
    outer_band: BandClassification

    def _row(self, regime: Regime | str) -> int:
        return Regime.parse(regime).row

    def intervals(self, regime: Regime | str) -> list[tuple[float, float]]:
        """(onset, offset) rotor speeds [Hz] of each persistent run of ``regime``."""
        runs = _runs(self.present[self._row(regime)])
        return [(float(self.speed_hz[a]), float(self.speed_hz[b])) for a, b in runs]

    def onset_hz(self, regime: Regime | str) -> float | None:
        """Rotor speed of the first window of the first persistent run (None if absent)."""
        runs = self.intervals(regime)
        return runs[0][0] if runs else None

    def offset_hz(self, regime: Regime | str) -> float | None:
        """Rotor speed of the last window of the last persistent run (None if absent)."""
        runs = self.intervals(regime)
        return runs[-1][1] if runs else None

    @property
    def sub1_onset_hz(self) -> float | None:
        """Speed where Sub 1 is fully developed: start of its first persistent run."""
        return self.onset_hz(Regime.SUB1)

    @property
    def sub1_to_sub2_hz(self) -> float | None:
        """Onset of the first persistent Sub 2 run that starts after Sub 1 set in."""
        sub1 = self.sub1_onset_hz
        if sub1 is None:
            return None
        later = [onset for onset, _ in self.intervals(Regime.SUB2) if onset > sub1]
        return later[0] if later else None

    @property
    def sub3_onset_hz(self) -> float | None:
        """Start of the first persistent Sub 3 run (the Sub 2/3 mixed mode)."""
        return self.onset_hz(Regime.SUB3)

    def frequency_at(self, regime: Regime | str, speed_hz: float) -> float | None:
        """Whirl frequency [Hz] of ``regime`` at rotor speed ``speed_hz``.

        Linear interpolation over the detected windows of the persistent run that
        spans ``speed_hz``; None where the regime is absent at that speed.
        """
        row = self._row(regime)
        for start, stop in _runs(self.present[row]):
            speed = self.speed_hz[start : stop + 1]
            freq = self.freq_hz[row, start : stop + 1]
            if speed.min() <= speed_hz <= speed.max():
                detected = np.isfinite(freq)
                order = np.argsort(speed[detected])
                return float(np.interp(speed_hz, speed[detected][order], freq[detected][order]))
        return None

    def plot(self, target=None):
        """Regime whirl frequencies over rotor speed; see
        :func:`rotorjax.plots.subsync.plot_regimes`."""
        from rotorjax.plots.subsync import plot_regimes

        return plot_regimes(self, target)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(first, last) indices of the runs of True in a boolean array (its connected
    components, ``scipy.ndimage.label``)."""
    labels, count = scipy.ndimage.label(np.asarray(mask, dtype=bool))
    if count == 0:
        return []
    return [(int(run.start), int(run.stop) - 1) for (run,) in scipy.ndimage.find_objects(labels)]


def persistent(mask: np.ndarray, min_windows: int, max_gap_windows: int) -> np.ndarray:
    """``mask`` with gaps of <= ``max_gap_windows`` bridged and runs < ``min_windows`` removed."""
    bridged = np.asarray(mask, dtype=bool).copy()
    runs = _runs(bridged)
    for (_, stop), (start, _) in zip(runs[:-1], runs[1:]):
        if start - stop - 1 <= max_gap_windows:
            bridged[stop + 1 : start] = True
    kept = np.zeros_like(bridged)
    for start, stop in _runs(bridged):
        if stop - start + 1 >= min_windows:
            kept[start : stop + 1] = True
    return kept


def _at_bin(coefficients, index) -> np.ndarray:
    return np.take_along_axis(np.asarray(coefficients), np.asarray(index)[:, None], axis=1)[:, 0]


def _classify_band(journal, inner, outer, band, threshold) -> BandClassification:
    """Steps 2-5 of the module docstring for one band; arguments are per-bearing waterfalls."""
    summed = sum(w.amplitude for w in journal)
    peak = band_peak(summed, journal[0].freq_hz, journal[0].speed_hz, *band)
    index = np.asarray(peak.index)
    compressor, turbine = (_at_bin(w.coefficients, index) for w in journal)
    phase_deg = np.degrees(np.abs(np.angle(compressor * np.conj(turbine))))
    # the same tone in every channel: undo the scalloping loss found on the journal peak
    summed_at_peak = np.asarray(_at_bin(summed, index), dtype=float)
    gain = np.divide(np.asarray(peak.amplitude, dtype=float), summed_at_peak,
                     out=np.ones_like(summed_at_peak), where=summed_at_peak > 0)
    inner_amp = np.stack([gain * np.abs(_at_bin(w.coefficients, index)) for w in inner])
    outer_amp = np.stack([gain * np.abs(_at_bin(w.coefficients, index)) for w in outer])
    inner_film = inner_amp.sum(axis=0) > outer_amp.sum(axis=0)
    amplitude = np.where(inner_film, inner_amp.max(axis=0), outer_amp.max(axis=0))
    conical = phase_deg > CONICAL_PHASE_DEG
    regime = np.zeros(index.shape, dtype=int)
    for (mode, film), code in REGIME_OF.items():
        regime[(conical == (mode == "conical")) & (inner_film == (film == "inner"))] = code
    regime[~np.asarray(peak.found) | (amplitude < threshold)] = 0
    with np.errstate(divide="ignore", invalid="ignore"):
        film_ratio = inner_amp.sum(axis=0) / outer_amp.sum(axis=0)
    return BandClassification(
        freq_hz=np.asarray(peak.freq_hz),
        amplitude=amplitude,
        phase_deg=phase_deg,
        film_ratio=film_ratio,
        regime=regime,
    )


def classify_subsynchronous(
    data,
    *,
    window_s: float | None = None,
    overlap: float = DEFAULT_OVERLAP,
    inner_band: tuple[float, float] = INNER_BAND,
    outer_band: tuple[float, float] = OUTER_BAND,
    threshold: float = DEFAULT_THRESHOLD,
    min_windows: int = DEFAULT_MIN_WINDOWS,
    max_gap_windows: int = DEFAULT_MAX_GAP_WINDOWS,
    bearings: tuple[str, str] = ("compressor", "turbine"),
) -> SubsyncResult:
    """Sub 1 / 2 / 3 regimes of a run-up result (docs/results.md), see the module docstring.

    ``bearings`` names the compressor-side and the turbine-side bearing, in that order.
    ``window_s=None`` uses :func:`rotorjax.analysis.waterfall.default_window_s`.
    ``data``: an ``xarray.Dataset`` or a ``RunUpResult``.
    """
    data = as_dataset(data)
    if not threshold > 0:
        raise ValueError(f"threshold: must be positive, got {threshold}")
    if min_windows < 1 or max_gap_windows < 0:
        raise ValueError(
            "min_windows, max_gap_windows: need >= 1 and >= 0, "
            f"got {min_windows}, {max_gap_windows}"
        )
    for name, (low, high) in (("inner_band", inner_band), ("outer_band", outer_band)):
        if not 0 <= low < high <= 1:
            raise ValueError(
                f"{name}: need 0 <= low < high <= 1 (x rotor speed), got {(low, high)}"
            )
    if window_s is None:
        window_s = default_window_s(data["time"].values, data["speed_hz"].values)
    freq_max_hz = 1.1 * float(np.max(data["speed_hz"].values))

    def waterfalls(channel):
        return [
            waterfall(data, channel, b, window_s, overlap, freq_max_hz=freq_max_hz)
            for b in bearings
        ]

    journal, inner, outer = waterfalls("journal_disp"), waterfalls("inner"), waterfalls("outer")
    bands = [
        _classify_band(journal, inner, outer, band, threshold) for band in (inner_band, outer_band)
    ]
    n_windows = journal[0].speed_hz.shape[0]
    present = np.zeros((len(REGIMES), n_windows), dtype=bool)
    freq_hz = np.full((len(REGIMES), n_windows), np.nan)
    amplitude = np.full((len(REGIMES), n_windows), np.nan)
    for regime in REGIMES:
        row, code = regime.row, regime.code
        hits = [band.regime == code for band in bands]
        stronger_inner = bands[0].amplitude >= bands[1].amplitude
        use_inner = hits[0] & (stronger_inner | ~hits[1])
        detected = hits[0] | hits[1]
        present[row] = persistent(detected, min_windows, max_gap_windows)
        shown = present[row] & detected
        freq_hz[row] = np.where(
            shown, np.where(use_inner, bands[0].freq_hz, bands[1].freq_hz), np.nan
        )
        amplitude[row] = np.where(
            shown, np.where(use_inner, bands[0].amplitude, bands[1].amplitude), np.nan
        )
    return SubsyncResult(
        time_s=np.asarray(journal[0].time_s),
        speed_hz=np.asarray(journal[0].speed_hz),
        present=present,
        freq_hz=freq_hz,
        amplitude=amplitude,
        inner_band=bands[0],
        outer_band=bands[1],
    )
