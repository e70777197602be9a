"""How rotorjax sets up XLA on the CPU (rotorjax._runtime)."""

import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from rotorjax import _runtime


def test_single_thread_flags_are_added_once_and_respect_the_user():
    env = {}
    _runtime.configure_xla_threads(env)
    assert env["XLA_FLAGS"] == " ".join(_runtime.SINGLE_THREAD_FLAGS)
    _runtime.configure_xla_threads(env)
    assert env["XLA_FLAGS"] == " ".join(_runtime.SINGLE_THREAD_FLAGS)
    user = {"XLA_FLAGS": "--xla_cpu_multi_thread_eigen=true --xla_force_host_platform_device_count=2"}
    _runtime.configure_xla_threads(user)
    assert "--xla_cpu_multi_thread_eigen=true" in user["XLA_FLAGS"]
    assert "--xla_cpu_multi_thread_eigen=false" not in user["XLA_FLAGS"]
    assert "intra_op_parallelism_threads=1" in user["XLA_FLAGS"]
    # a flag added after the bare token (XLA stops reading there) is moved before it
    later = {"XLA_FLAGS": " ".join(_runtime.SINGLE_THREAD_FLAGS)
             + " --xla_force_host_platform_device_count=2"}
    _runtime.configure_xla_threads(later)
    assert later["XLA_FLAGS"].split()[-1] == "intra_op_parallelism_threads=1"
    assert later["XLA_FLAGS"].count("intra_op_parallelism_threads") == 1
    assert "--xla_force_host_platform_device_count=2" in later["XLA_FLAGS"]
    pool = {"ROTORJAX_XLA_THREADS": "pool"}
    _runtime.configure_xla_threads(pool)
    assert "XLA_FLAGS" not in pool


def test_loop_kernel_flags_are_added_once_and_respect_the_user():
    env = {}
    assert _runtime.configure_xla_loops(env, "0.10.2")
    flags = env["XLA_FLAGS"].split()
    assert flags == [f"--xla_backend_extra_options={_runtime.LOOP_KERNEL_OPTION}="
                     f"{_runtime.LOOP_KERNEL_BYTES}", f"{_runtime.YNN_FUSION_FLAG}="]
    assert _runtime.configure_xla_loops(env, "0.10.2")
    assert env["XLA_FLAGS"].split() == flags
    # jaxlib 0.7-0.8 have the option but no YNNPACK fusions (nor their flag)
    older = {}
    assert _runtime.configure_xla_loops(older, "0.8.1")
    assert _runtime.YNN_FUSION_FLAG not in older["XLA_FLAGS"]
    # before 0.7 XLA would abort on the unknown option: nothing is added
    oldest = {}
    assert not _runtime.configure_xla_loops(oldest, "0.6.2")
    assert "XLA_FLAGS" not in oldest
    # other backend options of the user's are kept and ours joins them; their own
    # threshold (0 turns the kernels off) and YNN setting win
    user = {"XLA_FLAGS": "--xla_backend_extra_options=foo=1"}
    _runtime.configure_xla_loops(user, "0.10.2")
    assert (f"--xla_backend_extra_options=foo=1,{_runtime.LOOP_KERNEL_OPTION}="
            f"{_runtime.LOOP_KERNEL_BYTES}") in user["XLA_FLAGS"].split()
    off = {"XLA_FLAGS": f"--xla_backend_extra_options={_runtime.LOOP_KERNEL_OPTION}=0 "
                        f"{_runtime.YNN_FUSION_FLAG}=dot"}
    assert not _runtime.configure_xla_loops(off, "0.10.2")
    assert off["XLA_FLAGS"].split() == [f"--xla_backend_extra_options="
                                        f"{_runtime.LOOP_KERNEL_OPTION}=0",
                                        f"{_runtime.YNN_FUSION_FLAG}=dot"]
    thunks = {"ROTORJAX_XLA_LOOPS": "thunks"}
    assert not _runtime.configure_xla_loops(thunks, "0.10.2")
    assert "XLA_FLAGS" not in thunks
    # with the thread flags, the bare token stays last
    both = {}
    _runtime.configure_xla_loops(both, "0.10.2")
    _runtime.configure_xla_threads(both)
    assert both["XLA_FLAGS"].split()[-1] == "intra_op_parallelism_threads=1"


