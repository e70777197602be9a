"""A Jeffcott rotor from its matrices in one floating ring bearing (issue 16's reference).

The system (``rotorjax.presets.jeffcott_floating_ring``): disk 3 kg and journal 0.01 kg
joined by a shaft of 1e7 N/m with a damper of 0.01 sqrt(k m_disk) = 54.8 N s/m in
parallel, 3e-5 kg m unbalance on the disk, gravity on journal, disk and ring, and one
full-floating ring bearing standing for the rotor's two (viscosities doubled). The rotor
is given as matrices::

    rotor = rj.Rotor.from_matrices(M, K, C=C, dof_names=("x0", "y0", "x1", "y1"),
                                   unbalances=[rj.Unbalance(node=1, mass_radius=3e-5)])

and run up 0 -> 2000 Hz in 10 s (Rodas5P, rtol 1e-6, atol 1e-8; about 1.5 minutes on
one CPU core). The script prints the table of issue 16 (ring speed ratio, mean
eccentricities, inner-film whirl from a 68 ms Hann STFT, its amplitude, the whirl end)
next to the independent code's numbers (``rotorjax.presets.JEFFCOTT_REFERENCE``).

Usage::

    python examples/jeffcott_floating_ring.py [--out jeffcott] [--t-end 10]

``--out`` writes ``runup.h5`` and the journal waterfall ``waterfall.png`` there.
"""

import argparse
from pathlib import Path

import rotorjax as rj
from rotorjax.analysis.operating_points import TABLE_HEADER, operating_points
from rotorjax.presets import (
    JEFFCOTT_REFERENCE,
    JEFFCOTT_REFERENCE_WHIRL_END_HZ,
    JEFFCOTT_RUN_UP,
    JEFFCOTT_WINDOW_S,
    jeffcott_floating_ring,
)

SPEEDS_HZ = (150.0, 300.0, 450.0, 600.0, 800.0, 1000.0, 1500.0, 1900.0)


def reference_table() -> str:
    """The issue's numbers as a Markdown table."""
    lines = list(TABLE_HEADER)
    for speed, (ratio, ecc_i, ecc_o, whirl, amp) in JEFFCOTT_REFERENCE.items():
        whirl_text = "-" if whirl is None else f"{whirl:g} Hz ({whirl / speed:.2f}x)"
        amp_text = "-" if amp is None else f"{amp:g}"
        lines.append(f"| {speed:g} Hz | {ratio:.3f} | {ecc_i:.2f} | {ecc_o:.2f} | {whirl_text} | "
                     f"{amp_text} |")
    lines.append("| 1000-1900 Hz | 0.145 | 0.02-0.03 | 0.02-0.03 | - | - |")
    lines.append(f"\nInner-film whirl ends at ~{JEFFCOTT_REFERENCE_WHIRL_END_HZ:g} Hz.")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=None, help="folder for runup.h5, waterfall.png")
    parser.add_argument("--t-end", type=float, default=JEFFCOTT_RUN_UP[2],
                        help="stop the run-up early [s] (the table keeps the speeds reached)")
    args = parser.parse_args(argv)

    model = jeffcott_floating_ring()
    profile = rj.LinearRamp(*JEFFCOTT_RUN_UP)
    out = None
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        out = args.out / "runup.h5"
    result = rj.run_up(model, profile, t_end=args.t_end, out=out)
    if result.status != "ok":
        raise SystemExit(f"run-up stopped: {result.status}")
    top = float(result.data["speed_hz"].max())
    start_hz, end_hz, duration = JEFFCOTT_RUN_UP
    half_window_hz = 0.5 * JEFFCOTT_WINDOW_S * (end_hz - start_hz) / duration
    reached = [s for s in SPEEDS_HZ if s + half_window_hz <= top]
    points = operating_points(result, reached, window_s=JEFFCOTT_WINDOW_S)
    print("rotorjax:\n" + points.table())
    print("\nissue 16 (independent code):\n" + reference_table())
    if args.out is not None:
        rj.waterfall(result, "journal_disp", window_s=JEFFCOTT_WINDOW_S).plot_top(
            args.out / "waterfall.png", freq_range_hz=(-500.0, 2100.0), scale=1e6, unit="um")
    return points


if __name__ == "__main__":
    main()
