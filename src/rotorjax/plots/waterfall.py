"""Waterfall plots (paper Fig. 3(c), (d)) of a :class:`rotorjax.WaterfallResult`."""

import math

import numpy as np
from matplotlib import colormaps
from matplotlib.colors import LogNorm

from rotorjax.plots._target import draw_on, set_span


def _label(result, ax, unit):
    unit = result.unit if unit is None else unit
    ax.set_title(result.channel, fontsize="small")
    return f"amplitude [{unit}]" if unit else "amplitude"


def plot_top(
    result,
    target=None,
    *,
    freq_range_hz=None,
    dynamic_range=1e4,
    orders=(1.0,),
    scale=1.0,
    unit=None,
):
    """Top view (paper Fig. 3(d)): whirl frequency vs rotor speed, log colour scale.

    ``target``: Axes, a file path or None (see rotorjax.plots._target).
    ``freq_range_hz``: None shows +-1.2 x the top speed. The colour scale spans
    ``dynamic_range`` below the maximum; the lines ``f = order * speed`` for
    ``orders`` are drawn dashed. Amplitudes are drawn times ``scale`` and labelled
    ``unit`` (e.g. ``scale=1e6, unit="um"``). Returns the Axes.
    """
    freq, amplitude = result.freq_slice(freq_range_hz, scale)
    speed = np.asarray(result.speed_hz)
    top = float(np.nanmax(amplitude)) if amplitude.size else 0.0
    top = top if np.isfinite(top) and top > 0 else 1.0  # an empty or all-zero map

    def draw(ax):
        mesh = ax.pcolormesh(
            freq,
            speed,
            np.maximum(amplitude, top / dynamic_range),
            shading="nearest",
            norm=LogNorm(vmin=top / dynamic_range, vmax=top),
            cmap="viridis",
            rasterized=True,
        )
        for order in orders:
            ax.plot(order * speed, speed, "r--", lw=0.8, label=f"{order:g}x")
        set_span(ax.set_xlim, freq[0], freq[-1])
        set_span(ax.set_ylim, speed.min(), speed.max())
        ax.set_xlabel("whirl frequency [Hz]")
        ax.set_ylabel("rotor speed [Hz]")
        ax.figure.colorbar(mesh, ax=ax, label=_label(result, ax, unit))
        if orders:
            ax.legend(loc="upper left", fontsize="small")

    return draw_on(target, draw)

def plot_3d(
    result,
    target=None,
    *,
    freq_range_hz=None,
    max_lines=120,
    max_points=1500,
    scale=1.0,
    unit=None,
):
    """3D waterfall (paper Fig. 3(c)): one amplitude line per window over frequency.

    At most ``max_lines`` windows (evenly chosen) and ``max_points`` frequency points
    per line (the maximum of each group of bins, so peaks survive) are drawn.
    ``target``: 3D Axes, a file path or None; ``freq_range_hz``, ``scale``, ``unit``
    as in :meth:`plot_top`. Returns the Axes.
    """
    freq, amplitude = result.freq_slice(freq_range_hz, scale)
    group = max(1, math.ceil(freq.size / max_points))
    n_groups = freq.size // group
    freq = freq[: n_groups * group].reshape(n_groups, group).mean(axis=1)
    amplitude = amplitude[:, : n_groups * group].reshape(-1, n_groups, group).max(axis=2)
    speed = np.asarray(result.speed_hz)
    rows = np.unique(np.linspace(0, speed.size - 1, min(max_lines, speed.size)).astype(int))
    colours = colormaps["viridis"](np.linspace(0, 1, rows.size))

    def draw(ax):
        for colour, row in zip(colours, rows):
            ax.plot(freq, np.full_like(freq, speed[row]), amplitude[row], color=colour, lw=0.6)
        ax.set_xlabel("whirl frequency [Hz]")
        ax.set_ylabel("rotor speed [Hz]")
        ax.set_zlabel(_label(result, ax, unit))

    return draw_on(target, draw, projection="3d")
