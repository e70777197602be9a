"""Cold start of the main job: import, model build and the first segment's compile.

Each measurement is a fresh Python process without JAX's persistent compilation cache
(what a first ``rotorjax run-up`` pays): ``import rotorjax``, ``build_system`` of the
passenger-car preset, then the first call of the segment solve (trace, compile and a
1 us window). Every process runs once with all cores allowed (as ``rotorjax run-up``
compiles: it pins itself to one core only after its first segment) and once pinned to
one core (``taskset -c 0``, as a pinned script would compile), alternating, and the
medians are reported.

    python benchmarks/compile.py --repeat 3
"""

import argparse
import json
import os
import subprocess
import sys
import time

CHILD = r"""
import json, sys, time
start = time.perf_counter()
import jax, jax.numpy as jnp
import rotorjax as rj
from rotorjax.dynamics.runup import sample_grid
from rotorjax.dynamics.solve import SolverSettings, solve_window
from rotorjax.dynamics.system import build_system
from rotorjax.presets import passenger_car
imported = time.perf_counter()
model, profile, settings = passenger_car(), rj.LinearRamp(), SolverSettings()
system = build_system(model)
jax.block_until_ready(system.linear_matrices)
built = time.perf_counter()
_, _, n = sample_grid(profile, profile.t_end, settings)
window = solve_window(system, profile, system.initial_state(), 0.0, 1e-6,
                      jnp.linspace(1e-6 / n, 1e-6, n), settings)
jax.block_until_ready(window.y_end)
compiled = time.perf_counter()
print(json.dumps({"import_s": imported - start, "build_s": built - imported,
                  "first_solve_s": compiled - built}))
"""


def run_child(pinned):
    env = dict(os.environ, JAX_ENABLE_COMPILATION_CACHE="false")
    env.pop("ROTORJAX_CACHE_DIR", None)
    command = [sys.executable, "-c", CHILD]
    if pinned:
        command = ["taskset", "-c", "0", *command]
    start = time.perf_counter()
    out = subprocess.run(command, check=True, capture_output=True, text=True, env=env)
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row["process_s"] = time.perf_counter() - start
    return row


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeat", type=int, default=3)
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)
    import numpy as np

    runs = {"all cores": [], "one core": []}
    for _ in range(args.repeat):
        for label in runs:
            runs[label].append(run_child(pinned=label == "one core"))
            print(label, json.dumps(runs[label][-1]), flush=True)
    keys = ("import_s", "build_s", "first_solve_s", "process_s")
    print(f"\n{os.cpu_count()} cores; median of {args.repeat} fresh processes, no compile cache\n")
    print("| compiled on | import | build_system | first segment solve (compile) | process |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for label, rows in runs.items():
        cells = [f"{np.median([r[k] for r in rows]):.1f} s" for k in keys]
        print(f"| {label} | " + " | ".join(cells) + " |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(runs, f, indent=2)


if __name__ == "__main__":
    main()
