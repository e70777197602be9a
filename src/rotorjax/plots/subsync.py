"""The Sub 1/2/3 regimes over rotor speed (a :class:`rotorjax.SubsyncResult`)."""

from rotorjax.analysis.regimes import REGIMES
from rotorjax.plots._target import draw_on, set_span


def plot_regimes(result, target=None):
    """Regime whirl frequencies over rotor speed, with the 1x line. Returns the Axes.

    ``target``: Axes, a file path or None (see rotorjax.plots._target).
    """

    def draw(ax):
        ax.plot(result.speed_hz, result.speed_hz, "k--", lw=0.8, label="1x")
        for regime in REGIMES:
            ax.plot(result.speed_hz, result.freq_hz[regime.row], ".", ms=3,
                    color=f"C{regime.row}", label=regime.label)
        ax.set_xlabel("rotor speed [Hz]")
        ax.set_ylabel("whirl frequency [Hz]")
        set_span(ax.set_xlim, result.speed_hz.min(), result.speed_hz.max())
        set_span(ax.set_ylim, 0, result.speed_hz.max())
        ax.legend(loc="upper left", fontsize="small")

    return draw_on(target, draw)
