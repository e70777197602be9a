"""Design study: inner and outer bearing clearances that delay Sub 3 and keep Sub 2 away
from the housing modes (an 8 x 4 sweep of whole run-ups of the passenger-car preset).

The subsynchronous whirls of a floating ring bearing move with the film clearances: a
larger inner clearance brings the Sub 1 -> Sub 2 jump earlier, the outer film decides
when the outer-film whirl Sub 3 sets in, and the Sub 2 frequency band decides which
housing modes the constant tone can excite. This script runs the run-ups of every
combination of ``--inner`` (C_i) and ``--outer`` (C_o) values as vmapped batches
(``rotorjax.sweep``), then prints a table per member: Sub 1 -> Sub 2 and Sub 3 onset
speeds, the Sub 2 band and whether it contains Mode-in I or Mode-out I of the preset
housing (with a margin), and ranks the clearance pairs whose band stays clear by their
Sub 3 onset (later is better). Figures: the stability map (regimes over rotor speed x
clearance pair), onsets and Sub 2 band over C_i (rotorjax.plots.sweep).

Usage::

    python examples/sweep_clearances.py --out results/clearances            # 8 x 4, 10 s
    python examples/sweep_clearances.py --quick --out results/clearances_quick

``--quick`` is a 2 x 2 grid and a 0.5 s run-up (0 -> 175 Hz: only Sub 1 can appear) to
check the script end to end. ``--workers N`` runs the batches on a local Dask cluster,
``--resume`` continues an interrupted sweep in ``--out``.
"""

import argparse
import json
from pathlib import Path

import numpy as np

import rotorjax as rj
from rotorjax.analysis.design import DEFAULT_MARGIN_HZ, DESIGN_MODES
from rotorjax.plots.sweep import plot_sweep
from rotorjax.presets import passenger_car

INNER, OUTER = "bearings.inner.clearance", "bearings.outer.clearance"


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--inner", type=float, nargs=3, default=(10e-6, 16e-6, 8),
                   metavar=("START", "STOP", "N"), help="inner clearances [m]")
    p.add_argument("--outer", type=float, nargs=3, default=(24e-6, 33e-6, 4),
                   metavar=("START", "STOP", "N"), help="outer clearances [m]")
    p.add_argument("--t-end", type=float, default=10.0, help="run-up time [s] (350 Hz/s)")
    p.add_argument("--batch-size", type=int, default=None)
    p.add_argument("--workers", type=int, default=None)
    p.add_argument("--resume", action="store_true")
    p.add_argument("--quick", action="store_true", help="2 x 2 grid, 0.5 s")
    p.add_argument("--out", type=Path, default=Path("results/clearances"))
    return p.parse_args(argv)


def housing_modes_hz() -> dict:
    """Mode-in I and Mode-out I of the preset housing [Hz] (labelled mode shapes)."""
    housing = rj.passenger_car_housing()
    labels = rj.label_housing_modes(housing, rj.modal_analysis(housing))
    return {row["name"]: row["frequency_hz"] for row in labels.table()
            if row["name"] in DESIGN_MODES}


def assess(entry, modes, margin=DEFAULT_MARGIN_HZ) -> list[str]:
    """The design modes inside the member's Sub 2 band widened by ``margin``."""
    band = entry.get("sub2_band_hz")
    if not band:
        return []
    return [name for name, f in modes.items() if band[0] - margin <= f <= band[1] + margin]


def main(argv=None):
    args = parse_args(argv)
    if args.quick:
        args.inner, args.outer, args.t_end = (12e-6, 14e-6, 2), (27e-6, 31e-6, 2), 0.5
    parameters = {INNER: np.linspace(args.inner[0], args.inner[1], int(args.inner[2])),
                  OUTER: np.linspace(args.outer[0], args.outer[1], int(args.outer[2]))}
    client = None
    if args.workers:
        from dask.distributed import Client, LocalCluster

        client = Client(LocalCluster(n_workers=args.workers, threads_per_worker=1,
                                     dashboard_address=None))
    result = rj.sweep(passenger_car(), parameters, rj.LinearRamp(0.0, 3500.0, 10.0),
                      t_end=args.t_end, out=args.out, resume=args.resume,
                      batch_size=args.batch_size, client=client)
    figures = plot_sweep(result, args.out)
    modes = housing_modes_hz()

    print(f"housing modes: {', '.join(f'{n} {f:.0f} Hz' for n, f in modes.items())}")
    print("| C_i [um] | C_o [um] | status | Sub 1 -> 2 [Hz] | Sub 3 from [Hz] | Sub 2 band [Hz] "
          "| housing modes in the band | max ecc. inner / outer |")
    print("| ---: | ---: | --- | ---: | ---: | --- | --- | --- |")
    clear = []
    for entry in result.summary:
        p = entry["parameters"]
        band = entry.get("sub2_band_hz")
        hit = assess(entry, modes)

        def hz(key, e=entry):
            return "-" if e.get(key) is None else f"{e[key]:.0f}"

        print(f"| {p[INNER] * 1e6:.2f} | {p[OUTER] * 1e6:.1f} | {entry['status']} "
              f"| {hz('sub1_to_sub2_hz')} | {hz('sub3_onset_hz')} "
              f"| {'-' if not band else f'{band[0]:.0f}-{band[1]:.0f}'} "
              f"| {', '.join(hit) or '-'} | {entry['max_eccentricity_inner']:.2f} / "
              f"{entry['max_eccentricity_outer']:.2f} |")
        if entry["status"] == "ok" and not hit:
            clear.append(entry)
    ranked = sorted(clear, key=lambda e: -(e.get("sub3_onset_hz") or np.inf))
    print("\nclearance pairs whose Sub 2 band avoids the design modes, latest Sub 3 first:")
    for entry in ranked[:5]:
        p = entry["parameters"]
        onset = entry.get("sub3_onset_hz")
        print(f"  C_i {p[INNER] * 1e6:.2f} um, C_o {p[OUTER] * 1e6:.1f} um: Sub 3 "
              f"{'not reached' if onset is None else f'from {onset:.0f} Hz'}")
    (args.out / "clearances.json").write_text(json.dumps(
        {"housing_modes_hz": modes, "margin_hz": DEFAULT_MARGIN_HZ,
         "ranked": [e["parameters"] for e in ranked]}, indent=2))
    print(f"wrote {', '.join(map(str, figures))}, {args.out / 'summary.json'} and "
          f"{args.out / 'clearances.json'}")
    if client is not None:
        client.close()


if __name__ == "__main__":
    main()
