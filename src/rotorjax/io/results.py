"""Run-up results: a labelled ``xarray.Dataset`` and its HDF5 file.

The schema is documented in docs/results.md. A run-up writes its file segment by
segment (:class:`HDF5Recorder`, the file recorder of :mod:`rotorjax.dynamics.recorder`)
so that an interrupted run keeps what it has computed; the file also holds the solver
state at the end of the last committed segment, from which
``run_up(..., resume=path)`` continues.

Atomic segments: each append writes the samples and a new checkpoint group, flushes and
closes the file, and only then writes the commit marker (the root attribute
``committed`` = [samples, checkpoint number]) in a second flushed write. A process
killed inside an append leaves rows beyond the marker and an orphan checkpoint; loading
ignores them and the next append writes over them, so a file always reads as its last
committed segment. A failed write (disk full) raises :class:`ResultWriteError` at once.
"""

import json
import os
import time
from pathlib import Path

import h5py
import numpy as np
import xarray as xr

from rotorjax._version import __version__
from rotorjax.dynamics.recorder import (
    CHANNEL_DIMS,
    DIRECTIONS,
    Checkpoint,
    RecorderError,
    StoredRun,
    check_segment,
)
from rotorjax.io.lock import OutputLock

SCHEMA_VERSION = 2  # 2: the commit marker and numbered checkpoints; 1 still loads
DIRECTIONS = list(DIRECTIONS)
COMMITTED = "committed"


class ResultFileError(ValueError):
    """A file that is not a readable run-up result (garbage, truncated, another schema)."""


class ResultWriteError(RecorderError):
    """Writing a segment failed (e.g. disk full); the committed segments before it stay."""


LOCK_WAIT_S = 30.0  # how long a write waits for readers holding HDF5's file lock


def _open(path, mode="r"):
    """``h5py.File``; an unreadable file raises ResultFileError naming it.

    Readers take no HDF5 file lock, so that reading a result while its run writes it
    (a script watching the file, ``rotorjax`` on the folder) never makes a write fail;
    what they read is bounded by the commit marker. A writer meeting another program's
    lock waits up to :data:`LOCK_WAIT_S`, then fails as a write error (resumable).
    """
    deadline = time.monotonic() + LOCK_WAIT_S
    while True:
        try:
            return h5py.File(path, mode, locking=False) if mode == "r" else h5py.File(path, mode)
        except FileNotFoundError:
            raise ResultFileError(f"{path}: no such result file") from None
        except OSError as error:
            if mode != "r" and "unable to lock file" in str(error):
                if time.monotonic() < deadline:
                    time.sleep(0.05)
                    continue
                raise ResultWriteError(f"cannot write {path}: another program holds its "
                                       f"file lock ({error})") from error
            if mode != "r" and isinstance(error, PermissionError):
                raise ResultWriteError(f"cannot write {path}: {error}") from error
            raise ResultFileError(f"{path}: not a readable run-up result file (not HDF5, "
                                  f"truncated or damaged: {error})") from None


def _committed(f, path):
    """``(samples, checkpoint number)`` committed in an open file (schema 1: all rows)."""
    if "samples" not in f or "time" not in f["samples"]:
        raise ResultFileError(f"{path}: not a run-up result file (no /samples/time)")
    if COMMITTED in f.attrs:
        n, number = (int(v) for v in np.asarray(f.attrs[COMMITTED]))
    else:  # schema 1: every row counts, and every channel has one length
        n, number = f["samples"]["time"].shape[0], None
        lengths = {data.shape[0] for data in f["samples"].values()}
        if len(lengths) > 1:
            raise ResultFileError(f"{path}: truncated: channel lengths differ "
                                  f"{sorted(lengths)}")
    for name, data in f["samples"].items():
        if data.shape[0] < n:
            raise ResultFileError(f"{path}: truncated: {name} has {data.shape[0]} rows, "
                                  f"{n} are committed")
    return n, number


METADATA_MARGIN_BYTES = 256 * 1024


def _check_space(path, samples, n_old, n_new, checkpoint):
    """Room on the disk (and under the file-size limit) for the chunks a segment adds.

    HDF5 cannot recover from a write that fails for want of space (its dirty metadata
    then fails every later close, up to a crash), so a segment that may not fit is
    refused before anything is written: ``OSError(ENOSPC)``.
    """
    import errno
    import math
    import resource

    needed = METADATA_MARGIN_BYTES + sum(np.asarray(v).nbytes for v in checkpoint.values())
    for data in samples.values():
        rows = data.chunks[0] if data.chunks else 1
        chunk_bytes = data.dtype.itemsize * math.prod(data.chunks or data.shape[1:] or (1,))
        needed += (math.ceil(n_new / rows) - math.ceil(n_old / rows)) * chunk_bytes
    stat = os.statvfs(path.parent)
    free = stat.f_bavail * stat.f_frsize
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    room = free if limit == resource.RLIM_INFINITY else min(free, limit - path.stat().st_size)
    if needed > room:
        raise OSError(errno.ENOSPC, f"No space left on device (a segment needs up to "
                                    f"{needed} bytes, {max(room, 0)} are free)")


