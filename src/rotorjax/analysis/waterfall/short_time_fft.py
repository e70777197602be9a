"""The short-time Fourier transform of a whirl signal: window layout, Hann window, scaling.

The method: the STFT of the complex whirl signal ``z = x + i y`` (two-sided, so
that forward whirl lies at positive and backward whirl at negative frequency), a Hann
window, 75 % overlap. For a ramp of rate ``a`` [Hz/s] a window of ``1 / sqrt(a)``
seconds balances the frequency resolution ``1 / T`` against the speed change ``a T``
during the window (~57 ms at 350 Hz/s).

The transform itself is ``jax.scipy.signal.stft`` (the JAX port of
``scipy.signal.stft``: segments without boundary extension or padding, the window
applied, one FFT per segment, the coefficients divided by the sum of the window); this
module chooses the layout (:func:`frame_layout`), orders the frequencies, refers the
phase to the window centre and removes each window's weighted mean.

Amplitude scaling: the coefficients are divided by the sum of the window,
``sum(w) = N / 2`` for the periodic Hann window of ``N`` samples (the coherent gain
0.5 of Harris 1978, "On the use of windows for harmonic analysis with the discrete
Fourier transform", Proc. IEEE 66, Table I). A circular whirl ``A exp(i 2 pi f t)``
with ``f`` on a frequency bin then shows exactly ``|X| = A`` at ``+f``; between bins
the raw bin value drops by at most 1.42 dB (the Hann scalloping loss, same table),
which the peak interpolation of :func:`rotorjax.analysis.waterfall.spectral_peak`
removes. The coefficients are referred to the window centre:
``X = A exp(i phase(t_centre))`` for a bin-centred tone.

:func:`stft` is jnp code and works under ``jax.jit`` (with ``dt``, ``window_s``,
``overlap`` as static Python floats, e.g. through ``eqx.filter_jit``), ``jax.vmap``
and ``jax.grad`` over the signal. It is wrapped in ``eqx.filter_jit`` itself, so that
eager calls compile once per signal length and window layout.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.signal
import numpy as np
from jaxtyping import Array, Complex, Float

DEFAULT_OVERLAP = 0.75


def _check_static(name: str, value) -> float:
    if isinstance(value, jax.core.Tracer):
        raise TypeError(
            f"{name} must be a concrete Python float (it sets the window length); "
            "use eqx.filter_jit or jax.jit(..., static_argnames=...)"
        )
    return float(value)


def frame_layout(n_samples: int, dt: float, window_s: float, overlap: float):
    """Samples per window ``N`` (even), hop in samples and the number of windows.

    ``N = 2 round(window_s / (2 dt))`` is even so that the periodic Hann window is
    symmetric about the sample ``N / 2``, which is then the exact window centre.
    """
    dt = _check_static("dt", dt)
    window_s = _check_static("window_s", window_s)
    overlap = _check_static("overlap", overlap)
    if not dt > 0:
        raise ValueError(f"dt: must be positive, got {dt}")
    if not window_s > 0:
        raise ValueError(f"window_s: must be positive, got {window_s}")
    if not 0 <= overlap < 1:
        raise ValueError(f"overlap: must lie in [0, 1), got {overlap}")
    n_window = 2 * max(2, round(window_s / (2 * dt)))
    if n_window > n_samples:
        raise ValueError(
            f"window_s: {window_s} s is {n_window} samples, longer than the "
            f"signal ({n_samples} samples)"
        )
    hop = max(1, round(n_window * (1 - overlap)))
    n_windows = 1 + (n_samples - n_window) // hop
    return n_window, hop, n_windows


def window_centres(n_samples: int, dt: float, window_s: float, overlap: float) -> np.ndarray:
    """Index of the centre sample ``N / 2`` of each window (see :func:`frame_layout`)."""
    n_window, hop, n_windows = frame_layout(n_samples, dt, window_s, overlap)
    return hop * np.arange(n_windows) + n_window // 2


def hann(n: int) -> np.ndarray:
    """Periodic ("DFT-even") Hann window of ``n`` samples (Harris 1978, Sec. V):
    ``scipy.signal.get_window("hann", n)``, ``0.5 - 0.5 cos(2 pi k / n)``."""
    import scipy.signal  # here: its import costs 0.65 s of every process's start

    return scipy.signal.get_window("hann", n)


@eqx.filter_jit
def stft(
    signal: Complex[Array, " n_samples"],
    dt: float,
    window_s: float,
    overlap: float = DEFAULT_OVERLAP,
    *,
    detrend: bool = True,
    freq_max_hz: float | None = None,
) -> tuple[Float[Array, " n_windows"], Float[Array, " n_freq"], Complex[Array, "n_windows n_freq"]]:
    """Two-sided short-time Fourier transform with a Hann window.

    Returns ``(time_s, freq_hz, coefficients)``: the window-centre times measured from
    the first sample, the signed frequencies (ascending, ``-fs/2 .. fs/2 - df``), and
    the coefficients scaled as in the module docstring (a bin-centred tone of
    amplitude ``A`` gives ``|X| = A``; phase referred to the window centre).
    ``detrend`` removes each window's Hann-weighted mean (its 0 Hz coefficient) first:
    a static offset (e.g. the gravity sag of a journal) vanishes exactly, and with the
    periodic Hann window no bin more than one bin away from 0 Hz changes.
    ``freq_max_hz`` keeps only ``|f| <= freq_max_hz``. A real signal gives a spectrum
    symmetric in ``f``.
    """
    signal = jnp.asarray(signal)
    n_window, hop, _ = frame_layout(signal.shape[0], dt, window_s, overlap)
    window = hann(n_window)
    freq_hz, time_s, spectra = jax.scipy.signal.stft(
        signal, fs=1.0 / float(dt), window=window, nperseg=n_window,
        noverlap=n_window - hop, return_onesided=False, boundary=None, padded=False,
    )
    spectra = spectra.T  # (n_windows, n_freq), the frequencies in FFT order
    if detrend:
        # Removing the weighted mean m = X[0] of a window subtracts m times the window's
        # own transform (scaled alike): 1 at 0 Hz, -1/2 one bin either side for Hann.
        spectra = spectra - spectra[:, :1] * (np.fft.fft(window) / window.sum())
    # (-1)^k moves the phase reference from the first sample to the centre sample N/2.
    centre_shift = (-1.0) ** np.arange(n_window)
    spectra = jnp.fft.fftshift(spectra * centre_shift, axes=1)
    freq_hz = jnp.fft.fftshift(freq_hz)
    if freq_max_hz is not None:
        limit = _check_static("freq_max_hz", freq_max_hz)
        keep = np.flatnonzero(np.abs(np.fft.fftshift(np.fft.fftfreq(n_window, float(dt))))
                              <= limit)
        spectra = spectra[:, keep]
        freq_hz = freq_hz[keep]
    return time_s, freq_hz, spectra
