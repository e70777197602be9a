"""The housing design history (a :class:`rotorjax.HousingDesign`)."""

import numpy as np

from rotorjax.plots._target import draw_on


def plot_design(design, target=None):
    """Followed eigenfrequencies over the optimisation steps, with the excitation band and
    its margin shaded. ``target``: Axes, a file path or None. Returns the Axes."""

    def draw(ax):
        low, high = (float(v) for v in design.objective.band)
        margin = float(design.objective.margin_hz)
        ax.axhspan(low - margin, high + margin, color="0.9", label="band + margin")
        ax.axhspan(low, high, color="C1", alpha=0.3, label="excitation band")
        for i, name in enumerate(design.objective.mode_names):
            ax.plot(np.asarray(design.frequencies_hz[:, i]), label=name)
        ax.set_xlabel("optimisation step")
        ax.set_ylabel("eigenfrequency [Hz]")
        ax.legend(fontsize="small")

    return draw_on(target, draw)