def _checkpoint_group(f, number):
    if number is None:
        return f.get("checkpoint")
    return f.get(f"checkpoints/{number}")


def _write_attr(f, key, value):
    f.attrs[key] = value if isinstance(value, str) else json.dumps(value)


class ResultWriter:
    """Append-only HDF5 writer of a run-up, one atomic call per finished segment.

    The file layout: group ``/samples`` with one resizable dataset per channel
    (first axis time), group ``/checkpoints/<n>`` with the state vector and step counts
    after the committed segment, the commit marker ``committed`` and attributes with the
    coordinates, the model and solver description and the package version.
    """

    def __init__(self, path, *, probes, bearings, clearance_inner, clearance_outer, attrs,
                 housing_probes=()):
        self.path = Path(path)
        tmp = self.path.with_suffix(self.path.suffix + ".tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with h5py.File(tmp, "w") as f:
                f.attrs["schema_version"] = SCHEMA_VERSION
                f.attrs["rotorjax_version"] = __version__
                f.attrs["probes"] = json.dumps(list(probes))
                f.attrs["bearings"] = json.dumps(list(bearings))
                f.attrs["housing_probes"] = json.dumps(list(housing_probes))
                f.attrs["status"] = "running"
                for key, value in attrs.items():
                    _write_attr(f, key, value)
                f["clearance_inner"] = np.asarray(clearance_inner, dtype=float)
                f["clearance_outer"] = np.asarray(clearance_outer, dtype=float)
                sizes = {"probe": len(probes), "bearing": len(bearings), "axis": 2,
                         "housing_probe": len(housing_probes), "direction": len(DIRECTIONS)}
                samples = f.create_group("samples")
                samples.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8",
                                       chunks=True)
                for name, dims in CHANNEL_DIMS.items():
                    shape = tuple(sizes[d] for d in dims)
                    samples.create_dataset(name, shape=(0, *shape), maxshape=(None, *shape),
                                           dtype="f8", chunks=True)
                f.create_group("checkpoints")
                f.attrs[COMMITTED] = np.array([0, -1], dtype=np.int64)
                f.flush()
            os.replace(tmp, self.path)
        except OSError as error:
            raise ResultWriteError(f"cannot create {self.path}: {error}") from error

    @classmethod
    def reopen(cls, path):
        """Continue writing an existing file (for resume)."""
        self = cls.__new__(cls)
        self.path = Path(path)
        with _open(self.path) as f:
            _committed(f, self.path)
        return self

    def append(self, time, channels, checkpoint):
        """Append one segment's samples and the checkpoint after it, then commit them.

        Every channel is checked before anything is written, so a bad call leaves the
        file as it was; a write error raises ResultWriteError with the file still at
        its last committed segment.
        """
        check_segment(time, channels)
        checkpoint = checkpoint.as_arrays() if isinstance(checkpoint, Checkpoint) else checkpoint
        try:
            n_new, number = self._write_segment(time, channels, checkpoint)
            self._commit(n_new, number)
        except (OSError, RuntimeError) as error:  # h5py reports failed writes as either
            segment = checkpoint.get("segment")
            which = f"segment {int(segment)}" if segment is not None else "a segment"
            raise ResultWriteError(f"cannot write {which} to {self.path}: {error}; the "
                                   "segments committed before it are kept") from error

    def _write_segment(self, time, channels, checkpoint):
        """Samples after the committed ones and checkpoint ``number``; not yet committed."""
        with _open(self.path, "a") as f:
            n_old, number = _committed(f, self.path)
            number = 0 if number is None else number + 1
            samples = f["samples"]
            n_new = n_old + len(time)
            _check_space(self.path, samples, n_old, n_new, checkpoint)
            for name, data in (("time", np.asarray(time)),
                               *((n, np.asarray(channels[n])) for n in CHANNEL_DIMS)):
                samples[name].resize((n_new, *data.shape[1:]))  # cuts a torn tail too
                samples[name][n_old:] = data
            checkpoints = f.require_group("checkpoints")
            if str(number) in checkpoints:  # the orphan of a torn append
                del checkpoints[str(number)]
            group = checkpoints.create_group(str(number))
            for key, value in checkpoint.items():
                group[key] = np.asarray(value)
            f.flush()
        return n_new, number

    def _commit(self, n_samples, number):
        """The commit marker, written last; then the older checkpoints go."""
        with _open(self.path, "a") as f:
            f.attrs[COMMITTED] = np.array([n_samples, number], dtype=np.int64)
            f.flush()
            for old in [k for k in f["checkpoints"] if k != str(number)]:
                del f["checkpoints"][old]
            if "checkpoint" in f:  # schema 1
                del f["checkpoint"]
            f.flush()

    def finish(self, status, extra_attrs=None):
        try:
            with _open(self.path, "a") as f:
                f.attrs["status"] = status
                for key, value in (extra_attrs or {}).items():
                    _write_attr(f, key, value)
                f.flush()
        except OSError as error:
            raise ResultWriteError(f"cannot record status {status!r} in {self.path}: "
                                   f"{error}") from error


