"""The CLI run-up as a real process, signalled while it solves.

Ctrl-C (SIGINT) and `kill -9` arrive at a random moment after a committed segment, not
at a segment boundary injected by a monkeypatch: the interrupted run says where it
stopped and how to continue (exit 130, status ``interrupted``); its `--resume`, killed
while it solves, leaves every committed segment; and `--resume` of that gives arrays
identical to an uninterrupted run of the same command.
"""

import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from rotorjax.dynamics.recorder import CHANNEL_DIMS
from rotorjax.io.results import ResultFileError, RunUpResult, read_checkpoint

pytestmark = pytest.mark.slow

# A 0.2 kg rotor on two floating ring bearings, 8 elements, 4 modes: cheap to compile.
SMALL_MODEL = """
[rotor]
nodes = [0.0, 0.015, 0.0325, 0.05, 0.065, 0.08, 0.095, 0.11, 0.13]
outer_diameters = [0.008, 0.008, 0.008, 0.008, 0.008, 0.008, 0.008, 0.008]
material = { E = 211e9, G = 81.2e9, rho = 7810.0 }
disks = [
  { node = 1, mass = 0.035, Ip = 5.7e-06, Id = 3.5e-06 },
  { node = 7, mass = 0.095, Ip = 1.2e-05, Id = 7.0e-06 },
]
unbalances = [{ node = 1, mass_radius = 1e-07 }, { node = 7, mass_radius = 1e-07 }]

[[bearings]]
name = "compressor"
node = 3
ring_mass = 0.0025
ring_inertia = 5.7e-08
inner = { radius = 0.0035, length = 0.0045, clearance = 1.2e-05, viscosity = 0.006 }
outer = { radius = 0.00575, length = 0.0055, clearance = 2.9e-05, viscosity = 0.01 }

[[bearings]]
name = "turbine"
node = 5
ring_mass = 0.0025
ring_inertia = 5.7e-08
inner = { radius = 0.0035, length = 0.0045, clearance = 1.2e-05, viscosity = 0.006 }
outer = { radius = 0.00575, length = 0.0055, clearance = 2.9e-05, viscosity = 0.01 }

[probes]
compressor_nose = 0

[model]
n_modes = 4
"""
T_END = "3.2"  # 32 segments of 0.1 s (about 0.2 s each): solving outlasts the random wait
# (0-0.5 s) after a commit, also when the file is busy and a commit is seen late


_RUN = os.environ.get("PYTEST_XDIST_TESTRUNUID", f"pid{os.getpid()}")
CACHE = Path(tempfile.gettempdir()) / f"rotorjax-test-jax-cache-{_RUN}"


# `python -m rotorjax` with Ctrl-C handled as in a terminal, also where this test runs in
# the background (a non-interactive shell starts background jobs with SIGINT ignored,
# and a Python started so keeps ignoring it).
_AS_IN_A_TERMINAL = (
    "import runpy, signal, sys; signal.signal(signal.SIGINT, signal.default_int_handler); "
    "sys.argv = ['rotorjax', *sys.argv[1:]]; runpy.run_module('rotorjax', run_name='__main__')")


def _env():
    # The children share this test run's compilation cache (conftest): one compile.
    return dict(os.environ, ROTORJAX_CACHE_DIR=str(CACHE))