def test_importing_rotorjax_after_jax_started_warns_that_steps_are_slower():
    """Where JAX's backends started before ``import rotorjax`` the loop flags come too late
    (XLA reads XLA_FLAGS when its CPU backend starts): one RuntimeWarning that says so.
    None on a normal import, none where the user had set the flags before JAX started,
    none with ``ROTORJAX_XLA_LOOPS=thunks``."""
    late = "import jax.numpy as jnp; jnp.ones(1).block_until_ready(); import rotorjax"
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}

    def warnings_of(code, **extra):
        out = subprocess.run([sys.executable, "-W", "always", "-c", code], env=env | extra,
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        return out.stderr.count("RuntimeWarning: JAX's backends started before rotorjax")

    assert warnings_of(late) == 1
    assert warnings_of("import rotorjax") == 0
    user = f"--xla_backend_extra_options={_runtime.LOOP_KERNEL_OPTION}=1000"
    assert warnings_of(late, XLA_FLAGS=user) == 0
    assert warnings_of(late, ROTORJAX_XLA_LOOPS="thunks") == 0


def test_the_solve_s_step_loop_is_compiled_as_one_kernel():
    """What the loop flags are for (docs/numerics.md): XLA compiles the adaptive step loop
    into one kernel only if it holds no custom call, scatter or library dot. A change
    that brings one into the loop (a LAPACK solve, a batched index update, ...) would
    make every step about 2x slower without failing anything else."""
    import jax
    import jax.numpy as jnp

    import rotorjax as rj
    from rotorjax.dynamics.solve import solve_window
    from rotorjax.presets import jeffcott_floating_ring

    assert _runtime.loops_compiled()  # conftest leaves XLA_FLAGS as rotorjax set them
    system = rj.build_system(jeffcott_floating_ring())
    profile = rj.ConstantSpeed(300.0)
    ts = jnp.linspace(1e-3, 1e-2, 10)
    compiled = jax.jit(lambda y: solve_window(system, profile, y, 0.0, 1e-2, ts).y_end
                       ).lower(system.initial_state()).compile().as_text()
    assert "while(" in compiled
    assert "xla_cpu_small_call" in compiled


_COUNT_POOL_THREADS = """
import collections, json, os, sys
import rotorjax, jax
names = collections.Counter(open(f"/proc/self/task/{t}/comm").read().strip()
                            for t in os.listdir("/proc/self/task"))
print(json.dumps({"pool": names["tf_XLAEigen"], "devices": len(jax.devices()),
                  "affinity": sorted(os.sched_getaffinity(0))}))
"""


def _pool_threads(**environ):
    """XLA's CPU client pool (its ``tf_XLAEigen`` threads) in a fresh process."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("XLA_FLAGS", "ROTORJAX_XLA_THREADS", "JAX_NUM_CPU_DEVICES")}
    out = subprocess.run([sys.executable, "-c", _COUNT_POOL_THREADS], env=env | environ,
                         capture_output=True, text=True, check=True, timeout=120)
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity") or not Path("/proc/self/task").is_dir(),
                    reason="thread affinity and /proc are Linux features")
def test_the_cpu_client_starts_with_one_pool_thread_per_device_and_all_cores_back():
    cores = sorted(os.sched_getaffinity(0))
    single = _pool_threads()
    assert single == {"pool": 1, "devices": 1, "affinity": cores}
    two = _pool_threads(XLA_FLAGS="--xla_force_host_platform_device_count=2")
    assert two == {"pool": min(2, len(cores)), "devices": 2, "affinity": cores}
    assert _pool_threads(JAX_NUM_CPU_DEVICES="2") == two
    # the user's choice: XLA's own pool, sized by the cores
    assert _pool_threads(ROTORJAX_XLA_THREADS="pool")["pool"] == len(cores)


def test_host_device_count_reads_the_flag_then_jax_s_setting():
    assert _runtime.host_device_count({}) == 1
    assert _runtime.host_device_count({}, configured=3) == 3
    flags = "--xla_force_host_platform_device_count=2 --foo --xla_force_host_platform_device_count=4"
    assert _runtime.host_device_count({"XLA_FLAGS": flags}, configured=3) == 4


def test_cache_dir_follows_the_environment(tmp_path):
    assert _runtime.cache_dir({"ROTORJAX_CACHE_DIR": str(tmp_path)}) == tmp_path
    assert _runtime.cache_dir({"XDG_CACHE_HOME": str(tmp_path)}) == tmp_path / "rotorjax" / "jax"


def test_one_core_moves_every_thread_and_restores_the_affinity():
    allowed = os.sched_getaffinity(0)
    stop = threading.Event()
    worker = threading.Thread(target=stop.wait)
    worker.start()
    try:
        with _runtime.one_core() as core:
            assert core in allowed
            assert os.sched_getaffinity(0) == {core}
            assert os.sched_getaffinity(worker.native_id) == {core}
        assert os.sched_getaffinity(0) == allowed
        assert os.sched_getaffinity(worker.native_id) == allowed
        with pytest.raises(ValueError, match="not one of"):
            with _runtime.one_core(max(allowed) + 1000):
                pass
    finally:
        stop.set()
        worker.join()


def test_the_compiled_solve_has_no_host_callback_so_the_persistent_cache_keeps_it():
    # JAX's persistent compilation cache stores no program with host callbacks; the
    # solve's only ones were diffrax's checks of the sample times.
    import diffrax as dfx
    import jax
    import jax.numpy as jnp
    import numpy as np

    import rotorjax as rj
    from rotorjax.dynamics.solve import solve_window
    from rotorjax.presets import jeffcott_floating_ring

    system = rj.build_system(jeffcott_floating_ring())
    profile = rj.ConstantSpeed(300.0)
    ts = jnp.linspace(1e-3, 1e-2, 10)
    # Another diffrax solve with as many sample times, traced first in the process (as
    # other tests and users' scripts do): its raising check must not leak into ours.
    other = jax.make_jaxpr(lambda y: dfx.diffeqsolve(
        dfx.ODETerm(lambda t, y, a: -y), dfx.Tsit5(), 0.0, 1e-2, 1e-3, y,
        saveat=dfx.SaveAt(ts=ts)).ys)(jnp.ones(3))
    assert "callback" in str(other)  # the check outside rotorjax's solve still raises
    jaxpr = str(jax.make_jaxpr(
        lambda y: solve_window(system, profile, y, 0.0, 1e-2, ts).y_end)(system.initial_state()))
    assert "callback" not in jaxpr
    with pytest.raises(ValueError, match="sample times must increase inside"):
        solve_window(system, profile, system.initial_state(), 0.0, 1e-2, np.flip(ts))


def test_the_compilation_cache_keeps_every_program():
    """Also programs compiled in under a second (a run-up compiles some hundred of them):
    conftest turned the cache on with enable_compilation_cache."""
    import jax

    assert jax.config.jax_persistent_cache_min_compile_time_secs == 0.0
    assert jax.config.jax_persistent_cache_min_entry_size_bytes == 0