def read_checkpoint(path):
    """The checkpoint (state, segment, step counts) after the last committed segment."""
    with _open(path) as f:
        _, number = _committed(f, path)
        group = _checkpoint_group(f, number)
        if group is None:
            return None
        return {key: np.asarray(group[key]) for key in group}


def read_attrs(path):
    with _open(path) as f:
        return {key: _decode_attr(value) for key, value in f.attrs.items()}


def _decode_attr(value):
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str):
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value.item() if isinstance(value, np.generic) else value


class HDF5Recorder:
    """The run-up recorder (:class:`rotorjax.dynamics.recorder.Recorder`) of one HDF5 file.

    ``resume=False`` creates the file (replacing one there); ``resume=True`` continues
    the run in it. The file is locked (``<file>.lock``) from ``start`` to ``close``.
    """

    def __init__(self, path, *, resume=False):
        self.path = Path(path)
        self.resume = resume
        self.writer = None
        self._running = not resume  # the file says "running" (a new one starts so)
        self._lock = OutputLock(self.path.with_name(self.path.name + ".lock"), str(self.path))

    def start(self, meta):
        if self.resume and not self.path.is_file():
            raise ResultFileError(f"nothing to resume: {self.path} does not exist")
        try:
            self._lock.acquire()
        except OSError as error:
            raise ResultWriteError(f"cannot lock {self.path}: {error}") from error
        if self.resume:
            self.writer = ResultWriter.reopen(self.path)
            attrs = read_attrs(self.path)
            checkpoint = read_checkpoint(self.path)
            run_info = attrs.get("run_info")
            message = run_info.get("message", "") if isinstance(run_info, dict) else ""
            if checkpoint is not None and "segment" not in checkpoint:
                checkpoint = None
            return StoredRun(attrs, str(attrs.get("status", "unknown")), message,
                             None if checkpoint is None else Checkpoint.from_arrays(checkpoint))
        self.writer = ResultWriter(
            self.path, probes=meta.probes, bearings=meta.bearings,
            housing_probes=meta.housing_probes, clearance_inner=meta.clearance_inner,
            clearance_outer=meta.clearance_outer, attrs=meta.attrs)
        return None

    def append(self, time, channels, checkpoint):
        self.writer.append(time, channels, checkpoint)
        if not self._running:
            # a continued run is in progress again: killed from here on, the file says
            # "running" (in progress, or killed), not the "interrupted" of its Ctrl-C
            self.writer.finish("running")
            self._running = True

    def finish(self, status, info):
        self.writer.finish(status, {"run_info": info})

    def close(self):
        self._lock.release()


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

    @classmethod
    def from_memory(cls, recorder, outcome):
        """From a :class:`rotorjax.dynamics.recorder.MemoryRecorder` and the run's outcome."""
        meta = outcome.meta
        return cls.from_arrays(
            recorder.time, recorder.channels, probes=meta.probes, bearings=meta.bearings,
            housing_probes=meta.housing_probes, clearance_inner=meta.clearance_inner,
            clearance_outer=meta.clearance_outer,
            attrs={**meta.attrs, "status": outcome.status, "run_info": outcome.info,
                   "rotorjax_version": __version__},
            final_state=outcome.final_state)

    def attr(self, name):
        """An attribute, decoded from JSON where it was stored as JSON."""
        return _decode_attr(self.data.attrs[name])

    @classmethod
    def load(cls, path):
        """Read a result file: its committed samples (a torn last append is left out)."""
        attrs = read_attrs(path)
        attrs.pop(COMMITTED, None)
        with _open(path) as f:
            n, _ = _committed(f, path)
            try:
                samples = f["samples"]
                time = np.asarray(samples["time"][:n])
                channels = {name: np.asarray(samples[name][:n]) for name in CHANNEL_DIMS
                            if name in samples}
                clearance_inner = np.asarray(f["clearance_inner"])
                clearance_outer = np.asarray(f["clearance_outer"])
                probes, bearings = attrs.pop("probes"), attrs.pop("bearings")
            except KeyError as error:
                raise ResultFileError(f"{path}: not a complete run-up result file "
                                      f"({error})") from None
        checkpoint = read_checkpoint(path)
        housing_probes = attrs.pop("housing_probes", [])
        try:
            return cls.from_arrays(time, channels, probes=probes, bearings=bearings,
                                   housing_probes=housing_probes,
                                   clearance_inner=clearance_inner,
                                   clearance_outer=clearance_outer, attrs=attrs,
                                   final_state=None if checkpoint is None
                                   else checkpoint.get("state"))
        except ValueError as error:  # shapes that do not match the labels
            raise ResultFileError(f"{path}: inconsistent result file ({error})") from None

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
