"""Shared by all tests: one JAX compilation cache for the whole run.

The two pytest-xdist workers compile many of the same programs (the small run-up model
of test_runup is used across modules); a persistent cache shared by the workers of one
run turns the second compile into a read. Outside xdist it is per process.

The command-line tests run ``rotorjax`` in this process (CliRunner) or as child
processes, and the command turns on its own cache in ``ROTORJAX_CACHE_DIR``: set to
this run's cache, so that a command neither moves a worker's cache to the user's
``~/.cache/rotorjax/jax`` (had a command compiled first, that worker would no longer
share the other's programs) nor compiles again what the run has compiled already.
"""

import os
import tempfile
from pathlib import Path

from rotorjax._runtime import enable_compilation_cache

_RUN = os.environ.get("PYTEST_XDIST_TESTRUNUID", f"pid{os.getpid()}")
CACHE = Path(tempfile.gettempdir()) / f"rotorjax-test-jax-cache-{_RUN}"
os.environ["ROTORJAX_CACHE_DIR"] = str(CACHE)
enable_compilation_cache(CACHE)


# Modules that take the longest (measured one by one, single process, 2026-12: 30-85 s
# each; most modules take a few seconds). pytest-xdist's --dist loadfile hands a worker
# the next module when it finishes one, in the order set here (pyproject:
# --no-loadscope-reorder; xdist's own order, by number of tests, put these few-test
# modules last, where one worker then ran a long module alone while the other had
# nothing left). Longest first, the short modules then fill both workers up to the
# end. Only the order: a module missing from the list runs with the rest.
LONGEST_FIRST = (
    "test_window_gradients.py",
    "test_sweep_cli.py",
    "test_whirl_calibration.py",
    "test_runup.py",
    "test_sweep.py",
    "test_cli.py",
    "test_housing_sweep.py",
    "test_real_signals.py",
    "test_orbit_stability.py",
    "test_coupled_housing_sweep.py",
    "test_stability_map.py",
)


def pytest_collection_modifyitems(items):
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable
