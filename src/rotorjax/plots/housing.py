"""Housing figures: mode shapes (paper Fig. 2) and decoupled responses (Figs. 4, 5).

Figures are built with ``matplotlib.figure.Figure`` (no pyplot state); each function
saves to ``path`` when one is given and returns the Figure.
"""

import numpy as np

from rotorjax.analysis.resonance import shell_waterfall
from rotorjax.linalg.eigen import undamped_modes
from rotorjax.model.housing import label_mode_shapes, real_mode_shapes
from rotorjax.plots.runup import DEFAULT_MAX_POINTS, envelope_decimate

N_MODES_SHOWN = 4
DEFORMATION_SHARE = 0.15  # largest drawn displacement / size of the housing


def _modes_to_show(labels, count):
    """The first ``count`` bending modes (the paper's four), then the lowest others."""
    bending = [k for k, kind in enumerate(labels.kind) if kind == "bending"]
    others = [k for k in range(len(labels.kind)) if k not in bending]
    return sorted((bending + others)[:count])


def plot_housing_modes(housing, modal_result=None, path=None, *, modes=None, scale=None):
    """Undeformed (grey) and deformed frame of four housing modes, like the paper's Fig. 2.

    ``modal_result``: a ``rotorjax.modal_analysis(housing)`` result, or None for the
    undamped modes; ``modes``: mode indices (default: the first four bending modes by
    :func:`rotorjax.model.housing.label_mode_shapes`); ``scale``: drawing scale of the
    mode shapes (default: the largest displacement drawn at 15 % of the housing size).
    Needs ``housing.geometry``.
    """
    from matplotlib.figure import Figure

    geometry = housing.geometry
    if geometry is None:
        raise ValueError("plot_housing_modes: the housing has no geometry to draw")
    if modal_result is None:
        omega, shapes = undamped_modes(housing.M, housing.K)
        freqs = np.asarray(omega) / (2 * np.pi)
    else:
        freqs, shapes = modal_result.frequencies_hz, modal_result.mode_shapes
    shapes = real_mode_shapes(np.asarray(shapes))
    labels = label_mode_shapes(housing, freqs, shapes) if geometry.sections else None
    if modes is None:
        modes = (_modes_to_show(labels, N_MODES_SHOWN) if labels is not None
                 else list(range(N_MODES_SHOWN)))
    nodes = np.asarray(geometry.nodes)
    moves = np.asarray(geometry.translations(shapes))
    size = np.ptp(nodes, axis=0).max()
    clamped = np.array([all(i < 0 for i in dofs) for dofs in geometry.node_dofs])
    fig = Figure(figsize=(6.5 * min(len(modes), 2), 5.5 * ((len(modes) + 1) // 2)),
                 layout="constrained")
    for panel, k in enumerate(modes):
        ax = fig.add_subplot((len(modes) + 1) // 2, min(len(modes), 2), panel + 1,
                             projection="3d")
        shape = moves[:, :, k]
        factor = scale if scale is not None else DEFORMATION_SHARE * size / np.abs(shape).max()
        deformed = nodes + factor * shape
        for i, j in geometry.edges:
            ax.plot(*nodes[[i, j]].T * 1e3, color="0.7", lw=1.0)
            ax.plot(*deformed[[i, j]].T * 1e3, color="C0", lw=1.6)
        if clamped.any():
            ax.scatter(*nodes[clamped].T * 1e3, color="k", marker="s", s=14)
        name = labels.name[k] if labels is not None else f"mode {k}"
        ax.set_title(f"{name}: {float(freqs[k]):.0f} Hz", fontsize="medium")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
        ax.view_init(elev=20, azim=-60, vertical_axis="y")
        ax.set_box_aspect(np.ptp(nodes, axis=0) + 0.2 * size)
    if path is not None:
        fig.savefig(path, dpi=150)
    return fig


def _time_panel(ax, response, values, labels, max_points, title):
    time_s = np.asarray(response.time)
    for k, label in enumerate(labels):
        ax.plot(*envelope_decimate(time_s, values[:, k], max_points), lw=0.5, label=label)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("displacement / C_o [-]")
    ax.legend(loc="upper left", fontsize="small")
    ax.set_title(title, loc="left")
    if response.speed_hz is not None:
        twin = ax.twinx()
        twin.plot(*envelope_decimate(time_s, np.asarray(response.speed_hz), max_points),
                  color="C3", lw=1.0)
        twin.set_ylabel("rotor frequency f [Hz]", color="C3")


def plot_housing_response(response, path=None, *, kind="shells", window_s=None,
                          freq_range_hz=None, max_points=DEFAULT_MAX_POINTS):
    """The decoupled housing response like the paper's Fig. 4 or Fig. 5.

    ``kind="shells"`` (Fig. 4): (a), (b) the normalised x and y displacements of the
    compressor- and turbine-side shells with the rotor frequency; (c), (d) the
    waterfalls (top view) of their x displacement. ``kind="probes"`` (Fig. 5): the
    x, y, z displacements of each measurement point. ``freq_range_hz`` (default:
    0 to 1.2 x the top speed) and ``window_s`` go to the waterfalls.
    """
    from matplotlib.figure import Figure

    if kind not in ("shells", "probes"):
        raise ValueError(f"kind: {kind!r}, expected 'shells' or 'probes'")
    if kind == "probes":
        n = len(response.probe_names)
        fig = Figure(figsize=(7 * n, 4.5), layout="constrained")
        values = np.asarray(response.probe_disp_normalised)
        for p, name in enumerate(response.probe_names):
            _time_panel(fig.add_subplot(1, n, p + 1), response, values[:, p], ("x", "y", "z"),
                        max_points, f"({chr(97 + p)}) {name} measurement point")
    else:
        n = len(response.bearing_names)
        fig = Figure(figsize=(7 * n, 9), layout="constrained")
        values = np.asarray(response.shell_disp_normalised)
        for b, name in enumerate(response.bearing_names):
            _time_panel(fig.add_subplot(2, n, b + 1), response, values[:, b], ("x", "y"),
                        max_points, f"({chr(97 + b)}) {name}-side bearing shell")
            if response.speed_hz is None:
                continue
            result = shell_waterfall(response, name, "x", window_s)
            top = 1.2 * float(np.max(np.asarray(response.speed_hz)))
            ax = fig.add_subplot(2, n, n + b + 1)
            result.plot_top(ax, freq_range_hz=freq_range_hz or (0.0, top))
            ax.set_title(f"({chr(97 + n + b)}) waterfall of {name} shell x", loc="left")
    if path is not None:
        fig.savefig(path, dpi=150)
    return fig
