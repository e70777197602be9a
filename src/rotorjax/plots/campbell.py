"""Campbell diagram: whirl frequencies over rotor speed, forward/backward, 1x, criticals."""

from pathlib import Path

import numpy as np

from rotorjax.plots._target import set_span

FORWARD_COLOR, BACKWARD_COLOR = "tab:red", "tab:blue"


def plot_campbell(result, path_or_ax=None, max_frequency_hz=None):
    """Draw a CampbellResult.

    Each frequency column is drawn solid red where its mode whirls forward and dashed
    blue where backward; the 1x line is black; crossings with 1x (critical speeds) are
    circled and listed in the legend. ``path_or_ax``: a file path (the figure is saved
    there), a matplotlib Axes to draw into, or None. ``max_frequency_hz`` (default:
    1.2 x top speed) limits the frequency axis. Returns the Figure.
    """
    import matplotlib.pyplot as plt

    speeds = np.asarray(result.speeds_hz)
    freqs = np.asarray(result.frequencies_hz)
    signs = np.asarray(result.whirl_sign)
    top = 1.2 * speeds.max() if max_frequency_hz is None else max_frequency_hz

    if path_or_ax is None or isinstance(path_or_ax, (str, Path)):
        fig, ax = plt.subplots(figsize=(7.0, 5.0), layout="constrained")
    else:
        ax = path_or_ax
        fig = ax.figure

    for k in np.flatnonzero(freqs.min(axis=0) < top):
        for sign, color, style, label in ((1, FORWARD_COLOR, "-", "forward"),
                                          (-1, BACKWARD_COLOR, "--", "backward")):
            branch = np.where(signs[:, k] == sign, freqs[:, k], np.nan)
            ax.plot(speeds, branch, style, color=color, lw=1.4, label=label)
    ax.plot(speeds, speeds, "k-", lw=1.0, label="1x")

    critical, whirl, _ = result.critical_speeds()
    for speed, sign in zip(critical, whirl):
        ax.plot(speed, speed, "o", mfc="none", ms=9, mew=1.5,
                color=FORWARD_COLOR if sign > 0 else BACKWARD_COLOR,
                label=f"critical {speed:.0f} Hz ({'F' if sign > 0 else 'B'})")

    handles, labels = ax.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    ax.legend(unique.values(), unique.keys(), fontsize=8, loc="upper left")
    set_span(ax.set_xlim, speeds.min(), speeds.max())
    set_span(ax.set_ylim, 0.0, top)
    ax.set_xlabel("rotor speed [Hz]")
    ax.set_ylabel("whirl frequency [Hz]")
    ax.set_title("Campbell diagram")
    ax.grid(alpha=0.3)
    if isinstance(path_or_ax, (str, Path)):
        fig.savefig(path_or_ax, dpi=150)
        plt.close(fig)
    return fig
