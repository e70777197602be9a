"""How rotorjax runs XLA on the CPU: one thread per device, loops as kernels, and a
compilation cache.

A run-up step is a few hundred very small operations. XLA's CPU runtime would hand them
to a thread pool, and for operations this small the hand-over costs more than the work
(measured: 87-118 us per Rodas5P step with the pool, 72 us without, same steps).
Parallel work belongs one level up: a batch of run-ups sharded over host devices
(``XLA_FLAGS=--xla_force_host_platform_device_count=N``), one thread each. So, before
JAX starts its CPU backend, rotorjax adds the single-thread flags to ``XLA_FLAGS``
unless the user set them or set ``ROTORJAX_XLA_THREADS=pool``.

Those flags do not size the CPU client's own thread pool: XLA sizes it from the cores
the process may use when the client starts (its ``tf_XLAEigen`` threads), and hands the
iterations of a compiled loop between those threads. On a 2-core machine a run-up then
stepped at 57 us per step with the process pinned to one core after the start and 44 us
unpinned, against 33 us with a client started on one core (passenger-car preset,
AMD EPYC, segments 0.4-1.2 s). :func:`start_backends` therefore starts JAX's backends
with the process on one core per host device (one by default), then gives the process
back all its cores: the pool has one thread per device, and the compiler, whose threads
are not the pool's, keeps every core (the first segment's solve compiled in 4.8 s
against 5.2 s before; a process kept on one core throughout compiled it in 7.2-8.0 s).

:func:`one_core` keeps the process on one core of those it may use; the CLI does that
for a run-up after its first segment (``--no-pin`` leaves the scheduler free): on a
client started with a pool of several threads, every loop hand-over may cross cores.

XLA:CPU also runs a compiled loop as one runtime call (a thunk) per operation per
iteration unless told to compile small loops as one kernel: :func:`configure_xla_loops`
tells it so (a rigid run-up step 33.5 -> 17 us, the coupled one 75 -> 57 us, same steps;
docs/numerics.md, "Each loop one kernel").

The compilation cache (JAX's persistent cache) keeps compiled solves between
processes, so a second CLI run of the same model structure does not compile again;
it keeps every compiled program, however quick its compile: a run-up also compiles
some hundred small programs (the model build, the analysis), each under a second, and
skipping them made a repeated run of a small model compile for 6 of its 16 s
(measured: 16 s with a 1 s threshold, 10 s keeping all);
the CLI turns it on (``--no-compile-cache`` turns it off) in ``ROTORJAX_CACHE_DIR``, by
default ``$XDG_CACHE_HOME/rotorjax/jax`` (``~/.cache/rotorjax/jax``).
"""

import contextlib
import os
import re
from importlib import metadata
from pathlib import Path

SINGLE_THREAD_FLAGS = ("--xla_cpu_multi_thread_eigen=false", "intra_op_parallelism_threads=1")

LOOP_KERNEL_OPTION = "xla_cpu_small_while_loop_byte_threshold"
"""XLA:CPU backend option (jaxlib >= 0.7): a ``while`` loop that accesses fewer bytes
than this, and holds no custom call, scatter, sort or library (Eigen) dot, is compiled
into one kernel instead of one runtime call (a thunk) per operation per iteration."""
LOOP_KERNEL_BYTES = 1_000_000_000
"""Large enough for every loop of a run-up, a sweep batch or its gradient."""
YNN_FUSION_FLAG = "--xla_cpu_experimental_ynn_fusion_type"
"""jaxlib >= 0.9 hands dots to YNNPACK as custom fusions, which keep a loop out of one
kernel; an empty list of fusion types turns them off."""


def configure_xla_threads(environ=os.environ) -> None:
    """Add the single-thread flags to ``XLA_FLAGS`` (module docstring); idempotent.

    ``intra_op_parallelism_threads=1`` has no ``--``, and XLA stops reading
    ``XLA_FLAGS`` at it: it is always moved to the end, so that flags added after it
    (``--xla_force_host_platform_device_count=2`` in a child process) still count.
    """
    if environ.get("ROTORJAX_XLA_THREADS", "single") == "pool":
        return
    flags = environ.get("XLA_FLAGS", "").split()
    bare = [f for f in SINGLE_THREAD_FLAGS if not f.startswith("--")]
    missing = [f for f in SINGLE_THREAD_FLAGS
               if f.startswith("--") and not any(g.split("=")[0] == f.split("=")[0]
                                                 for g in flags)]
    kept = [f for f in flags if f.split("=")[0] not in {b.split("=")[0] for b in bare}]
    environ["XLA_FLAGS"] = " ".join([*kept, *missing, *bare])


