"""Waterfall diagrams: short-time Fourier transform of a whirl signal over rotor speed.

One idea per module:

- :mod:`~rotorjax.analysis.waterfall.short_time_fft`: the STFT (``jax.scipy.signal.stft``
  with a Hann window, two-sided, phase at the window centre, amplitude-true scaling),
  its window layout and window-centre times;
- :mod:`~rotorjax.analysis.waterfall.peaks`: the spectral peak per window in a band,
  refined for the Hann window, and the band in orders of the rotor speed;
- :mod:`~rotorjax.analysis.waterfall.result`: :class:`WaterfallResult` (windows mapped
  to the rotor speed at their centres) and :func:`signal_waterfall`;
- :mod:`~rotorjax.analysis.waterfall.channels`: the complex whirl signal ``x + i y`` of
  a run-up Dataset's channel (docs/results.md);
- :mod:`~rotorjax.analysis.waterfall.from_dataset`: :func:`waterfall` of a run-up
  result with the default window ``1 / sqrt(ramp rate)``.

:func:`stft` and :func:`signal_waterfall` work under ``jax.jit`` (window layout
static), ``jax.vmap`` and ``jax.grad`` over the signal; :func:`waterfall` reads the
Dataset with NumPy. Every name is importable from here.
"""

from rotorjax.analysis.waterfall.channels import (
    DERIVED_CHANNELS as DERIVED_CHANNELS,
)
from rotorjax.analysis.waterfall.channels import UNITS as UNITS
from rotorjax.analysis.waterfall.channels import as_dataset as as_dataset
from rotorjax.analysis.waterfall.channels import whirl_signal as whirl_signal
from rotorjax.analysis.waterfall.from_dataset import (
    MAX_WINDOW_FRACTION as MAX_WINDOW_FRACTION,
)
from rotorjax.analysis.waterfall.from_dataset import default_window_s as default_window_s
from rotorjax.analysis.waterfall.from_dataset import waterfall as waterfall
from rotorjax.analysis.waterfall.peaks import HANN_MAIN_LOBE_BINS as HANN_MAIN_LOBE_BINS
from rotorjax.analysis.waterfall.peaks import SpectralPeak as SpectralPeak
from rotorjax.analysis.waterfall.peaks import band_peak as band_peak
from rotorjax.analysis.waterfall.peaks import spectral_peak as spectral_peak
from rotorjax.analysis.waterfall.result import WaterfallResult as WaterfallResult
from rotorjax.analysis.waterfall.result import signal_waterfall as signal_waterfall
from rotorjax.analysis.waterfall.short_time_fft import DEFAULT_OVERLAP as DEFAULT_OVERLAP
from rotorjax.analysis.waterfall.short_time_fft import frame_layout as frame_layout
from rotorjax.analysis.waterfall.short_time_fft import hann as hann
from rotorjax.analysis.waterfall.short_time_fft import stft as stft
from rotorjax.analysis.waterfall.short_time_fft import window_centres as window_centres
from rotorjax.model.validation import sample_step as sample_step
