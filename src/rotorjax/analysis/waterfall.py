"""Waterfall diagrams: short-time Fourier transform of a whirl signal over rotor speed.

The method: the STFT of the complex whirl signal ``z = x + i y`` (two-sided, so
that forward whirl lies at positive and backward whirl at negative frequency), a Hann
window, 75 % overlap, and each window mapped to the rotor speed at its centre. For a
ramp of rate ``a`` [Hz/s] a window of ``1 / sqrt(a)`` seconds balances the frequency
resolution ``1 / T`` against the speed change ``a T`` during the window (~57 ms at
350 Hz/s).

Amplitude scaling: the coefficients are divided by the sum of the window,
``sum(w) = N / 2`` for the periodic Hann window of ``N`` samples (the coherent gain
0.5 of Harris 1978, "On the use of windows for harmonic analysis with the discrete
Fourier transform", Proc. IEEE 66, Table I). A circular whirl ``A exp(i 2 pi f t)``
with ``f`` on a frequency bin then shows exactly ``|X| = A`` at ``+f``; between bins
the raw bin value drops by at most 1.42 dB (the Hann scalloping loss, same table),
which the peak interpolation of :func:`spectral_peak` removes. The coefficients are
referred to the window centre: ``X = A exp(i phase(t_centre))`` for a bin-centred tone.

:func:`stft` and :func:`signal_waterfall` are jnp code and work under ``jax.jit``
(with ``dt``, ``window_s``, ``overlap`` as static Python floats, e.g. through
``eqx.filter_jit``), ``jax.vmap`` and ``jax.grad`` over the signal. :func:`waterfall`
reads the signal out of a run-up ``xarray.Dataset`` (docs/results.md) and is plain
Python around them. The jnp functions are wrapped in ``eqx.filter_jit`` themselves, so
that eager calls compile once per signal length and window layout.
"""

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr
from jaxtyping import Array, Bool, Complex, Float, Int

from rotorjax.dynamics.recorder import CHANNELS
from rotorjax.model.validation import sample_step

DEFAULT_OVERLAP = 0.75
HANN_MAIN_LOBE_BINS = 2
"""Half-width of the Hann main lobe in bins (Harris 1978, Table I): bins this close to
0 Hz or to the 1x line belong to the DC offset or the synchronous response."""
MAX_WINDOW_FRACTION = 0.125
"""The default window is at most this fraction of the record (constant-speed runs)."""

DERIVED_CHANNELS = {
    "inner": ("journal_disp", "ring_disp", "clearance_inner"),
    "outer": ("ring_disp", "shell_disp", "clearance_outer"),
}
"""Film relative motions (docs/results.md): (member a - member b) / clearance."""
UNITS = {name: channel.units for name, channel in CHANNELS.items() if "axis" in channel.dims}
UNITS |= {"inner": "C_i", "outer": "C_o"}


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
    """Periodic ("DFT-even") Hann window of ``n`` samples (Harris 1978, Sec. V)."""
    return 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(n) / n)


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
    n_window, hop, n_windows = frame_layout(signal.shape[0], dt, window_s, overlap)
    starts = hop * np.arange(n_windows)
    frames = signal[starts[:, None] + np.arange(n_window)[None, :]]
    window = hann(n_window)
    if detrend:
        frames = frames - (frames @ window / window.sum())[:, None]
    # (-1)^k moves the phase reference from the first sample to the centre sample N/2.
    centre_shift = (-1.0) ** np.arange(n_window)
    spectra = jnp.fft.fft(frames * window, axis=1) * (centre_shift / window.sum())
    spectra = jnp.fft.fftshift(spectra, axes=1)
    freq_hz = np.fft.fftshift(np.fft.fftfreq(n_window, float(dt)))
    if freq_max_hz is not None:
        keep = np.abs(freq_hz) <= _check_static("freq_max_hz", freq_max_hz)
        spectra = spectra[:, keep]
        freq_hz = freq_hz[keep]
    time_s = window_centres(signal.shape[0], dt, window_s, overlap) * float(dt)
    return jnp.asarray(time_s), jnp.asarray(freq_hz), spectra


