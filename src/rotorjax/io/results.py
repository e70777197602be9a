"""Run-up results: a labelled ``xarray.Dataset`` and its HDF5 file.

The schema is documented in docs/results.md. A run-up writes its file segment by
segment (``ResultWriter.append``) so that an interrupted run keeps what it has
computed; the file also holds the solver state at the end of the last finished
segment, from which ``run_up(..., resume=path)`` continues.
"""

import json
import os
from pathlib import Path

import h5py
import numpy as np
import xarray as xr

from rotorjax._version import __version__

SCHEMA_VERSION = 1

# Sampled channels and their dimensions after "time" (see docs/results.md).
CHANNEL_DIMS = {
    "speed_hz": (),
    "rotation_angle": (),
    "probe_disp": ("probe", "axis"),
    "journal_disp": ("bearing", "axis"),
    "ring_disp": ("bearing", "axis"),
    "shell_disp": ("bearing", "axis"),
    "ring_speed_hz": ("bearing",),
    "eccentricity_inner": ("bearing",),
    "eccentricity_outer": ("bearing",),
    "shell_force": ("bearing", "axis"),
    "housing_probe_disp": ("housing_probe", "direction"),
}
DIRECTIONS = ["x", "y", "z"]


class ResultWriter:
    """Append-only HDF5 writer of a run-up, one call per finished segment.

    The file layout: group ``/samples`` with one resizable dataset per channel
    (first axis time), group ``/checkpoint`` with the state vector, time and step
    size after the last appended segment, and attributes with the coordinates,
    the model and solver description and the package version.
    """

    def __init__(self, path, *, probes, bearings, clearance_inner, clearance_outer, attrs,
                 housing_probes=()):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(self.path.suffix + ".tmp")
        with h5py.File(tmp, "w") as f:
            f.attrs["schema_version"] = SCHEMA_VERSION
            f.attrs["rotorjax_version"] = __version__
            f.attrs["probes"] = json.dumps(list(probes))
            f.attrs["bearings"] = json.dumps(list(bearings))
            f.attrs["housing_probes"] = json.dumps(list(housing_probes))
            f.attrs["status"] = "running"
            for key, value in attrs.items():
                f.attrs[key] = value if isinstance(value, str) else json.dumps(value)
            f["clearance_inner"] = np.asarray(clearance_inner, dtype=float)
            f["clearance_outer"] = np.asarray(clearance_outer, dtype=float)
            sizes = {"probe": len(probes), "bearing": len(bearings), "axis": 2,
                     "housing_probe": len(housing_probes), "direction": len(DIRECTIONS)}
            samples = f.create_group("samples")
            samples.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8", chunks=True)
            for name, dims in CHANNEL_DIMS.items():
                shape = tuple(sizes[d] for d in dims)
                samples.create_dataset(
                    name, shape=(0, *shape), maxshape=(None, *shape), dtype="f8", chunks=True
                )
        os.replace(tmp, self.path)

    @classmethod
    def reopen(cls, path):
        """Continue writing an existing file (for resume)."""
        self = cls.__new__(cls)
        self.path = Path(path)
        return self

    def append(self, time, channels, checkpoint):
        """Append one segment's samples and record the checkpoint after it.

        Every channel is checked before anything is written, so a bad call leaves the
        file as it was.
        """
        missing = [name for name in CHANNEL_DIMS if name not in channels]
        if missing:
            raise KeyError(f"segment lacks channels {missing}")
        lengths = {len(np.asarray(channels[name])) for name in CHANNEL_DIMS}
        if lengths != {len(time)}:
            raise ValueError(f"channel lengths {sorted(lengths)} differ from {len(time)} times")
        with h5py.File(self.path, "a") as f:
            samples = f["samples"]
            n_old = samples["time"].shape[0]
            n_new = n_old + len(time)
            samples["time"].resize((n_new,))
            samples["time"][n_old:] = np.asarray(time)
            for name in CHANNEL_DIMS:
                data = np.asarray(channels[name])
                samples[name].resize((n_new, *data.shape[1:]))
                samples[name][n_old:] = data
            if "checkpoint" in f:
                del f["checkpoint"]
            group = f.create_group("checkpoint")
            for key, value in checkpoint.items():
                group[key] = np.asarray(value)

    def finish(self, status, extra_attrs=None):
        with h5py.File(self.path, "a") as f:
            f.attrs["status"] = status
            for key, value in (extra_attrs or {}).items():
                f.attrs[key] = value if isinstance(value, str) else json.dumps(value)


def read_checkpoint(path):
    """The checkpoint (state, time, step size, ...) after the last finished segment."""
    with h5py.File(path, "r") as f:
        if "checkpoint" not in f:
            return None
        return {key: np.asarray(f["checkpoint"][key]) for key in f["checkpoint"]}


