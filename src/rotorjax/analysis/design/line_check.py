"""The check by re-simulation: the shell response at a whirl regime's frequency.

:func:`line_amplitude` reads, over the run-up, the shell motion at the Sub 2 (or
another regime's) frequency, e.g. before and after a design change. NumPy analysis of
a finished :class:`rotorjax.HousingResponse`.
"""

import numpy as np

from rotorjax.analysis.regimes import Regime
from rotorjax.analysis.resonance import shell_waterfall


def line_amplitude(response, subsync, regime=Regime.SUB2, *, bearing="compressor", axis="x",
                   window_s=None):
    """``(speed_hz, amplitude)``: the shell motion [C_o] at a whirl regime's frequency.

    The waterfall (:func:`rotorjax.signal_waterfall`) of one shell channel of a
    :class:`rotorjax.HousingResponse` normalised by C_o (the channel the paper and
    :func:`rotorjax.find_housing_resonances` read), and per window the spectral peak
    within one bin of the regime's whirl frequency (``subsync``: its window nearest in
    time; a :class:`rotorjax.SubsyncResult` or anything with ``time_s`` and
    ``freq_hz``), refined for the Hann window; twice the one-sided value, the
    amplitude of a real signal. NaN where the regime is absent or shows no peak.
    NumPy analysis of a finished response.
    """
    if response.speed_hz is None:
        raise ValueError("line_amplitude: the response has no speed_hz")
    row = Regime.parse(regime).row
    waterfall = shell_waterfall(response, bearing, axis, window_s)
    track_time = np.asarray(subsync.time_s, dtype=float)
    nearest = np.rint(np.interp(np.asarray(waterfall.time_s), track_time,
                                np.arange(track_time.size))).astype(int)
    line = np.asarray(subsync.freq_hz, dtype=float)[row][nearest]
    peak = waterfall.line_peak(line)
    amplitude = np.where(np.asarray(peak.found), 2.0 * np.asarray(peak.amplitude), np.nan)
    return np.asarray(waterfall.speed_hz), amplitude
