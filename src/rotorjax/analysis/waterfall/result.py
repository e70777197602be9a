"""The waterfall of one whirl signal: its STFT windows mapped to the rotor speed.

:class:`WaterfallResult` holds the coefficients with the time, rotor speed and
frequency of each window and bin, and reads peaks and order tracks off them;
:func:`signal_waterfall` builds it from a uniformly sampled signal (jnp code, jit-able
with the window layout static, wrapped in ``eqx.filter_jit``).
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Complex, Float

from rotorjax.analysis.waterfall.peaks import SpectralPeak, band_peak, spectral_peak
from rotorjax.analysis.waterfall.short_time_fft import DEFAULT_OVERLAP, stft, window_centres


class WaterfallResult(eqx.Module):
    """STFT windows of one whirl signal over rotor speed.

    ``coefficients[i, j]`` is the complex amplitude (scaled as in
    :mod:`rotorjax.analysis.waterfall.short_time_fft`, phase at the window centre) of
    window ``i`` at the signed frequency ``freq_hz[j]``; window ``i`` is centred at
    ``time_s[i]`` where the rotor speed is ``speed_hz[i]``. ``unit`` is that of the
    signal (``"C_i"``: normalised by C_i).
    """

    time_s: Float[Array, " n_windows"]
    speed_hz: Float[Array, " n_windows"]
    freq_hz: Float[Array, " n_freq"]
    coefficients: Complex[Array, "n_windows n_freq"]
    channel: str = eqx.field(static=True, default="signal")
    unit: str = eqx.field(static=True, default="")

    def __check_init__(self):
        n_windows, n_freq = self.coefficients.shape
        if self.time_s.shape != (n_windows,):
            raise ValueError(f"time_s: shape {self.time_s.shape}, expected ({n_windows},)")
        if self.speed_hz.shape != (n_windows,):
            raise ValueError(f"speed_hz: shape {self.speed_hz.shape}, expected ({n_windows},)")
        if self.freq_hz.shape != (n_freq,):
            raise ValueError(f"freq_hz: shape {self.freq_hz.shape}, expected ({n_freq},)")

    @property
    def amplitude(self) -> Float[Array, "n_windows n_freq"]:
        """``|coefficients|``: the whirl amplitude per window and frequency."""
        return jnp.abs(self.coefficients)

    @property
    def freq_resolution_hz(self):
        """Bin spacing ``1 / T`` of the window of length ``T``."""
        return self.freq_hz[1] - self.freq_hz[0]

    def peak(self, f_low_hz, f_high_hz) -> SpectralPeak:
        """:func:`spectral_peak` of this waterfall between two (per-window) frequencies."""
        return spectral_peak(self.amplitude, self.freq_hz, f_low_hz, f_high_hz)

    def band_peak(self, lower_order: float, upper_order: float) -> SpectralPeak:
        """:func:`band_peak` of this waterfall's amplitude."""
        return band_peak(self.amplitude, self.freq_hz, self.speed_hz, lower_order, upper_order)

    def line_peak(self, line_hz, half_width_bins: float = 1.0) -> SpectralPeak:
        """:func:`spectral_peak` within ``half_width_bins`` bins of a per-window line
        frequency ``line_hz`` (NaN where the line is absent: nothing found there)."""
        half = half_width_bins * self.freq_resolution_hz
        present = jnp.isfinite(line_hz)
        return self.peak(jnp.where(present, line_hz - half, jnp.inf),
                         jnp.where(present, line_hz + half, -jnp.inf))

    def order_track(self, order: float) -> Float[Array, " n_windows"]:
        """Amplitude along the line ``f = order * speed_hz`` (e.g. 1 for synchronous).

        The largest bin within one bin of the line, refined as in :func:`spectral_peak`
        (which removes the scalloping loss); zero where no local maximum lies there.
        """
        found = self.line_peak(order * self.speed_hz)
        return jnp.where(found.found, found.amplitude, 0.0)

    def freq_slice(self, freq_range_hz, scale):
        freq = np.asarray(self.freq_hz)
        if freq_range_hz is None:
            top = 1.2 * float(np.max(np.asarray(self.speed_hz)))
            freq_range_hz = (-top, top)
        keep = (freq >= freq_range_hz[0]) & (freq <= freq_range_hz[1])
        if not keep.any():
            raise ValueError(f"freq_range_hz: {freq_range_hz} contains no frequency bin")
        return freq[keep], scale * np.asarray(self.amplitude)[:, keep]

    def plot_top(self, target=None, **options):
        """Top view (paper Fig. 3(d)); see :func:`rotorjax.plots.waterfall.plot_top`."""
        from rotorjax.plots.waterfall import plot_top

        return plot_top(self, target, **options)

    def plot_3d(self, target=None, **options):
        """3D waterfall (paper Fig. 3(c)); see :func:`rotorjax.plots.waterfall.plot_3d`."""
        from rotorjax.plots.waterfall import plot_3d

        return plot_3d(self, target, **options)


@eqx.filter_jit
def signal_waterfall(
    signal: Complex[Array, " n_samples"],
    speed_hz: Float[Array, " n_samples"],
    dt: float,
    window_s: float,
    overlap: float = DEFAULT_OVERLAP,
    *,
    start_time_s: float = 0.0,
    detrend: bool = True,
    freq_max_hz: float | None = None,
    channel: str = "signal",
    unit: str = "",
) -> WaterfallResult:
    """Waterfall of a uniformly sampled ``signal`` with the rotor speed ``speed_hz``.

    Each window is mapped to ``speed_hz`` at its centre sample (exact: the window has
    an even number of samples, see
    :func:`rotorjax.analysis.waterfall.short_time_fft.frame_layout`). jit-able with ``dt``,
    ``window_s``, ``overlap``, ``freq_max_hz`` static.
    """
    speed_hz = jnp.asarray(speed_hz)
    if speed_hz.shape != jnp.shape(signal):
        raise ValueError(f"speed_hz: shape {speed_hz.shape}, expected {jnp.shape(signal)}")
    time_s, freq_hz, coefficients = stft(
        signal, dt, window_s, overlap, detrend=detrend, freq_max_hz=freq_max_hz
    )
    return WaterfallResult(
        time_s=start_time_s + time_s,
        speed_hz=speed_hz[window_centres(speed_hz.shape[0], dt, window_s, overlap)],
        freq_hz=freq_hz,
        coefficients=coefficients,
        channel=channel,
        unit=unit,
    )
