"""How long do the housing computations of issue 5 take, and how much memory?

1. ``decoupled response``: the passenger-car housing reduced to its shells plus the
   fixed-interface modes below 10.5 kHz (about 30 coordinates), driven by synthetic
   shell forces (weight, a 1x line and a Sub 2 whirl over a 0 -> 3500 Hz run-up) for
   10 s at 20 samples per revolution of the top speed (70 kHz, 700k samples) with the
   exact modal recursion (``rj.housing_response``). Compile time and run time.
2. ``sparse reduction``: a scikit-fem tube of about 50k DOF (``rotorjax.io.solid_housing.solid_housing_model``)
   written to ``.npz``, read back and reduced once (``rj.housing_from_fe``: validation
   with two sparse LDL^T-type factorisations, the saddle-point factorisation, ARPACK
   shift-invert for the fixed-interface modes below the cut-off).
3. ``coupled vs rigid``: the same run-up window of the passenger-car preset (constant
   2170 Hz, the Sub 2 x Mode-out I speed, 0.05 s from the centred state) solved with
   rigid shells and with the housing modes in the ODE (``solve_window``, Rodas5P):
   compile time, run time, steps and time per step.

Peak memory is the process's maximum resident set size after each step (Linux
``ru_maxrss``), so it only grows. Run once: ``python benchmarks/housing.py``.
"""

import resource
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

import rotorjax as rj
from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.io.solid_housing import solid_housing_model
from rotorjax.presets import passenger_car

TOP_SPEED_HZ, DURATION_S, SAMPLES_PER_REV = 3500.0, 10.0, 20
WINDOW_SPEED_HZ, WINDOW_S, WINDOW_SAMPLES = 2170.0, 0.05, 2170
C_O = 30e-6
FE_LAYERS = (4, 48, 87)  # about 50k DOF
FE_CUTOFF_HZ = 3 * 3500.0 * 4


def peak_memory_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def synthetic_forces(t):
    """(time, bearing, axis) [N]: weight, 1x of 0.1 g mm unbalance, Sub 2 at 0.45 x."""
    speed = TOP_SPEED_HZ * t / DURATION_S
    omega = 2 * np.pi * speed
    angle = 2 * np.pi * 0.5 * TOP_SPEED_HZ / DURATION_S * t**2
    unbalance = 1e-7 * omega**2
    sub = 0.45 * angle
    fx = unbalance * np.cos(angle) + 2.0 * np.cos(sub)
    fy = -1.0 + unbalance * np.sin(angle) + 2.0 * np.sin(sub)
    one = np.stack([fx, fy], axis=1)
    return np.stack([one, 0.6 * one], axis=1), speed


def decoupled_response():
    reduced = rj.reduce_housing(rj.passenger_car_housing())
    dt = 1.0 / (SAMPLES_PER_REV * TOP_SPEED_HZ)
    t = np.arange(int(round(DURATION_S / dt))) * dt
    forces, speed = synthetic_forces(t)
    run = jax.jit(lambda r, f: rj.housing_response(r, f, dt, clearance_outer=C_O).shell_disp)
    start = time.perf_counter()
    compiled = run.lower(reduced, forces).compile()
    compile_s = time.perf_counter() - start
    start = time.perf_counter()
    shell = jax.block_until_ready(compiled(reduced, forces))
    run_s = time.perf_counter() - start
    peak = 100 * float(np.abs(np.asarray(shell)).max()) / C_O
    return {"samples": t.size, "coordinates": reduced.n_dof, "compile_s": compile_s,
            "run_s": run_s, "max_shell_percent_C_o": peak}


def sparse_reduction():
    start = time.perf_counter()
    model = solid_housing_model(*FE_LAYERS)
    build_s = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "housing.npz"
        rj.write_fe_model(model, path)
        start = time.perf_counter()
        imported = rj.read_fe_model(path)
        read_s = time.perf_counter() - start
    start = time.perf_counter()
    housing = rj.housing_from_fe(
        imported,
        shells={"compressor": "bore_compressor", "turbine": "bore_turbine"},
        probes={"compressor": "probe_compressor", "turbine": "probe_turbine"},
        clamped=("clamp",), cutoff_hz=FE_CUTOFF_HZ)
    reduce_s = time.perf_counter() - start
    return {"dof": model.n_dof, "build_s": build_s, "read_and_validate_s": read_s,
            "reduce_s": reduce_s, "coordinates": housing.n_dof}


def coupled_vs_rigid():
    model = passenger_car(housing=True)
    profile = rj.ConstantSpeed(WINDOW_SPEED_HZ, duration=WINDOW_S)
    ts = np.linspace(WINDOW_S / WINDOW_SAMPLES, WINDOW_S, WINDOW_SAMPLES)
    settings = SolverSettings()
    rows = {}
    for coupling in ("rigid", "coupled"):
        system = rj.build_system(model, coupling)
        y0 = system.initial_state()
        start = time.perf_counter()
        warm_ts = np.linspace(1e-6 / WINDOW_SAMPLES, 1e-6, WINDOW_SAMPLES)
        jax.block_until_ready(solve_window(system, profile, y0, 0.0, 1e-6, warm_ts,
                                           settings).y_end)
        compile_s = time.perf_counter() - start
        start = time.perf_counter()
        sol = solve_window(system, profile, y0, 0.0, WINDOW_S, ts, settings)
        jax.block_until_ready(sol.y_end)
        run_s = time.perf_counter() - start
        steps = int(sol.num_steps)
        rows[coupling] = {"states": y0.size, "compile_s": compile_s, "run_s": run_s,
                          "steps": steps, "us_per_step": 1e6 * run_s / max(steps, 1),
                          "status": str(sol.result)}
    return rows


def main():
    print(f"JAX {jax.__version__} on {jax.devices()[0].platform}")
    rows = []
    result = decoupled_response()
    rows.append(("decoupled response", f"{result['samples']} samples x {result['coordinates']} "
                 f"coordinates", f"compile {result['compile_s']:.1f} s, run "
                 f"{result['run_s']:.2f} s", peak_memory_mb()))
    print(f"  largest shell displacement: {result['max_shell_percent_C_o']:.2f} % of C_o")
    result = sparse_reduction()
    rows.append(("sparse reduction", f"{result['dof']} DOF -> {result['coordinates']} "
                 f"coordinates", f"mesh {result['build_s']:.1f} s, read+validate "
                 f"{result['read_and_validate_s']:.1f} s, reduce {result['reduce_s']:.1f} s",
                 peak_memory_mb()))
    for coupling, row in coupled_vs_rigid().items():
        rows.append((f"{coupling} run-up window", f"{row['states']} states, "
                     f"{WINDOW_S * 1e3:.0f} ms at {WINDOW_SPEED_HZ:.0f} Hz",
                     f"compile {row['compile_s']:.1f} s, run {row['run_s']:.1f} s, "
                     f"{row['steps']} steps, {row['us_per_step']:.0f} us/step", peak_memory_mb()))
    print("\n| step | size | time | peak memory [MB] |\n| --- | --- | --- | --- |")
    for name, size, timing, memory in rows:
        print(f"| {name} | {size} | {timing} | {memory:.0f} |")


if __name__ == "__main__":
    main()