class SpectralPeak(eqx.Module):
    """The largest local maximum per window inside a frequency band.

    ``freq_hz`` and ``amplitude`` are refined from the ratio ``r`` of the larger
    neighbour bin to the maximum bin, exact for one tone under the Hann window
    (Grandke 1983, "Interpolation algorithms for discrete Fourier transforms of weighted
    signals", IEEE Trans. Instrum. Meas. 32(2)): the tone lies
    ``delta = (2 r - 1) / (r + 1)`` bins towards that neighbour and its amplitude is the
    bin value divided by the Hann kernel ``sinc(delta) / (1 - delta^2)``. ``index`` is
    the bin of the maximum (to read other channels' coefficients at the same bin);
    ``found`` is false where the band is empty or its maximum is no local maximum of
    the whole spectrum (the shoulder of a stronger line outside the band).
    """

    index: Int[Array, " n_windows"]
    freq_hz: Float[Array, " n_windows"]
    amplitude: Float[Array, " n_windows"]
    found: Bool[Array, " n_windows"]


@eqx.filter_jit
def spectral_peak(
    amplitude: Float[Array, "n_windows n_freq"],
    freq_hz: Float[Array, " n_freq"],
    f_low_hz: Float[Array, " n_windows"],
    f_high_hz: Float[Array, " n_windows"],
    allowed: Bool[Array, "n_windows n_freq"] | None = None,
) -> SpectralPeak:
    """Peak of ``amplitude`` within ``f_low_hz <= f <= f_high_hz`` (per window).

    ``allowed`` (optional) further restricts the bins the peak may lie on; the
    local-maximum test still compares with the neighbours outside.
    """
    amplitude = jnp.asarray(amplitude)
    freq_hz = jnp.asarray(freq_hz)
    f_low = jnp.broadcast_to(jnp.asarray(f_low_hz, dtype=float), amplitude.shape[:1])
    f_high = jnp.broadcast_to(jnp.asarray(f_high_hz, dtype=float), amplitude.shape[:1])
    in_band = (freq_hz >= f_low[:, None]) & (freq_hz <= f_high[:, None])
    if allowed is not None:
        in_band = in_band & allowed
    index = jnp.argmax(jnp.where(in_band, amplitude, -jnp.inf), axis=1)
    n_freq = freq_hz.shape[0]

    def at(offset):
        rows = jnp.clip(index + offset, 0, n_freq - 1)[:, None]
        return jnp.take_along_axis(amplitude, rows, axis=1)[:, 0]

    below, centre, above = at(-1), at(0), at(1)
    below = jnp.where(index > 0, below, 0.0)
    above = jnp.where(index < n_freq - 1, above, 0.0)
    found = jnp.any(in_band, axis=1) & (centre >= below) & (centre >= above) & (centre > 0)
    safe_centre = jnp.where(centre > 0, centre, 1.0)
    ratio = jnp.clip(jnp.maximum(below, above) / safe_centre, 0.0, 1.0)
    delta = jnp.where(above >= below, 1.0, -1.0) * (2 * ratio - 1) / (ratio + 1)
    delta = jnp.where(found, jnp.clip(delta, -0.5, 0.5), 0.0)
    hann_kernel = jnp.sinc(delta) / (1 - delta**2)
    df = freq_hz[1] - freq_hz[0]
    return SpectralPeak(
        index=index,
        freq_hz=freq_hz[index] + delta * df,
        amplitude=centre / hann_kernel,
        found=found,
    )


@eqx.filter_jit
def band_peak(
    amplitude: Float[Array, "n_windows n_freq"],
    freq_hz: Float[Array, " n_freq"],
    speed_hz: Float[Array, " n_windows"],
    lower_order: float,
    upper_order: float,
) -> SpectralPeak:
    """Peak between ``lower_order`` and ``upper_order`` times the rotor speed.

    Bins within the Hann main lobe (:data:`HANN_MAIN_LOBE_BINS`) of 0 Hz and of the
    1x line are left out, so that the static offset and the synchronous response
    cannot pose as a subsynchronous whirl.
    """
    freq_hz = jnp.asarray(freq_hz)
    speed_hz = jnp.asarray(speed_hz)
    guard = HANN_MAIN_LOBE_BINS * (freq_hz[1] - freq_hz[0])
    f = freq_hz[None, :]
    near_dc_or_1x = (jnp.abs(f) < guard) | (jnp.abs(f - speed_hz[:, None]) < guard)
    return spectral_peak(
        amplitude, freq_hz, lower_order * speed_hz, upper_order * speed_hz, ~near_dc_or_1x
    )


