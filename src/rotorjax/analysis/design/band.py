"""The excitation band of a run-up: the frequencies a whirl regime sweeps [Hz].

From the tracks of :func:`rotorjax.classify_subsynchronous` (NumPy analysis of a
finished result): :func:`sub2_band` for Sub 2, :func:`excitation_band` for several
regimes at once.
"""

import numpy as np

from rotorjax.analysis.regimes import Regime, parse_regimes


def excitation_band(subsync, regimes=(Regime.SUB2,), *, percentiles=(0.0, 100.0)
                    ) -> tuple[float, float]:
    """``(low, high)`` [Hz]: the span of the whirl frequencies of ``regimes`` in a run-up.

    ``regimes``: one :class:`rotorjax.Regime` or several (or their names, ``"sub2"`` or
    ``"Sub 2"``).

    ``subsync``: a :class:`rotorjax.SubsyncResult` (or anything with ``freq_hz`` of shape
    ``(3, n_windows)`` in Sub 1/2/3 order, NaN where a regime is absent). Each regime's
    band is spanned by the ``percentiles`` of its detected frequencies (default: all of
    them, min to max; e.g. ``(1, 99)`` drops isolated misdetections); several regimes
    give the span from the lowest to the highest (a mode in a gap between them narrower
    than the margins would still be excited).
    """
    low_pct, high_pct = percentiles
    if not 0.0 <= low_pct < high_pct <= 100.0:
        raise ValueError(f"percentiles: need 0 <= low < high <= 100, got {percentiles}")
    edges = []
    for regime in parse_regimes(regimes):
        freq = np.asarray(subsync.freq_hz, dtype=float)[regime.row]
        freq = freq[np.isfinite(freq)]
        if freq.size == 0:
            raise ValueError(f"excitation_band: the run-up has no {regime} whirl")
        edges.append(np.percentile(freq, [low_pct, high_pct]))
    edges = np.asarray(edges)
    return float(edges[:, 0].min()), float(edges[:, 1].max())


def sub2_band(subsync, *, percentiles=(0.0, 100.0)) -> tuple[float, float]:
    """``(low, high)`` [Hz]: the whirl frequencies Sub 2 sweeps over a run-up.

    :func:`excitation_band` of Sub 2 alone (see there for ``subsync`` and ``percentiles``).
    """
    return excitation_band(subsync, (Regime.SUB2,), percentiles=percentiles)
