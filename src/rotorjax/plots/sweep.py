"""Figures of a sweep (rotorjax.SweepResult): stability map, onset speeds, Sub 2 band.

Every function takes a ``target`` (Axes, a file path or None; rotorjax.plots._target)
and returns the Axes. The first parameter of the sweep is the x axis of the onset and
band plots; members that differ in the other parameters are drawn as separate series,
labelled by those values.
"""

import json

import numpy as np

from rotorjax.analysis.regimes import REGIMES, Regime
from rotorjax.plots._target import draw_on

REGIME_CATEGORIES = ("none", *(r.label for r in REGIMES),
                     f"{Regime.SUB2.label} + {Regime.SUB3.label}", "other mix")
_COLOURS = ("#ffffff", "C0", "C1", "C2", "C3", "C4")


def regime_category(sub1, sub2, sub3) -> np.ndarray:
    """Index into REGIME_CATEGORIES per window (NaN where the member did not get there)."""
    sub1, sub2, sub3 = (np.asarray(a, dtype=float) for a in (sub1, sub2, sub3))
    count = np.nan_to_num(sub1) + np.nan_to_num(sub2) + np.nan_to_num(sub3)
    code = np.select([count == 0, (count == 1) & (sub1 == 1), (count == 1) & (sub2 == 1),
                      (count == 1) & (sub3 == 1), (count == 2) & (sub2 == 1) & (sub3 == 1)],
                     [0, 1, 2, 3, 4], 5).astype(float)
    return np.where(np.isnan(sub1), np.nan, code)


def short_names(paths) -> list[str]:
    """The shortest dotted suffix of each path that tells the paths apart
    (``inner.clearance``, ``outer.clearance``)."""
    parts = [p.split(".") for p in paths]
    for n in range(1, max(map(len, parts), default=1) + 1):
        names = [".".join(p[-n:]) for p in parts]
        if len(set(names)) == len(names):
            return names
    return list(paths)


def _label(paths, row, skip=()) -> str:
    names = short_names(paths)
    return ", ".join(f"{name} = {v:.4g}" for j, (name, v) in enumerate(zip(names, row))
                     if j not in skip)


def plot_stability_map(stability, target=None):
    """Sub 1/2/3 regimes over rotor speed (x) and member (y, labelled by its parameter
    values, sorted by them); grey where a member stopped before that speed."""
    from matplotlib.colors import BoundaryNorm, ListedColormap
    from matplotlib.patches import Patch

    paths = json.loads(stability.attrs["parameters"])
    values = np.stack([stability[p].values for p in paths], axis=1)
    order = np.lexsort(values.T[::-1])
    codes = regime_category(*(stability[r.value].values for r in REGIMES))[order]
    speed = stability["speed_hz"].values

    def draw(ax):
        cmap = ListedColormap(_COLOURS).with_extremes(bad="0.8")
        norm = BoundaryNorm(np.arange(-0.5, len(_COLOURS)), cmap.N)
        if speed.size:
            ax.pcolormesh(speed, np.arange(len(order)), np.ma.masked_invalid(codes), cmap=cmap,
                          norm=norm, shading="nearest")
        ax.set_yticks(np.arange(len(order)), [_label(paths, values[i]) for i in order],
                      fontsize="x-small" if len(order) > 12 else "small")
        ax.set_xlabel("rotor speed [Hz]")
        ax.set_title("subsynchronous regimes", fontsize="medium")
        handles = [Patch(facecolor=c, edgecolor="k", lw=0.3, label=n)
                   for c, n in zip(_COLOURS, REGIME_CATEGORIES)]
        handles.append(Patch(facecolor="0.8", label="not reached"))
        ax.legend(handles=handles, fontsize="x-small", loc="upper left",
                  bbox_to_anchor=(1.01, 1.0))

    return draw_on(target, draw, figsize=(9.0, max(3.5, 0.25 * len(order) + 1.5)))


def _series(result):
    """``(x values, rows of each series, label of each series)``: members grouped by their
    values of every parameter but the first."""
    values = result.values
    groups = {}
    for i, row in enumerate(values):
        groups.setdefault(tuple(row[1:]), []).append(i)
    labels = [_label(result.paths, (np.nan, *key), skip=(0,)) if key else None
              for key in groups]
    return values[:, 0], [sorted(g, key=lambda i: values[i, 0]) for g in groups.values()], labels


def _column(result, key):
    return np.array([np.nan if e.get(key) is None else float(e[key]) for e in result.summary])


def plot_onsets(result, target=None):
    """Sub 1 (fully developed), Sub 1 -> Sub 2 and Sub 3 onset speeds over the first
    parameter, one series per value of the others."""
    x, groups, labels = _series(result)
    kinds = (("sub1_onset_hz", Regime.SUB1.label, "o"),
             ("sub1_to_sub2_hz", "Sub 1 -> 2", "s"),
             ("sub3_onset_hz", Regime.SUB3.label, "^"))

    def draw(ax):
        for g, (rows, label) in enumerate(zip(groups, labels)):
            for key, name, marker in kinds:
                y = _column(result, key)[rows]
                ax.plot(x[rows], y, marker=marker, color=f"C{g % 10}", ls="-" if g < 10 else
                        "--", label=f"{name}" + (f" ({label})" if label else ""), ms=4)
        ax.set_xlabel(result.paths[0])
        ax.set_ylabel("onset rotor speed [Hz]")
        ax.legend(fontsize="x-small", ncol=1 + len(groups) // 4)

    return draw_on(target, draw)


def plot_sub2_band(result, target=None):
    """The band of Sub 2 whirl frequencies (lowest to highest) over the first parameter."""
    x, groups, labels = _series(result)
    low, high = (np.array([np.nan if not e.get("sub2_band_hz") else e["sub2_band_hz"][k]
                           for e in result.summary]) for k in (0, 1))
    width = np.ptp(x) / max(4 * len(x), 1) if np.ptp(x) > 0 else 1.0

    def draw(ax):
        for g, (rows, label) in enumerate(zip(groups, labels)):
            shift = (g - (len(groups) - 1) / 2) * width / max(len(groups), 1)
            ax.vlines(x[rows] + shift, low[rows], high[rows], color=f"C{g % 10}", lw=4,
                      label=label or Regime.SUB2.label)
        ax.set_xlabel(result.paths[0])
        ax.set_ylabel("Sub 2 whirl frequency [Hz]")
        if any(labels):
            ax.legend(fontsize="x-small")

    return draw_on(target, draw)


def plot_sweep(result, out) -> list:
    """``stability_map.png``, ``onsets.png`` and ``sub2_band.png`` into the folder ``out``."""
    from pathlib import Path

    out = Path(out)
    written = [out / "stability_map.png", out / "onsets.png", out / "sub2_band.png"]
    plot_stability_map(result.stability, written[0])
    plot_onsets(result, written[1])
    plot_sub2_band(result, written[2])
    return written