def _run_up(config, out, *extra):
    return subprocess.Popen(
        [sys.executable, "-c", _AS_IN_A_TERMINAL, "run-up", "--config", str(config), "--out",
         str(out), "--t-end", T_END, "--no-progress", "--no-pin", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env())


def _committed_segments(path):
    try:
        checkpoint = read_checkpoint(path)
    except (ResultFileError, OSError):
        return -1
    return -1 if checkpoint is None else int(checkpoint["segment"])


def _signal_while_solving(config, out, signum, seed, resume=False, after=-1):
    """Start a run-up (``resume``: its ``--resume``), wait until it has committed a
    segment beyond ``after``, then a random 0-0.5 s more, and send ``signum``; returns
    the finished process's (code, stderr, segments done)."""
    child = _run_up(config, out, *(["--resume"] if resume else []))
    path = out / "runup.h5"
    deadline = time.monotonic() + 240.0
    while _committed_segments(path) <= after:
        assert child.poll() is None, child.communicate()
        assert time.monotonic() < deadline, "no segment committed in 240 s"
        time.sleep(0.05)
    time.sleep(random.Random(seed).uniform(0.0, 0.5))
    done = _committed_segments(path)
    assert child.poll() is None, "the run finished before the signal: lengthen T_END"
    child.send_signal(signum)
    _, stderr = child.communicate(timeout=120)
    return child.returncode, stderr, done


def _assert_same(a, b):
    assert a.status == b.status == "ok"
    np.testing.assert_array_equal(a["time"].values, b["time"].values)
    for name in CHANNEL_DIMS:
        np.testing.assert_array_equal(a[name].values, b[name].values)
    np.testing.assert_array_equal(a["final_state"].values, b["final_state"].values)


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    path = tmp_path_factory.mktemp("model") / "small.toml"
    path.write_text(SMALL_MODEL)
    return path


@pytest.fixture(scope="module")
def uninterrupted(config, tmp_path_factory):
    """The reference: the same command, uninterrupted, run in this process (CliRunner;
    only the signalled runs and their resumes need processes of their own): the same
    compiled segment solve, which the children then load from the run's cache."""
    from typer.testing import CliRunner

    from rotorjax.cli import app

    out = tmp_path_factory.mktemp("full")
    result = CliRunner().invoke(app, ["run-up", "--config", str(config), "--out", str(out),
                                      "--t-end", T_END, "--no-progress", "--no-pin"])
    assert result.exit_code == 0, result.output
    # The compiled segment solve is in the persistent cache: later runs load it.
    assert any(CACHE.glob("jit__solve_window-*"))
    return RunUpResult.load(out / "runup.h5")


def _resume(config, out):
    child = _run_up(config, out, "--resume")
    stdout, stderr = child.communicate(timeout=300)
    assert child.returncode == 0, stderr
    return RunUpResult.load(out / "runup.h5")


def test_ctrl_c_then_kill_9_while_solving_and_resume_equals_uninterrupted(
        config, uninterrupted, tmp_path):
    """One run signalled twice: Ctrl-C while it solves, then `kill -9` while its resume
    solves, then a second resume (three processes, not four: a signalled run and a
    resume per signal, the kill's run being the first resume)."""
    path = tmp_path / "runup.h5"
    code, stderr, done = _signal_while_solving(config, tmp_path, signal.SIGINT, seed=1)
    assert code == 130, stderr
    assert "interrupted at t = " in stderr and "continue with: " in stderr
    assert "--resume" in stderr and "Traceback" not in stderr
    partial = RunUpResult.load(path)
    assert partial.status == "interrupted"
    interrupted_rows = partial.data.sizes["time"]
    assert interrupted_rows < uninterrupted.data.sizes["time"]
    assert _committed_segments(path) >= done
    np.testing.assert_array_equal(partial["time"].values,
                                  uninterrupted["time"].values[:interrupted_rows])

    # kill -9 of the resume, after it has committed a segment of its own
    code, _, done = _signal_while_solving(config, tmp_path, signal.SIGKILL, seed=2,
                                          resume=True, after=_committed_segments(path))
    assert code == -signal.SIGKILL
    killed = RunUpResult.load(path)  # readable, its committed rows only
    assert killed.status == "running"
    n = killed.data.sizes["time"]
    assert interrupted_rows < n < uninterrupted.data.sizes["time"]
    np.testing.assert_array_equal(killed["time"].values, uninterrupted["time"].values[:n])
    for name in CHANNEL_DIMS:  # the rows before and after the first resume, as uninterrupted
        np.testing.assert_array_equal(killed[name].values, uninterrupted[name].values[:n])
    assert _committed_segments(path) >= done
    _assert_same(_resume(config, tmp_path), uninterrupted)
