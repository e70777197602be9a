"""The whirl-branch predictor's time on the passenger-car preset, against one full run-up.

Prints (and with ``--json`` writes) the wall time of

- ``rj.stability_map`` over 5-3500 Hz (``--n-speeds`` geometric speeds, Hopf points
  refined): first call (compilation included) and a second call (compiled);
- ``rj.whirl_branches`` (the map, then every Sub 1/2/3 branch by pseudo-arclength
  continuation, with Hill stability), first and second call;
- optionally (``--runup``) one full run-up, 0 -> 3500 Hz in 10 s, as the CLI's main job
  runs it (``rj.run_up(passenger_car(), LinearRamp(0, 3500, 10))``; about 3 minutes on
  2 free cores). Without it, pass the run-up's time with ``--runup-s`` to get the ratio.

Timings on a shared machine are noisy: quote them with the machine's load.
Run: ``python benchmarks/whirl.py [--runup]``.
"""

import argparse
import json
import os
import time


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n-speeds", type=int, default=96)
    p.add_argument("--runup", action="store_true", help="also time one full run-up")
    p.add_argument("--no-branches", action="store_true", help="time the stability map only")
    p.add_argument("--runup-s", type=float, default=None, help="a measured run-up time [s]")
    p.add_argument("--json", default=None)
    args = p.parse_args(argv)

    import rotorjax as rj
    from rotorjax.presets import passenger_car

    model = passenger_car()
    t = time.perf_counter()
    system = rj.build_system(model)
    out = {"build_s": time.perf_counter() - t, "load": os.getloadavg()[0]}
    for label in ("first", "second"):
        t = time.perf_counter()
        smap = rj.stability_map(system, speed_range_hz=(5.0, 3500.0), n_speeds=args.n_speeds)
        out[f"stability_map_{label}_s"] = time.perf_counter() - t
    out["hopf_points"] = [h.__dict__ for h in smap.hopf_points]
    for label in () if args.no_branches else ("first", "second"):
        t = time.perf_counter()
        branches = rj.whirl_branches(system, n_speeds=args.n_speeds, step=0.1, max_points=250)
        out[f"whirl_branches_{label}_s"] = time.perf_counter() - t
        out["branch_points"] = [len(b.speed_hz) for b in branches.branches]
    runup_s = args.runup_s
    if args.runup:
        t = time.perf_counter()
        rj.run_up(model, rj.LinearRamp(0.0, 3500.0, 10.0), progress=False)
        runup_s = out["runup_s"] = time.perf_counter() - t
    if runup_s:
        out["runup_over_map"] = runup_s / out["stability_map_second_s"]
        if not args.no_branches:
            out["runup_over_branches"] = runup_s / out["whirl_branches_second_s"]
    for key, value in out.items():
        if key not in ("hopf_points",):
            print(f"{key}: {value}")
    print(smap.table())
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=1, default=float)


if __name__ == "__main__":
    main()
