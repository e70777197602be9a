"""How rotorjax runs XLA on the CPU: one thread per device, and a compilation cache.

A run-up step is a few hundred very small operations. XLA's CPU runtime would hand them
to a thread pool, and for operations this small the hand-over costs more than the work
(measured: 87-118 us per Rodas5P step with the pool, 72 us without, same steps).
Parallel work belongs one level up: a batch of run-ups sharded over host devices
(``XLA_FLAGS=--xla_force_host_platform_device_count=N``), one thread each. So, before
JAX starts its CPU backend, rotorjax adds the single-thread flags to ``XLA_FLAGS``
unless the user set them or set ``ROTORJAX_XLA_THREADS=pool``.

The compilation cache (JAX's persistent cache) keeps compiled solves between
processes, so a second CLI run of the same model structure does not compile again;
the CLI turns it on (``--no-compile-cache`` turns it off) in ``ROTORJAX_CACHE_DIR``, by
default ``$XDG_CACHE_HOME/rotorjax/jax`` (``~/.cache/rotorjax/jax``).
"""

import os
from pathlib import Path

SINGLE_THREAD_FLAGS = ("--xla_cpu_multi_thread_eigen=false", "intra_op_parallelism_threads=1")


def configure_xla_threads(environ=os.environ) -> None:
    """Add the single-thread flags to ``XLA_FLAGS`` (module docstring); idempotent."""
    if environ.get("ROTORJAX_XLA_THREADS", "single") == "pool":
        return
    flags = environ.get("XLA_FLAGS", "")
    missing = [f for f in SINGLE_THREAD_FLAGS if f.split("=")[0] not in flags]
    if missing:
        environ["XLA_FLAGS"] = " ".join([flags, *missing]).strip()


def cache_dir(environ=os.environ) -> Path:
    """Where the CLI keeps compiled programs (module docstring)."""
    if environ.get("ROTORJAX_CACHE_DIR"):
        return Path(environ["ROTORJAX_CACHE_DIR"])
    base = Path(environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "rotorjax" / "jax"


def enable_compilation_cache(path: Path | None = None) -> Path:
    """Turn on JAX's persistent compilation cache in ``path`` (default :func:`cache_dir`)."""
    import jax

    path = cache_dir() if path is None else Path(path)
    path.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 1.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return path
