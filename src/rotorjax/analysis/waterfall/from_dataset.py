"""The waterfall of a run-up result: the window length for its ramp, the channel read out.

:func:`waterfall` is plain Python around the jit-able
:func:`rotorjax.analysis.waterfall.result.signal_waterfall`: it reads the time, rotor
speed and whirl channel of a run-up ``xarray.Dataset`` (docs/results.md) with NumPy.
"""

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from rotorjax.analysis.waterfall.channels import UNITS, as_dataset, labelled_whirl_signal
from rotorjax.analysis.waterfall.result import WaterfallResult, signal_waterfall
from rotorjax.analysis.waterfall.short_time_fft import DEFAULT_OVERLAP
from rotorjax.model.validation import sample_step

MAX_WINDOW_FRACTION = 0.125
"""The default window is at most this fraction of the record (constant-speed runs)."""


def default_window_s(time_s: np.ndarray, speed_hz: np.ndarray) -> float:
    """``1 / sqrt(a)`` for the ramp rate ``a`` [Hz/s] (docs/physics.md), at most 1/8 of the record.

    ``a`` is the least-squares slope of ``speed_hz`` over ``time_s``; for a constant
    speed the cap (:data:`MAX_WINDOW_FRACTION` of the duration) applies.
    """
    time_s = np.asarray(time_s, dtype=float)
    if time_s.size < 2 or not time_s[-1] > time_s[0]:
        raise ValueError(f"a waterfall needs samples over a time span; the record has "
                         f"{time_s.size} sample(s)")
    ramp_rate = abs(np.polyfit(time_s, np.asarray(speed_hz, dtype=float), 1)[0])
    cap = MAX_WINDOW_FRACTION * (time_s[-1] - time_s[0])
    return min(1 / math.sqrt(ramp_rate), cap) if ramp_rate > 0 else cap


def waterfall(
    data,
    channel: str = "probe_disp",
    selector: str | None = None,
    window_s: float | None = None,
    overlap: float = DEFAULT_OVERLAP,
    *,
    detrend: bool = True,
    freq_max_hz: float | None = None,
) -> WaterfallResult:
    """Waterfall of one whirl channel of a run-up result (docs/results.md).

    ``channel`` and ``selector`` as in :func:`whirl_signal`; ``window_s=None`` uses
    :func:`default_window_s`. The Dataset is read with numpy; the transform is
    :func:`signal_waterfall` (jit-able). ``data`` may also be a ``RunUpResult``.
    """
    data = as_dataset(data)
    time_s = np.asarray(data["time"].values, dtype=float)
    dt = sample_step(time_s)
    speed_hz = np.asarray(data["speed_hz"].values, dtype=float)
    if window_s is None:
        window_s = default_window_s(time_s, speed_hz)
    # NumPy scalars would be traced by filter_jit; the window layout needs Python floats.
    dt, window_s, overlap = float(dt), float(window_s), float(overlap)
    signal, label = labelled_whirl_signal(data, channel, selector)
    result = signal_waterfall(
        signal,
        speed_hz,
        dt,
        window_s,
        overlap,
        start_time_s=jnp.asarray(time_s[0]),
        detrend=detrend,
        freq_max_hz=freq_max_hz,
    )
    return dataclasses.replace(result, channel=label, unit=UNITS.get(channel, ""))
