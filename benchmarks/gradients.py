"""What does a gradient through the run-up dynamics cost, relative to one solve?

A window quantity of the passenger-car preset (``rj.window_quantity``: by default the
orbit amplitude of the compressor nose over the second half of a window from rest at
a constant speed) as a function of seven log scale factors (inner-film viscosity,
clearance and length, ring mass and inertia, shaft diameter, unbalance; every bearing
and unbalance together). Timed, each compiled once and then run ``--repeat`` times
(in rounds, one run of each program per round; medians; the first run of each is the
compile and is reported apart):

- ``value``: one solve (``jax.jit`` of the quantity);
- ``reverse``: ``jax.grad`` (diffrax ``RecursiveCheckpointAdjoint``), all seven
  derivatives in one pass;
- ``forward x1``: ``jax.jvp`` in one direction (diffrax ``ForwardMode``);
- ``forward x7``: ``jax.jacfwd`` (seven directions in one batched pass).

Ratios are to ``value``; the issue's goals are reverse <= 3x and forward <= 1.5x per
parameter. The machine may be shared: quote the medians with the machine's load.
It also checks the derivatives against central differences (step ``1e-4``).

Run: ``python benchmarks/gradients.py`` (``--help`` for the window and speed).
"""

import argparse
import dataclasses
import os
import time

import diffrax as dfx
import jax
import jax.numpy as jnp
import numpy as np

import rotorjax as rj
from rotorjax.analysis.window_quantity import GRADIENT_PARAMETERS, GRADIENT_SETTINGS
from rotorjax.presets import passenger_car


def scaled(model, log_scale):
    return rj.scale_parameters(model, list(GRADIENT_PARAMETERS.values()), log_scale)


def compile_and_time(programs, x, repeat):
    """Compile (first call) each program, then time them in rounds, one run of each per
    round, so that a change of the machine's load affects them all alike."""
    outputs, compile_s, runs = {}, {}, {name: [] for name in programs}
    for name, fn in programs.items():
        start = time.perf_counter()
        outputs[name] = jax.block_until_ready(fn(x))
        compile_s[name] = time.perf_counter() - start
    for _ in range(repeat):
        for name, fn in programs.items():
            start = time.perf_counter()
            jax.block_until_ready(fn(x))
            runs[name].append(time.perf_counter() - start)
    return outputs, compile_s, runs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=1000.0, help="rotor speed [Hz]")
    parser.add_argument("--t-end", type=float, default=0.02, help="window end [s]")
    parser.add_argument("--samples", type=int, default=50)
    parser.add_argument("--quantity", default="orbit_amplitude")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--checkpoints", type=int, default=None,
                        help="also time reverse mode with this many checkpoints (diffrax "
                             "RecursiveCheckpointAdjoint; default: its own, about "
                             "sqrt(2 max_steps))")
    parser.add_argument("--unrolled", action="store_true",
                        help="also time value, reverse and forward with the Rosenbrock "
                             "stages written out (Rodas5P(unroll_stages=True)), in the "
                             "same rounds")
    args = parser.parse_args()

    model = passenger_car()
    unrolled = dataclasses.replace(GRADIENT_SETTINGS, solver=rj.Rodas5P(unroll_stages=True))

    def quantity(x, adjoint="reverse", settings=None):
        value = rj.window_quantity(scaled(model, x), args.quantity, speed_hz=args.speed,
                                   t_start=0.5 * args.t_end, t_end=args.t_end,
                                   n_samples=args.samples, adjoint=adjoint,
                                   settings=settings)
        return value / 1e-6 if args.quantity == "orbit_amplitude" else value

    def forward(x):
        return quantity(x, "forward")

    n = len(GRADIENT_PARAMETERS)
    x0 = jnp.zeros(n)
    direction = jnp.eye(n)[0]
    programs = {
        "value": jax.jit(quantity),
        "reverse": jax.jit(jax.grad(quantity)),
        "forward x1": jax.jit(lambda x: jax.jvp(forward, (x,), (direction,))[1]),
        f"forward x{n}": jax.jit(jax.jacfwd(forward)),
    }
    if args.checkpoints:
        adjoint = dfx.RecursiveCheckpointAdjoint(checkpoints=args.checkpoints)
        programs[f"reverse c{args.checkpoints}"] = jax.jit(jax.grad(
            lambda x: quantity(x, adjoint)))
    if args.unrolled:
        programs["value unrolled"] = jax.jit(lambda x: quantity(x, settings=unrolled))
        programs["reverse unrolled"] = jax.jit(jax.grad(
            lambda x: quantity(x, settings=unrolled)))
        programs[f"forward x{n} unrolled"] = jax.jit(jax.jacfwd(
            lambda x: quantity(x, "forward", unrolled)))
    print(f"passenger-car preset, {args.quantity} over ({0.5 * args.t_end}, {args.t_end}] s "
          f"at {args.speed} Hz, {args.samples} samples; load average {os.getloadavg()}")
    outputs, compile_s, runs = compile_and_time(programs, x0, args.repeat)
    results = {}
    for name in programs:
        median_s = float(np.median(runs[name]))
        results[name] = (outputs[name], median_s)
        print(f"{name:>12}: compile {compile_s[name]:7.1f} s   run median {median_s:8.3f} s   "
              f"runs {[round(r, 3) for r in runs[name]]}", flush=True)
    base = results["value"][1]
    print(f"reverse / value      {results['reverse'][1] / base:6.2f}  (goal <= 3)")
    print(f"forward x1 / value   {results['forward x1'][1] / base:6.2f}  (goal <= 1.5)")
    for name in programs:
        if name.startswith("reverse c") or name.endswith("unrolled"):
            print(f"{name} / value  {results[name][1] / base:6.2f}")
    print(f"forward x{n} / value   {results[f'forward x{n}'][1] / base:6.2f}  "
          f"({results[f'forward x{n}'][1] / base / n:.2f} per parameter)")

    step = 1e-4
    value = programs["value"]
    central = np.array([(value(x0.at[k].add(step)) - value(x0.at[k].add(-step))) / (2 * step)
                        for k in range(n)])
    print(f"value {float(results['value'][0]):.6g}")
    for k, name in enumerate(GRADIENT_PARAMETERS):
        print(f"  d/dlog {name:<16} reverse {float(results['reverse'][0][k]):+.6e}  "
              f"forward {float(results[f'forward x{n}'][0][k]):+.6e}  "
              f"central {central[k]:+.6e}")


if __name__ == "__main__":
    main()