class WaterfallResult(eqx.Module):
    """STFT windows of one whirl signal over rotor speed.

    ``coefficients[i, j]`` is the complex amplitude (scaled as in the module
    docstring, phase at the window centre) of window ``i`` at the signed frequency
    ``freq_hz[j]``; window ``i`` is centred at ``time_s[i]`` where the rotor speed is
    ``speed_hz[i]``. ``unit`` is that of the signal (``"C_i"``: normalised by C_i).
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
    an even number of samples, see :func:`frame_layout`). jit-able with ``dt``,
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


def whirl_signal(data: xr.Dataset, channel: str, selector: str | None = None) -> np.ndarray:
    """The complex whirl signal ``x + i y`` of one channel of a run-up Dataset.

    ``channel`` is a variable of docs/results.md with an ``axis`` dimension
    (``"probe_disp"``, ``"journal_disp"``, ``"ring_disp"``, ``"shell_disp"``,
    ``"shell_force"``) or a film's relative motion: ``"inner"`` =
    (journal - ring) / C_i, ``"outer"`` = (ring - shell) / C_o. ``selector`` picks
    the entry of its other dimension (a probe name for ``probe_disp``, a bearing name
    otherwise); None takes the first.
    """
    return _whirl_components(data, channel, selector)[0]


def _whirl_components(data: xr.Dataset, channel: str, selector: str | None):
    """(complex signal, channel label such as ``"inner[turbine]"``)."""
    if channel in DERIVED_CHANNELS:
        member_a, member_b, clearance = DERIVED_CHANNELS[channel]
        selector = _pick(data[member_a], selector, channel)
        relative = (data[member_a] - data[member_b]).sel(bearing=selector)
        relative = relative / data[clearance].sel(bearing=selector)
    else:
        if channel not in data.data_vars or "axis" not in data[channel].dims:
            known = sorted(
                [v for v in data.data_vars if "axis" in data[v].dims] + list(DERIVED_CHANNELS)
            )
            raise ValueError(f"channel: {channel!r} is no whirl channel; known: {known}")
        variable = data[channel]
        selector = _pick(variable, selector, channel)
        relative = variable if selector is None else variable.sel({_label_dim(variable): selector})
    relative = relative.transpose("time", "axis")
    signal = relative.sel(axis="x").values + 1j * relative.sel(axis="y").values
    return signal, channel if selector is None else f"{channel}[{selector}]"


def _label_dim(variable: xr.DataArray) -> str | None:
    others = [d for d in variable.dims if d not in ("time", "axis")]
    return others[0] if others else None


def _pick(variable: xr.DataArray, selector: str | None, channel: str) -> str | None:
    dim = _label_dim(variable)
    if dim is None:
        if selector is not None:
            raise ValueError(f"selector: channel {channel!r} has no dimension to select from")
        return None
    names = [str(v) for v in variable[dim].values]
    if selector is None:
        return names[0]
    if selector not in names:
        raise ValueError(f"selector: {selector!r} is not a {dim} of {channel!r}; known: {names}")
    return selector


def as_dataset(data) -> xr.Dataset:
    """The run-up Dataset of ``data``: an ``xarray.Dataset`` or a result holding one as ``.data``
    (``rotorjax.io.results.RunUpResult``)."""
    dataset = data if isinstance(data, xr.Dataset) else getattr(data, "data", None)
    if not isinstance(dataset, xr.Dataset):
        raise ValueError(f"data: expected an xarray.Dataset or a RunUpResult, got {type(data)}")
    return dataset


def default_window_s(time_s: np.ndarray, speed_hz: np.ndarray) -> float:
    """``1 / sqrt(a)`` for the ramp rate ``a`` [Hz/s] (docs/physics.md), at most 1/8 of the record.

    ``a`` is the least-squares slope of ``speed_hz`` over ``time_s``; for a constant
    speed the cap (:data:`MAX_WINDOW_FRACTION` of the duration) applies.
    """
    time_s = np.asarray(time_s, dtype=float)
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
    signal, label = _whirl_components(data, channel, selector)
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
