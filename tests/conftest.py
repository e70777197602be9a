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
