"""Where a run-up puts its samples: the recorder interface and an in-memory recorder.

The run-up driver (:func:`rotorjax.dynamics.runup.simulate`) knows nothing about files:
it calls a recorder once at the start (``start(meta)``), once per finished segment
(``append(time, channels, checkpoint)``) and once at the end (``finish(status, info)``).
A recorder that continues an earlier run returns that run's last committed state from
``start``; the driver then goes on from there. :class:`MemoryRecorder` keeps everything
in memory; the HDF5 file recorder lives in :mod:`rotorjax.io.results`.

Statuses: ``"running"`` (in progress, or killed), ``"interrupted"`` (Ctrl-C),
``"ok"`` (complete) and the early stops in :data:`STOPPED` (contact, max steps, step
size collapse, non-finite state, solver failure). A stopped run stays stopped: only a
running or interrupted one is continued.
"""

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np


class Channel(NamedTuple):
    """One sampled channel: its dimensions after ``time``, SI unit ("1": a ratio) and
    long name."""

    dims: tuple[str, ...]
    units: str
    long_name: str


# The sampled channels of a run-up, in one place (docs/results.md): the recorder's
# layout, the result file's datasets, the waterfall's units and the export's attributes
# all come from this table.
CHANNELS = {
    "speed_hz": Channel((), "Hz", "rotor speed"),
    "rotation_angle": Channel((), "rad", "rotor rotation angle"),
    "probe_disp": Channel(("probe", "axis"), "m", "rotor probe displacement"),
    "journal_disp": Channel(("bearing", "axis"), "m", "journal centre displacement"),
    "ring_disp": Channel(("bearing", "axis"), "m", "floating ring centre displacement"),
    "shell_disp": Channel(("bearing", "axis"), "m",
                          "bearing shell displacement (zero for rigid shells)"),
    "ring_speed_hz": Channel(("bearing",), "Hz", "floating ring spin speed"),
    "eccentricity_inner": Channel(("bearing",), "1",
                                  "inner film eccentricity |journal - ring| / C_i"),
    "eccentricity_outer": Channel(("bearing",), "1",
                                  "outer film eccentricity |ring - shell| / C_o"),
    "shell_force": Channel(("bearing", "axis"), "N", "outer film force on the bearing shell"),
    "housing_probe_disp": Channel(("housing_probe", "direction"), "m",
                                  "housing measurement point displacement (coupled run)"),
}
CHANNEL_DIMS = {name: channel.dims for name, channel in CHANNELS.items()}
"""Each channel's dimensions after ``time``."""
DIRECTIONS = ("x", "y", "z")

STOPPED = ("contact", "max_steps", "step_size_collapse", "non_finite", "solver_failure")
CONTINUABLE = ("running", "interrupted")


class RecorderError(RuntimeError):
    """A recorder could not store a segment (e.g. disk full); what it stored before stays."""


@dataclass(frozen=True)
class Checkpoint:
    """The solver state after a committed segment (``segment`` -1: the initial state)."""

    segment: int
    state: np.ndarray
    num_steps: int = 0
    num_rejected: int = 0

    def as_arrays(self) -> dict:
        return {"segment": np.asarray(self.segment), "state": np.asarray(self.state),
                "num_steps": np.asarray(self.num_steps),
                "num_rejected": np.asarray(self.num_rejected)}

    @classmethod
    def from_arrays(cls, arrays) -> "Checkpoint":
        return cls(segment=int(arrays["segment"]), state=np.asarray(arrays["state"]),
                   num_steps=int(arrays.get("num_steps", 0)),
                   num_rejected=int(arrays.get("num_rejected", 0)))


@dataclass(frozen=True)
class RunMeta:
    """What a run is: its description (compared on resume) and its channel labels."""

    attrs: dict
    """JSON-able: model, profile, solver, coupling, t_end (a resume must match them)."""
    probes: tuple = ()
    bearings: tuple = ()
    housing_probes: tuple = ()
    clearance_inner: tuple = ()
    clearance_outer: tuple = ()


@dataclass(frozen=True)
class StoredRun:
    """What a recorder already holds of a run when it starts (for resume)."""

    attrs: dict
    status: str
    message: str
    checkpoint: Checkpoint | None


@runtime_checkable
class Recorder(Protocol):
    def start(self, meta: RunMeta) -> StoredRun | None:
        """Begin (``None``) or continue (the stored run) the run described by ``meta``."""

    def append(self, time: np.ndarray, channels: dict, checkpoint: Checkpoint) -> None:
        """Store one finished segment; on return it is committed. Raises RecorderError."""

    def finish(self, status: str, info: dict) -> None:
        """Record the final status and the run information (message, steps, wall time)."""


def check_segment(time, channels) -> None:
    """Every channel present, all with as many rows as ``time`` (before anything is stored)."""
    missing = [name for name in CHANNEL_DIMS if name not in channels]
    if missing:
        raise KeyError(f"segment lacks channels {missing}")
    lengths = {len(np.asarray(channels[name])) for name in CHANNEL_DIMS}
    if lengths != {len(time)}:
        raise ValueError(f"channel lengths {sorted(lengths)} differ from {len(time)} times")


@dataclass
class MemoryRecorder:
    """Keeps a run in memory; reusable: a second ``start`` with the same run continues it."""

    meta: RunMeta | None = None
    status: str = "running"
    info: dict = field(default_factory=dict)
    checkpoint: Checkpoint | None = None
    _times: list = field(default_factory=list)
    _segments: list = field(default_factory=list)

    def start(self, meta):
        if self.meta is None or self.checkpoint is None:
            self.meta, self.status = meta, "running"
            self._times, self._segments, self.checkpoint = [], [], None
            return None
        return StoredRun(self.meta.attrs, self.status, self.info.get("message", ""),
                         self.checkpoint)

    def append(self, time, channels, checkpoint):
        check_segment(time, channels)
        self.status = "running"  # a continued run is in progress again
        self._times.append(np.asarray(time, dtype=float))
        self._segments.append({n: np.asarray(channels[n], dtype=float) for n in CHANNEL_DIMS})
        self.checkpoint = checkpoint

    def finish(self, status, info):
        self.status, self.info = status, dict(info)

    @property
    def time(self) -> np.ndarray:
        return np.concatenate(self._times) if self._times else np.zeros(0)

    @property
    def channels(self) -> dict:
        """Every channel over all segments (time first)."""
        return {n: np.concatenate([s[n] for s in self._segments]) for n in CHANNEL_DIMS} \
            if self._segments else {}
