"""Result files under faults, with real processes: kill -9 inside and between segment
writes, a full disk (a file-size limit), two writers. No run-up solves: the writer
appends deterministic segments (tests/_result_writer_child.py), so every case is cheap.
"""

import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from rotorjax.dynamics.recorder import CHANNEL_DIMS, RunMeta
from rotorjax.io.lock import LockedError, OutputLock
from rotorjax.io.results import (
    HDF5Recorder,
    ResultFileError,
    ResultWriter,
    RunUpResult,
    read_checkpoint,
)

sys.path.insert(0, str(Path(__file__).parent))
from _result_writer_child import new_writer, segment  # noqa: E402

CHILD = Path(__file__).parent / "_result_writer_child.py"
N_SEGMENTS = 6


def _child(*args, **kwargs):
    return subprocess.Popen([sys.executable, str(CHILD), *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _uninterrupted(path, n=N_SEGMENTS):
    writer = new_writer(path)
    for k in range(n):
        writer.append(*segment(k))
    return RunUpResult.load(path)


def _continue(path, n=N_SEGMENTS):
    """Resume as run_up does: from the committed checkpoint, the segments after it."""
    done = int(read_checkpoint(path)["segment"]) + 1 if read_checkpoint(path) else 0
    writer = ResultWriter.reopen(path)
    for k in range(done, n):
        writer.append(*segment(k))
    return done


def _assert_same(a, b):
    np.testing.assert_array_equal(a["time"].values, b["time"].values)
    for name in CHANNEL_DIMS:
        np.testing.assert_array_equal(a[name].values, b[name].values)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return _uninterrupted(tmp_path_factory.mktemp("ref") / "full.h5")


def test_kill_inside_a_segment_write_leaves_the_committed_segments(tmp_path, reference):
    path = tmp_path / "torn.h5"
    child = _child(path, "kill-in-write", 3)
    child.wait(timeout=120)
    assert child.returncode == -9, child.stderr.read()
    with h5py.File(path) as f:  # segment 3's samples are in the file, uncommitted
        assert f["samples/time"].shape[0] == 4 * 50
    torn = RunUpResult.load(path)
    assert torn.data.sizes["time"] == 3 * 50 and int(read_checkpoint(path)["segment"]) == 2
    assert np.all(np.diff(torn["time"].values) > 0)
    assert _continue(path) == 3
    _assert_same(RunUpResult.load(path), reference)


@pytest.mark.parametrize("delay", [0.05, 0.4])
def test_kill_at_a_random_point_then_continue_equals_an_uninterrupted_write(tmp_path, delay):
    path = tmp_path / "killed.h5"
    child = _child(path, "forever")
    assert child.stdout.readline().strip() == "ready"
    time.sleep(delay + np.random.default_rng().uniform(0.0, 0.1))
    child.kill()
    child.wait(timeout=60)
    done = _continue(path, n=0)  # the committed part loads and reopens
    n = max(done + 2, 3)
    _continue(path, n=n)
    _assert_same(RunUpResult.load(path), _uninterrupted(tmp_path / "full.h5", n))


def test_full_disk_stops_at_the_first_failed_write_and_keeps_every_earlier_segment(tmp_path):
    path = tmp_path / "full_disk.h5"
    child = _child(path, "file-size", 1_500_000)
    out, err = child.communicate(timeout=120)
    assert child.returncode == 1, err
    assert "ResultWriteError" in out and "No space left on device" in out
    assert "segments committed before it are kept" in out
    committed = RunUpResult.load(path)
    done = int(read_checkpoint(path)["segment"]) + 1
    assert done >= 2 and committed.data.sizes["time"] == done * 50
    _assert_same(committed, _uninterrupted(tmp_path / "ref.h5", done))
    _continue(path, n=done + 1)  # with space again, the run goes on
    _assert_same(RunUpResult.load(path), _uninterrupted(tmp_path / "ref2.h5", done + 1))


def test_a_second_writer_is_refused_naming_the_process_holding_the_file(tmp_path):
    path = tmp_path / "run.h5"
    meta = RunMeta(attrs={"model": {}}, probes=("nose",), bearings=("a", "b"),
                   clearance_inner=(1e-5, 1e-5), clearance_outer=(3e-5, 3e-5))
    first = HDF5Recorder(path)
    first.start(meta)
    holder = subprocess.run(
        [sys.executable, "-c", "import sys; from rotorjax.io.lock import OutputLock\n"
         f"OutputLock({str(path) + '.lock'!r}, 'run.h5').acquire()"],
        capture_output=True, text=True, timeout=120)
    assert holder.returncode != 0
    import os

    assert f"process {os.getpid()}" in holder.stderr and "in use by another run" in holder.stderr
    with pytest.raises(LockedError, match=f"process {os.getpid()}"):
        HDF5Recorder(path, resume=True).start(meta)
    first.close()
    with OutputLock(str(path) + ".lock"):  # released: free again
        pass


def test_a_program_holding_the_file_open_delays_a_write_but_does_not_fail_it(tmp_path):
    # Another program reading the file with HDF5's default file lock (h5py, HDFView):
    # the writer waits for the lock instead of failing the run; rotorjax's own readers
    # take no lock, so reading while a run writes never blocks it.
    path = tmp_path / "run.h5"
    writer = new_writer(path)
    writer.append(*segment(0))
    reader = subprocess.Popen(
        [sys.executable, "-c", "import sys, time, h5py; f = h5py.File(sys.argv[1], 'r'); "
         "print('open', flush=True); time.sleep(1.0)", str(path)],
        stdout=subprocess.PIPE, text=True)
    assert reader.stdout.readline().strip() == "open"
    assert RunUpResult.load(path).data.sizes["time"] > 0  # no lock taken, none blocks
    start = time.monotonic()
    writer.append(*segment(1))
    assert time.monotonic() - start > 0.3  # it waited for the lock
    reader.wait(timeout=30)
    _assert_same(RunUpResult.load(path), _uninterrupted(tmp_path / "ref.h5", 2))


@pytest.mark.parametrize("content", [b"", b"garbage" * 100, b"\x89HDF\r\n\x1a\n" + b"\0" * 50])
def test_garbage_and_truncated_files_are_one_clear_error(tmp_path, content):
    path = tmp_path / "bad.h5"
    path.write_bytes(content)
    with pytest.raises(ResultFileError, match="not a readable run-up result"):
        RunUpResult.load(path)


def test_a_file_cut_short_on_disk_is_reported_not_loaded(tmp_path):
    path = tmp_path / "cut.h5"
    _uninterrupted(path, 2)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(ResultFileError):
        RunUpResult.load(path)


def test_rows_missing_below_the_commit_marker_are_reported(tmp_path):
    path = tmp_path / "short.h5"
    _uninterrupted(path, 2)
    with h5py.File(path, "a") as f:
        f["samples/journal_disp"].resize((30, 2, 2))
    with pytest.raises(ResultFileError, match="truncated: journal_disp has 30 rows, 100 are"):
        RunUpResult.load(path)


def test_a_write_error_inside_the_append_raises_and_keeps_the_committed_file(tmp_path, reference):
    from rotorjax.io.results import ResultWriteError

    class FailingCommit(ResultWriter):
        def _commit(self, n_samples, number):
            raise OSError(28, "No space left on device")

    path = tmp_path / "failed.h5"
    _uninterrupted(path, 2)
    with pytest.raises(ResultWriteError, match="cannot write segment 2 .* No space left"):
        FailingCommit.reopen(path).append(*segment(2))
    assert RunUpResult.load(path).data.sizes["time"] == 2 * 50
    assert _continue(path) == 2
    _assert_same(RunUpResult.load(path), reference)
