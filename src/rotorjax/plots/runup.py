"""The run-up figure, laid out like the seed paper's Fig. 3.

(a) vertical displacement of a probe (the compressor-side measurement point) with the
rotor frequency on a twin axis, (b) the inner and outer eccentricities of both bearings,
(c) the 3D waterfall and (d) its top view, both of the probe's whirl ``x + i y``
(:func:`rotorjax.analysis.waterfall.waterfall`). Long records are thinned for drawing
by :func:`envelope_decimate`, which keeps every local extreme of the oscillation.
"""

from os import PathLike

import numpy as np

from rotorjax.analysis.waterfall import as_dataset, waterfall

DEFAULT_MAX_POINTS = 4000
MICRO = 1e6


def envelope_decimate(time_s, values, max_points: int = DEFAULT_MAX_POINTS):
    """At most ``max_points`` samples that keep the min and max of each stretch of the record.

    The record is cut into ``max_points // 2`` equal buckets of consecutive samples; each gives
    its smallest and largest sample, in time order, so the drawn envelope of an
    oscillation is exact. Records with at most ``max_points`` samples are returned whole.
    """
    time_s, values = np.asarray(time_s), np.asarray(values)
    if max_points < 2:
        raise ValueError(f"max_points: need at least 2, got {max_points}")
    n = values.shape[0]
    if n <= max_points:
        return time_s, values
    edges = np.linspace(0, n, max_points // 2 + 1).astype(int)
    size = int(np.max(np.diff(edges)))
    # each bucket's samples, the shorter buckets padded with their own last sample
    index = np.minimum(edges[:-1, None] + np.arange(size), edges[1:, None] - 1)
    bucket = values[index]
    lowest, highest = bucket.argmin(axis=1), bucket.argmax(axis=1)
    first = np.take_along_axis(index, np.minimum(lowest, highest)[:, None], axis=1)
    second = np.take_along_axis(index, np.maximum(lowest, highest)[:, None], axis=1)
    keep = np.concatenate([first, second], axis=1).ravel()
    return time_s[keep], values[keep]


def plot_runup(
    data,
    path: str | PathLike,
    *,
    probe: str | None = None,
    window_s: float | None = None,
    freq_range_hz: tuple[float, float] | None = None,
    max_points: int = DEFAULT_MAX_POINTS,
):
    """Write the Fig. 3-like run-up figure of ``data`` (docs/results.md) to ``path``.

    ``probe``: the probe of panels (a), (c), (d) (None: the first); ``window_s`` and
    ``freq_range_hz`` go to the waterfall (None: its defaults). ``data`` may also be a
    ``RunUpResult``. Returns ``path``.
    """
    from matplotlib.figure import Figure

    data = as_dataset(data)
    result = waterfall(data, "probe_disp", probe, window_s)  # checks the probe name
    probe = str(data["probe"].values[0]) if probe is None else probe
    time_s = data["time"].values
    fig = Figure(figsize=(13, 9), layout="constrained")
    grid = fig.add_gridspec(2, 2)

    ax = fig.add_subplot(grid[0, 0])
    vertical = data["probe_disp"].sel(probe=probe, axis="y").values * MICRO
    ax.plot(*envelope_decimate(time_s, vertical, max_points), color="C0", lw=0.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{probe} vertical displacement [um]", color="C0")
    twin = ax.twinx()
    twin.plot(*envelope_decimate(time_s, data["speed_hz"].values, max_points), color="C3")
    twin.set_ylabel("rotor frequency f [Hz]", color="C3")
    ax.set_title("(a)", loc="left")

    ax = fig.add_subplot(grid[0, 1])
    for bearing in data["bearing"].values:
        for film in ("inner", "outer"):
            eccentricity = data[f"eccentricity_{film}"].sel(bearing=bearing).values
            ax.plot(
                *envelope_decimate(time_s, eccentricity, max_points),
                lw=0.5,
                label=f"{bearing} {film}",
            )
    ax.set_xlabel("time [s]")
    ax.set_ylabel("eccentricity [-]")
    ax.set_ylim(0, 1)
    ax.legend(loc="best", fontsize="small", ncols=2)
    ax.set_title("(b)", loc="left")

    ax = fig.add_subplot(grid[1, 0], projection="3d")
    result.plot_3d(ax, freq_range_hz=freq_range_hz, scale=MICRO, unit="um")
    ax.set_title("(c)", loc="left")
    ax = fig.add_subplot(grid[1, 1])
    result.plot_top(ax, freq_range_hz=freq_range_hz, scale=MICRO, unit="um")
    ax.set_title("(d)", loc="left")

    fig.savefig(path, dpi=150)
    return path