def read_attrs(path):
    with h5py.File(path, "r") as f:
        return {key: _decode_attr(value) for key, value in f.attrs.items()}


def _decode_attr(value):
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str):
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    return value.item() if isinstance(value, np.generic) else value


class RunUpResult:
    """A run-up result: the labelled samples (``.data``, an xarray Dataset) and metadata.

    ``RunUpResult.load(path)`` reads a file written by a run-up; ``.save(path)``
    writes a complete copy. ``result.data`` follows docs/results.md.
    """

    def __init__(self, data: xr.Dataset):
        if "housing_probe_disp" not in data:  # rigid-shell datasets built elsewhere, old files
            if "housing_probe" not in data.coords:
                data = data.assign_coords(housing_probe=[])
            data = data.assign_coords(direction=DIRECTIONS)
            shape = (data.sizes["time"], data.sizes["housing_probe"], len(DIRECTIONS))
            data = data.assign(housing_probe_disp=(
                ("time", *CHANNEL_DIMS["housing_probe_disp"]), np.zeros(shape)))
        self.data = data

    @property
    def status(self) -> str:
        return self.data.attrs.get("status", "unknown")

    def __getitem__(self, name):
        return self.data[name]

    def __repr__(self):
        n = self.data.sizes.get("time", 0)
        return f"RunUpResult(status={self.status!r}, samples={n}, variables={list(self.data)})"

    @classmethod
    def from_arrays(cls, time, channels, *, probes, bearings, clearance_inner, clearance_outer,
                    attrs, final_state=None, housing_probes=()):
        """Build from sampled channels (``channels[name]`` with time first, see CHANNEL_DIMS).

        ``housing_probes``: the housing measurement points recorded by a coupled run
        (``housing_probe_disp``; none for rigid shells, and a missing channel is empty).
        Attributes that are not strings or numbers are stored as JSON strings.
        ``final_state`` (the scaled ODE state at the last sample) is kept as the
        variable ``final_state`` so that a later solve can start from it.
        """
        data_vars = {
            name: (("time", *dims), np.asarray(channels[name]))
            for name, dims in CHANNEL_DIMS.items() if name in channels
        }
        data_vars["clearance_inner"] = (("bearing",), np.asarray(clearance_inner, dtype=float))
        data_vars["clearance_outer"] = (("bearing",), np.asarray(clearance_outer, dtype=float))
        if final_state is not None:
            data_vars["final_state"] = (("state",), np.asarray(final_state, dtype=float))
        coords = {"time": np.asarray(time), "probe": list(probes), "bearing": list(bearings),
                  "axis": ["x", "y"], "housing_probe": list(housing_probes),
                  "direction": DIRECTIONS}
        flat_attrs = {k: v if isinstance(v, (str, int, float)) else json.dumps(v)
                      for k, v in attrs.items()}
        return cls(xr.Dataset(data_vars, coords=coords, attrs=flat_attrs))

    def attr(self, name):
        """An attribute, decoded from JSON where it was stored as JSON."""
        return _decode_attr(self.data.attrs[name])

    @classmethod
    def load(cls, path):
        attrs = read_attrs(path)
        with h5py.File(path, "r") as f:
            samples = f["samples"]
            time = np.asarray(samples["time"])
            channels = {name: np.asarray(samples[name]) for name in CHANNEL_DIMS
                        if name in samples}
            clearance_inner = np.asarray(f["clearance_inner"])
            clearance_outer = np.asarray(f["clearance_outer"])
        checkpoint = read_checkpoint(path)
        probes, bearings = attrs.pop("probes"), attrs.pop("bearings")
        housing_probes = attrs.pop("housing_probes", [])
        return cls.from_arrays(time, channels, probes=probes, bearings=bearings,
                               housing_probes=housing_probes,
                               clearance_inner=clearance_inner,
                               clearance_outer=clearance_outer, attrs=attrs,
                               final_state=None if checkpoint is None else checkpoint.get("state"))

    def save(self, path):
        """Write a complete result file (same layout as a run-up writes)."""
        d = self.data
        attrs = {k: v for k, v in d.attrs.items() if k not in ("rotorjax_version", "status")}
        writer = ResultWriter(
            path,
            probes=[str(p) for p in d["probe"].values],
            bearings=[str(b) for b in d["bearing"].values],
            housing_probes=[str(p) for p in d["housing_probe"].values],
            clearance_inner=d["clearance_inner"].values,
            clearance_outer=d["clearance_outer"].values,
            attrs=attrs,
        )
        checkpoint = {} if "final_state" not in d else {"state": d["final_state"].values}
        writer.append(d["time"].values, {n: d[n].values for n in CHANNEL_DIMS}, checkpoint)
        writer.finish(self.status)
