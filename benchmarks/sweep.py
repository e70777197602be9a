"""Batched run-up windows: rotorjax's batched ``solve_window`` against SciPy LSODA + numba.

The batch runs as ``rj.sweep`` runs it (``rotorjax.dynamics.sweep.over_members``): on CPU
devices each device solves its members in turn (``lax.map``; every member's step loop
one compiled kernel), on a GPU side by side (``vmap``).

A sweep member is the passenger-car preset with its inner-film viscosity scaled by a
factor in [0.95, 1.05] (the issue's parameter study); every member starts from the state
a rotorjax run-up reached at ``--t0`` (1.0 s, 350 Hz) and is integrated over
``--duration`` (0.02 s) with the run-up's tolerances and 70 kHz output. For each batch
size B it prints the wall time of one compiled batched solve (median of ``--repeat``,
compiling excluded and reported apart) and of B sequential ``solve_ivp(LSODA)`` solves
with the numba RHS of benchmarks/runup.py on the same members (numba compiled before
timing, in a fresh process that has run no JAX solve), and their ratio.

``--devices N`` shards the batch over N XLA host devices (one thread each): run in a
fresh process with ``XLA_FLAGS=--xla_force_host_platform_device_count=N`` (the script
re-executes itself with it); the LSODA loop is then spread over N worker processes too.
On a GPU machine ``--gpu`` runs the rotorjax batches on the GPU (LSODA stays on the CPU).

Run: ``python benchmarks/sweep.py`` (``--batch 1 8 32 128``, ``--devices 2``).

``--runups T --dask-workers N`` times ``rj.sweep`` of whole run-ups (result files and
summaries included) in this process and on a local Dask cluster of N worker processes.

``--runups T`` times whole segmented run-ups instead (``rotorjax.dynamics.sweep.
simulate_sweep``, what ``rotorjax.sweep`` runs per batch): the same members from rest
over the first T seconds of the preset's run-up, in memory, one compiled batched solve
per segment; the first call of each batch size compiles and is timed apart.
"""

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--batch", type=int, nargs="+", default=[1, 8, 32])
    p.add_argument("--t0", type=float, default=1.0)
    p.add_argument("--duration", type=float, default=0.02)
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--devices", type=int, default=1)
    p.add_argument("--gpu", action="store_true", help="rotorjax batches on the GPU")
    p.add_argument("--no-lsoda", action="store_true", help="skip the SciPy loop")
    p.add_argument("--lsoda-repeat", type=int, default=3,
                   help="LSODA loops per batch size (median wall; its time per member "
                        "varied 67-130 ms between single loops)")
    p.add_argument("--state-cache", default=None, help=".npz keeping the start state")
    p.add_argument("--json", default=None)
    p.add_argument("--runups", type=float, default=None, metavar="T",
                   help="time whole run-ups over [0, T] s instead of windows")
    p.add_argument("--dask-workers", type=int, default=None, metavar="N",
                   help="with --runups: time rj.sweep on a local Dask cluster of N "
                        "single-threaded worker processes against rj.sweep in this process")
    p.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.dask_workers is not None and (args.runups is None or args.dask_workers < 1):
        p.error("--dask-workers N needs --runups T and N >= 1")
    return args


def _reexec(args):
    """Run this script again in a process with ``args.devices`` host devices."""
    env = dict(os.environ)
    env["XLA_FLAGS"] = (env.get("XLA_FLAGS", "") +
                        f" --xla_force_host_platform_device_count={args.devices}").strip()
    if not args.gpu:
        env["JAX_PLATFORMS"] = "cpu"
    return subprocess.run([sys.executable, __file__, *sys.argv[1:], "--child"], env=env).returncode