def configure_xla_loops(environ=os.environ, jaxlib_version: str | None = None) -> bool:
    """Have XLA:CPU compile each small loop, such as a solve's step loop, as one kernel
    (:data:`LOOP_KERNEL_OPTION`, :data:`YNN_FUSION_FLAG`; docs/numerics.md, "How XLA runs
    on the CPU"); idempotent. Returns whether the loops are compiled so.

    A user's own setting of either flag is kept. ``ROTORJAX_XLA_LOOPS=thunks`` leaves
    XLA's default (one thunk per operation), as does a jaxlib older than 0.7, which
    has no such option (an unknown flag would abort the process).
    """
    if environ.get("ROTORJAX_XLA_LOOPS", "kernel") == "thunks":
        return False
    version = _version_tuple(jaxlib_version or metadata.version("jaxlib"))
    if version < (0, 7):
        return False
    flags = environ.get("XLA_FLAGS", "").split()
    extra = [k for k, f in enumerate(flags) if f.startswith("--xla_backend_extra_options=")]
    if not extra:
        flags.insert(0, f"--xla_backend_extra_options={LOOP_KERNEL_OPTION}={LOOP_KERNEL_BYTES}")
    elif LOOP_KERNEL_OPTION not in flags[extra[-1]]:
        flags[extra[-1]] += f",{LOOP_KERNEL_OPTION}={LOOP_KERNEL_BYTES}"
    if version >= (0, 9) and not any(f.split("=")[0] == YNN_FUSION_FLAG for f in flags):
        flags.insert(1, f"{YNN_FUSION_FLAG}=")
    environ["XLA_FLAGS"] = " ".join(flags)
    return loops_compiled(environ)


def loops_compiled(environ=os.environ) -> bool:
    """Whether ``XLA_FLAGS`` asks for small loops as kernels (:func:`configure_xla_loops`;
    a threshold of 0 turns it off)."""
    found = re.findall(rf"{LOOP_KERNEL_OPTION}=(\d+)", environ.get("XLA_FLAGS", ""))
    return bool(found) and int(found[-1]) > 0


def warn_if_started_too_early(flags_before: str, started_before: bool,
                              environ=os.environ) -> bool:
    """Warn (``RuntimeWarning``) where JAX's backends had started before ``import rotorjax``
    (``started_before``), so that the loop flags it added to ``XLA_FLAGS`` (which held
    ``flags_before``) came too late: every run-up step then costs about twice as much.
    Returns whether it warned."""
    import warnings

    if not started_before or not loops_compiled(environ) or \
            loops_compiled({"XLA_FLAGS": flags_before}):
        return False
    warnings.warn(
        "JAX's backends started before rotorjax was imported, so XLA compiles the solver's "
        "step loop without rotorjax's settings and run-ups step about 2x slower: import "
        "rotorjax before running any JAX computation, or set XLA_FLAGS yourself "
        "(docs/numerics.md, 'Each loop one kernel').", RuntimeWarning, stacklevel=3)
    return True


def _version_tuple(version: str) -> tuple[int, ...]:
    return tuple(int(part) for part in re.findall(r"\d+", version)[:3])


def host_device_count(environ=os.environ, configured: int = -1) -> int:
    """The number of CPU devices JAX will start: ``--xla_force_host_platform_device_count``
    of ``XLA_FLAGS`` (the last one given), else ``configured`` (JAX's
    ``jax_num_cpu_devices``, which also reads ``JAX_NUM_CPU_DEVICES``) where positive,
    else 1."""
    counts = re.findall(r"--xla_force_host_platform_device_count=(\d+)",
                        environ.get("XLA_FLAGS", ""))
    if counts:
        return max(1, int(counts[-1]))
    return max(1, int(configured))


def start_backends(environ=os.environ) -> bool:
    """Start JAX's backends now, on one core per host device (module docstring), unless
    they have started already or ``ROTORJAX_XLA_THREADS=pool``; returns whether it did.

    The process is kept on ``host_device_count`` of its cores (chosen by the process id,
    as :func:`one_core` does, so that concurrent processes spread) only while the
    backends start; every thread is given back all its cores afterwards. Where affinity
    cannot be set, the backends start as they would have.
    """
    import jax
    from jax._src import xla_bridge

    if environ.get("ROTORJAX_XLA_THREADS", "single") == "pool" or \
            xla_bridge.backends_are_initialized():
        return False
    if not hasattr(os, "sched_setaffinity"):
        jax.devices()
        return True
    allowed = sorted(os.sched_getaffinity(0))
    n = min(host_device_count(environ, jax.config.jax_num_cpu_devices), len(allowed))
    first = os.getpid() % len(allowed)
    cores = {allowed[(first + k) % len(allowed)] for k in range(n)}
    _set_affinity(cores)
    try:
        jax.devices()
    finally:
        _set_affinity(set(allowed))
    return True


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
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)  # docstring
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return path


@contextlib.contextmanager
def one_core(core: int | None = None):
    """Keep this process (all its threads) on one CPU core inside the ``with`` block, then
    restore its affinity. ``core`` defaults to one of the allowed cores chosen by the
    process id, so that concurrent runs tend to land on different cores. Does nothing
    where affinity cannot be set."""
    if not hasattr(os, "sched_setaffinity"):
        yield None
        return
    allowed = sorted(os.sched_getaffinity(0))
    if core is None:
        core = allowed[os.getpid() % len(allowed)]
    elif core not in allowed:
        raise ValueError(f"core {core} is not one of this process's cores {allowed}")
    _set_affinity({core})
    try:
        yield core
    finally:
        _set_affinity(set(allowed))


def _set_affinity(cores):
    """Affinity of every thread of this process (``sched_setaffinity(0, ...)`` moves only
    the calling thread; XLA's threads exist already). Threads started later inherit it
    from the thread that starts them."""
    tasks = Path("/proc/self/task")
    threads = [int(t.name) for t in tasks.iterdir()] if tasks.is_dir() else [0]
    for thread in threads:
        try:
            os.sched_setaffinity(thread, cores)
        except OSError:  # a thread that ended meanwhile
            pass
