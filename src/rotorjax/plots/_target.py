"""Where a plot method draws: onto given Axes, or into a new figure saved to a file.

Every ``.plot*`` method of a result takes one ``target``: a matplotlib ``Axes`` (draw
there, the caller owns the figure), a path (draw into a new figure and save it as PNG, or
whatever the suffix says), or ``None`` (a new figure, returned through the
Axes' ``.figure``). Figures are built with ``matplotlib.figure.Figure`` directly, not
through pyplot, so no global figure state and no GUI backend are involved.
"""

from collections.abc import Callable
from os import PathLike

SAVE_DPI = 150


def draw_on(
    target,
    draw: Callable,
    *,
    projection: str | None = None,
    figsize: tuple[float, float] = (7.0, 5.0),
):
    """Call ``draw(ax)`` on the Axes that ``target`` names and return that Axes.

    ``projection="3d"`` asks for 3D Axes; given Axes must then be 3D as well.
    """
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    if isinstance(target, Axes):
        if projection is not None and target.name != projection:
            raise ValueError(
                f"target: these Axes have projection {target.name!r}, the plot needs "
                f"{projection!r} (e.g. fig.add_subplot(projection={projection!r}))"
            )
        draw(target)
        return target
    if target is not None and not isinstance(target, str | PathLike):
        raise ValueError(f"target: expected Axes, a path or None, got {type(target).__name__}")
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot(projection=projection)
    draw(ax)
    if target is not None:
        fig.savefig(target, dpi=SAVE_DPI)
    return ax


def set_span(set_limits: Callable, low, high) -> None:
    """``set_limits(low, high)`` (e.g. ``ax.set_xlim``) where the data span a range;
    otherwise (one sample, a constant speed) matplotlib keeps its own limits instead of
    warning about a singular axis."""
    if high > low:
        set_limits(low, high)
