"""Whirl signals out of a run-up Dataset (docs/results.md): ``x + i y`` of one channel.

Plain NumPy / xarray: the recorded channels with an ``axis`` dimension, and the film
relative motions ``"inner"`` and ``"outer"`` derived from them.
"""

import numpy as np
import xarray as xr

from rotorjax.dynamics.recorder import CHANNELS

DERIVED_CHANNELS = {
    "inner": ("journal_disp", "ring_disp", "clearance_inner"),
    "outer": ("ring_disp", "shell_disp", "clearance_outer"),
}
"""Film relative motions (docs/results.md): (member a - member b) / clearance."""
UNITS = {name: channel.units for name, channel in CHANNELS.items() if "axis" in channel.dims}
UNITS |= {"inner": "C_i", "outer": "C_o"}


def whirl_signal(data: xr.Dataset, channel: str, selector: str | None = None) -> np.ndarray:
    """The complex whirl signal ``x + i y`` of one channel of a run-up Dataset.

    ``channel`` is a variable of docs/results.md with an ``axis`` dimension
    (``"probe_disp"``, ``"journal_disp"``, ``"ring_disp"``, ``"shell_disp"``,
    ``"shell_force"``) or a film's relative motion: ``"inner"`` =
    (journal - ring) / C_i, ``"outer"`` = (ring - shell) / C_o. ``selector`` picks
    the entry of its other dimension (a probe name for ``probe_disp``, a bearing name
    otherwise); None takes the first.
    """
    return labelled_whirl_signal(data, channel, selector)[0]


def labelled_whirl_signal(data: xr.Dataset, channel: str, selector: str | None):
    """``(signal, label)``: :func:`whirl_signal` and its label, e.g. ``"inner[turbine]"``."""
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