def main(argv=None):
    if argv is None and len(sys.argv) == 7 and sys.argv[1] == "--lsoda-child":
        return lsoda_child(sys.argv[2], sys.argv[3], *map(int, sys.argv[4:]))
    args = parse_args(argv)
    if not args.child:
        raise SystemExit(_reexec(args))
    import equinox as eqx
    import jax
    import jax.numpy as jnp
    from jax.sharding import Mesh, NamedSharding, PartitionSpec

    import rotorjax as rj
    from rotorjax.dynamics.runup import sample_grid
    from rotorjax.dynamics.solve import SolverSettings, solve_window
    from rotorjax.dynamics.sweep import map_over_devices, over_members, split_shared
    from rotorjax.dynamics.system import build_system, with_product_patterns

    sys.path.insert(0, os.path.dirname(__file__))
    from runup import NumpyConstants, log, machine_info, numba_rhs

    model, profile, settings = rj.presets.passenger_car(), rj.LinearRamp(), SolverSettings()
    if args.dask_workers is not None:
        return _dask_runups(args, model, profile, settings, log, machine_info)
    if args.runups is not None:
        return _runups(args, model, profile, settings, log, machine_info)
    t0, t1 = args.t0, args.t0 + args.duration
    y0 = _start_state(model, profile, t0, args.state_cache, log)
    _, _, per_segment = sample_grid(profile, profile.t_end, settings)
    n_samples = max(1, round(per_segment * args.duration / settings.segment_duration))
    ts = jnp.linspace(t0, t1, n_samples + 1)[1:]

    def member_model(scale):
        return eqx_tree_at(model, scale)

    devices = jax.devices("gpu") if args.gpu else jax.devices("cpu")[:args.devices]

    def members(shared, batched):
        def member(system):
            sol = solve_window(eqx.combine(shared, system), profile, y0, t0, t1, ts, settings)
            return sol.y_end, sol.num_steps, sol.channels["eccentricity_inner"]

        # as rj.sweep: in turn on CPU devices (loops compiled as kernels), else vmapped
        systems, live = batched
        return over_members(member, devices)(systems, live)

    mesh = Mesh(np.array(devices), ("member",))
    # as rj.sweep does: the members' systems built in one vmap, the leaves all members
    # share taken once (split_shared), each device solving its own members (shard_map)
    # (and their zero patterns, the union over the members, as rj.sweep finds them)
    build = jax.jit(jax.vmap(lambda s: build_system(member_model(s))))
    solve_all = eqx.filter_jit(map_over_devices(members, devices))

    def batched(x):
        shared, systems = split_shared(with_product_patterns(build(x)))
        return solve_all(shared, (systems, jnp.ones(x.shape, bool)))
    rows = []
    for size in args.batch:
        scales = np.linspace(0.95, 1.05, size) if size > 1 else np.ones(1)
        padded = -(-size // len(devices)) * len(devices)  # a whole shard per device
        scales_padded = np.concatenate([scales, np.full(padded - size, scales[-1])])
        x = jax.device_put(jnp.asarray(scales_padded), NamedSharding(mesh, PartitionSpec("member")))
        log(f"rotorjax batch {size} on {len(devices)} device(s): compiling ...")
        start = time.perf_counter()
        jax.block_until_ready(batched(x))
        compile_s = time.perf_counter() - start
        walls = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            y_end, steps, _ = jax.block_until_ready(batched(x))
            walls.append(time.perf_counter() - start)
        wall = float(np.median(walls))
        row = {"batch": size, "devices": len(devices), "rotorjax_wall_s": wall,
               "rotorjax_compile_s": compile_s - wall,
               "rotorjax_per_member_ms": 1e3 * wall / size,
               "steps_max": int(np.max(steps)), "steps_mean": float(np.mean(steps[:size]))}
        if not args.no_lsoda:
            loops = [_lsoda_loop(model, member_model, scales, profile, y0, t0, t1,
                                 np.asarray(ts), settings, args.devices, NumpyConstants,
                                 numba_rhs, build_system, log)
                     for _ in range(max(1, args.lsoda_repeat))]
            walls_lsoda = [loop["lsoda_wall_s"] for loop in loops]
            median = loops[int(np.argsort(walls_lsoda)[len(loops) // 2])]
            row.update(median)
            row["lsoda_wall_s_all"] = walls_lsoda
            row["lsoda_over_rotorjax"] = row["lsoda_wall_s"] / wall
            deviation = np.abs(np.asarray(y_end)[:size] - row.pop("lsoda_y_end"))
            row["max_state_deviation"] = float(deviation.max())
        rows.append(row)
        log(json.dumps(row))
    report = {"machine": machine_info(), "t0": t0, "duration": args.duration,
              "n_samples": int(n_samples), "rows": rows}
    print(markdown(report))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(report, f, indent=2, default=float)
    return 0


def _runups(args, model, profile, settings, log, machine_info):
    """Whole run-ups over [0, args.runups] of ``size`` members per batch size."""
    import jax

    from rotorjax.dynamics.sweep import simulate_sweep

    paths = ["bearings.inner.viscosity"]
    devices = jax.devices("gpu") if args.gpu else jax.devices("cpu")[:args.devices]
    rows = []
    for size in args.batch:
        scales = np.linspace(0.95, 1.05, size) if size > 1 else np.ones(1)
        values = (6e-3 * scales)[:, None]
        log(f"run-ups of {size} member(s) over {args.runups} s: compiling ...")
        start = time.perf_counter()
        simulate_sweep(model, paths, values, profile, settings=settings, t_end=args.runups,
                       progress=False, devices=devices)
        first = time.perf_counter() - start
        walls = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            outcomes = simulate_sweep(model, paths, values, profile, settings=settings,
                                      t_end=args.runups, progress=False, devices=devices)
            walls.append(time.perf_counter() - start)
        wall = float(np.median(walls))
        steps = [o.info["num_steps"] for o in outcomes]
        row = {"batch": size, "devices": len(devices), "wall_s": wall,
               "first_call_s": first, "per_member_s": wall / size,
               "steps_max": int(max(steps)), "status": sorted({o.status for o in outcomes})}
        rows.append(row)
        log(json.dumps(row))
    return _report_runups(
        args, machine_info, f"whole run-ups over [0, {args.runups}] s", rows,
        {"members": "{batch}", "devices": "{devices}", "wall [s]": "{wall_s:.2f}",
         "per member [s]": "{per_member_s:.3f}", "first call [s]": "{first_call_s:.1f}",
         "steps (max)": "{steps_max}"})


def _report_runups(args, machine_info, what, rows, columns):
    """Print the run-up rows as a markdown table (``columns``: header -> format of a
    row's fields, a right-aligned column unless its header is ``where``) and write them
    to ``args.json``."""
    print(f"Machine: {machine_info()['cpu']}; {what}, members: inner viscosity x 0.95-1.05")
    print("| " + " | ".join(columns) + " |")
    print("| " + " | ".join("---" if h == "where" else "---:" for h in columns) + " |")
    for r in rows:
        print("| " + " | ".join(f.format(**r) for f in columns.values()) + " |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"machine": machine_info(), "runups_s": args.runups, "rows": rows}, f,
                      indent=2, default=float)
    return 0


def _dask_runups(args, model, profile, settings, log, machine_info):
    """Whole run-ups over [0, args.runups] with ``rj.sweep`` (files, summaries and all, as
    a user runs it): in this process (one batch of all members, pinned to one core after
    compiling) and on a local Dask cluster of ``args.dask_workers`` worker processes
    (one thread each, the members split into one batch per worker). Each first call
    compiles (on the cluster: in every worker, with a compile cache they share) and is
    timed apart; then ``args.repeat`` timed calls, each into a new folder."""
    import itertools
    import tempfile

    from dask.distributed import Client, LocalCluster

    import rotorjax as rj
    from rotorjax._runtime import enable_compilation_cache

    path = "bearings.inner.viscosity"
    workers = args.dask_workers
    scratch = tempfile.mkdtemp(prefix="rotorjax-sweep-bench-")
    enable_compilation_cache(os.path.join(scratch, "jax-cache"))
    calls = itertools.count()

    def sweep(values, batch_size, client):
        out = os.path.join(scratch, f"sweep_{next(calls)}")
        start = time.perf_counter()
        result = rj.sweep(model, {path: list(values)}, profile, t_end=args.runups,
                          grid=False, settings=settings, out=out, batch_size=batch_size,
                          client=client, progress=False)
        return time.perf_counter() - start, result

    rows = []
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        for size in args.batch:
            values = 6e-3 * (np.linspace(0.95, 1.05, size) if size > 1 else np.ones(1))
            for where, batch_size, on in (("this process", size, None),
                                          (f"{workers} Dask workers", -(-size // workers),
                                           client)):
                log(f"rj.sweep of {size} member(s) over {args.runups} s, {where}: "
                    "first call ...")
                first, _ = sweep(values, batch_size, on)
                walls = []
                for _ in range(args.repeat):
                    wall, result = sweep(values, batch_size, on)
                    walls.append(wall)
                wall = float(np.median(walls))
                row = {"members": size, "where": where, "batch_size": batch_size,
                       "wall_s": wall, "walls_s": walls, "first_call_s": first,
                       "per_member_s": wall / size, "status": sorted(set(result.status))}
                rows.append(row)
                log(json.dumps(row))
    return _report_runups(
        args, machine_info,
        f"rj.sweep of whole run-ups over [0, {args.runups}] s, median of {args.repeat}", rows,
        {"members": "{members}", "where": "{where}", "batch size": "{batch_size}",
         "wall [s]": "{wall_s:.2f}", "per member [s]": "{per_member_s:.3f}",
         "first call [s]": "{first_call_s:.1f}"})


def eqx_tree_at(model, scale):
    import equinox as eqx

    def scaled(bearing):
        return eqx.tree_at(lambda b: b.inner.viscosity, bearing, bearing.inner.viscosity * scale)

    return eqx.tree_at(lambda m: m.bearings, model, tuple(scaled(b) for b in model.bearings))


def _start_state(model, profile, t0, cache, log):
    if cache and os.path.exists(cache):
        stored = np.load(cache)
        if f"t0={t0!r}" in stored:
            return stored[f"t0={t0!r}"]
    import rotorjax as rj

    log(f"run-up to t0 = {t0} s for the start state ...")
    state = np.asarray(rj.run_up(model, profile, t_end=t0, progress=False)["final_state"])
    if cache:
        np.savez(cache, **{f"t0={t0!r}": state})
    return state


def _lsoda_member(task):
    """One SciPy LSODA + numba solve (numba compiled before the clock starts)."""
    from scipy.integrate import solve_ivp

    rhs, y0, t0, t1, ts, rtol, atol = task
    rhs(t0, y0)
    start = time.perf_counter()
    sol = solve_ivp(rhs, (t0, t1), y0, method="LSODA", rtol=rtol, atol=atol, t_eval=ts)
    return time.perf_counter() - start, sol.y[:, -1], sol.nfev


def _lsoda_loop(model, member_model, scales, profile, y0, t0, t1, ts, settings, workers,
                NumpyConstants, numba_rhs, build_system, log):
    """The LSODA + numba solves of the members in ``workers`` fresh processes (each a
    contiguous share of the members, one after the other), started together once every
    process has compiled its numba RHS; the wall time runs from that start to the last
    process's end. Fresh processes, because in the benchmark's own process after its
    batched JAX solves, and in workers forked from any process that has imported JAX,
    the same solves took 8-28x longer (not understood; separate processes on separate
    cores do not slow each other)."""
    import subprocess
    import tempfile

    log(f"scipy LSODA + numba, {len(scales)} members on {workers} fresh process(es) ...")
    with tempfile.TemporaryDirectory() as folder:
        spec = os.path.join(folder, "spec.npz")
        np.savez(spec, scales=np.asarray(scales, float), y0=np.asarray(y0, float),
                 span=np.array([t0, t1]), ts=np.asarray(ts, float),
                 tolerances=np.array([settings.rtol, settings.atol]))
        env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
        # One thread per solve: the numba RHS's matrix products call OpenBLAS.
        env.update(JAX_PLATFORMS="cpu", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1",
                   MKL_NUM_THREADS="1")
        shares = np.array_split(np.arange(len(scales)), workers)
        children = [subprocess.Popen([sys.executable, __file__, "--lsoda-child", spec, folder,
                                      str(k), str(share[0]), str(share[-1] + 1)], env=env)
                    for k, share in enumerate(shares) if share.size]
        while not all(os.path.exists(os.path.join(folder, f"ready{k}"))
                      for k in range(len(children))):
            if any(child.poll() not in (None, 0) for child in children):
                raise RuntimeError("an LSODA child process failed")
            time.sleep(0.01)
        go = time.time()
        open(os.path.join(folder, "go"), "w").close()
        for child in children:
            if child.wait() != 0:
                raise RuntimeError("an LSODA child process failed")
        results = [np.load(os.path.join(folder, f"out{k}.npz")) for k in range(len(children))]
    wall = max(float(r["end"]) for r in results) - go
    return {"lsoda_wall_s": wall, "lsoda_per_member_ms": 1e3 * wall / len(scales),
            "lsoda_member_s": np.concatenate([r["member_s"] for r in results]).tolist(),
            "lsoda_nfev": np.concatenate([r["nfev"] for r in results]).tolist(),
            "lsoda_y_end": np.concatenate([r["y_end"] for r in results])}


def lsoda_child(spec_path, folder, k, first, stop):
    """``--lsoda-child``: members ``first .. stop - 1`` solved one after the other, numba
    compiled before the ``go`` file appears (see :func:`_lsoda_loop`)."""
    import rotorjax as rj
    from rotorjax.dynamics.system import build_system

    sys.path.insert(0, os.path.dirname(__file__))
    from runup import NumpyConstants, numba_rhs

    spec = np.load(spec_path)
    model, profile = rj.presets.passenger_car(), rj.LinearRamp()
    (t0, t1), (rtol, atol) = spec["span"].tolist(), spec["tolerances"].tolist()
    y0, ts = spec["y0"], spec["ts"]
    tasks = []
    for scale in spec["scales"][first:stop]:
        rhs = numba_rhs(NumpyConstants.from_system(build_system(eqx_tree_at(model, float(scale))),
                                                   profile))
        rhs(t0, y0)  # compile before the clock
        tasks.append((rhs, y0, t0, t1, ts, rtol, atol))
    open(os.path.join(folder, f"ready{k}"), "w").close()
    while not os.path.exists(os.path.join(folder, "go")):
        time.sleep(0.001)
    results = [_lsoda_member(task) for task in tasks]
    np.savez(os.path.join(folder, f"out{k}.npz"), end=time.time(),
             member_s=np.array([r[0] for r in results]),
             y_end=np.stack([r[1] for r in results]), nfev=np.array([r[2] for r in results]))
    return 0


def markdown(report):
    m = report["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores ({m['usable_cores']} usable); "
             f"window {report['t0']:g} s + {report['duration']:g} s, "
             f"{report['n_samples']} samples, members: inner viscosity x 0.95-1.05", "",
             "| members | devices | rotorjax wall [s] | per member [ms] | compile [s] "
             "| steps (max) | LSODA + numba wall [s] | per member [ms] | LSODA / rotorjax "
             "| max state deviation |",
             "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for r in report["rows"]:
        lsoda = (f"{r['lsoda_wall_s']:.3f} | {r['lsoda_per_member_ms']:.1f} "
                 f"| {r['lsoda_over_rotorjax']:.2f}x | {r['max_state_deviation']:.1e}"
                 if "lsoda_wall_s" in r else "- | - | - | -")
        lines.append(f"| {r['batch']} | {r['devices']} | {r['rotorjax_wall_s']:.3f} "
                     f"| {r['rotorjax_per_member_ms']:.1f} | {r['rotorjax_compile_s']:.1f} "
                     f"| {r['steps_max']} | {lsoda} |")
    return "\n".join(lines)


if __name__ == "__main__":
    main()
