"""The order-track figure (``orders.png``): the paper's way of reading Figs. 4-8.

(a) the waterfall top view of a rotor probe with the tracked excitation lines (1x, Sub
1/2/3) drawn on it and the housing eigenfrequencies drawn across it (vertical lines:
where a line crosses one, a housing resonance can occur); (b) the amplitude along each
line of the rotor probes and (c) of the housing points, over rotor speed.
"""

from os import PathLike

import numpy as np

from rotorjax.analysis.order_tracks import SYNCHRONOUS
from rotorjax.analysis.regimes import REGIMES
from rotorjax.plots._target import set_span

MICRO = 1e6
LINE_COLOURS = {SYNCHRONOUS: "k", **{r.label: f"C{r.row}" for r in REGIMES}}
STYLES = ("-", "--", ":", "-.")


def _tracks(ax, tracks, channels, title):
    for c, channel in enumerate(channels):
        for line in tracks.lines:
            values = MICRO * tracks.track(channel, line)
            if np.isfinite(values).any():
                ax.semilogy(tracks.speed_hz, values, STYLES[c % len(STYLES)], lw=0.8,
                            color=LINE_COLOURS.get(line, None), label=f"{line} {channel}")
    ax.set_xlabel("rotor speed [Hz]")
    ax.set_ylabel("amplitude [um]")
    ax.set_title(title, fontsize="small")
    if ax.get_lines():
        ax.legend(fontsize="x-small", ncol=2)


def plot_order_tracks(tracks, target=None, *, waterfall=None, housing_channels=None):
    """Draw :class:`rotorjax.analysis.order_tracks.OrderTracks` (module docstring).

    ``target``: a path (saved) or None (a new figure); ``waterfall``: the
    :class:`WaterfallResult` drawn under the lines in (a) (lines alone without it);
    ``housing_channels``: the housing channels drawn in (c) (default: the measurement
    points' x). Returns the Figure.
    """
    from matplotlib.figure import Figure

    rotor = [c for c in tracks.channels if c.startswith("probe_disp")]
    if housing_channels is None:
        housing_channels = [c for c in tracks.channels
                            if c.startswith("housing_disp") and c.endswith(".x")]
    panels = 3 if housing_channels else 2
    fig = Figure(figsize=(6.0 * panels, 5.0), layout="constrained")
    axes = fig.subplots(1, panels)
    ax = axes[0]
    if waterfall is not None:
        waterfall.plot_top(ax, orders=(), scale=MICRO, unit="um",
                           freq_range_hz=(0.0, 1.1 * float(np.max(tracks.speed_hz))))
    for k, line in enumerate(tracks.lines):
        ax.plot(tracks.line_hz[k], tracks.speed_hz, "--" if line == SYNCHRONOUS else "-", lw=0.9,
                color=LINE_COLOURS.get(line, None) if waterfall is None else "r", label=line)
    for f in np.asarray(tracks.housing_modes_hz):
        ax.axvline(f, color="w" if waterfall is not None else "0.5", lw=0.7, ls=":")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("rotor speed [Hz]")
    set_span(ax.set_xlim, 0.0, 1.1 * float(np.max(tracks.speed_hz)))
    ax.set_title("excitation lines and housing eigenfrequencies (dotted)", fontsize="small")
    _tracks(axes[1], tracks, rotor, "rotor probes")
    if housing_channels:
        _tracks(axes[2], tracks, housing_channels, "housing points")
    if isinstance(target, str | PathLike):
        fig.savefig(target, dpi=150)
    return fig
