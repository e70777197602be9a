"""Design study: shift the housing eigenfrequencies out of the Sub 2 band (paper Sec. 4).

The seed paper concludes that the Sub 2 whirl, magnified by housing modes inside the
band of frequencies it sweeps over the run-up (the "constant tone"), is what the
housing design must avoid. This script demonstrates it with gradients:

1. load a rigid-shell run-up (``rotorjax run-up --preset passenger-car --out results``
   writes ``results/runup.h5``) and find the Sub 2 band with
   ``rotorjax.classify_subsynchronous``;
2. optimise the preset housing (``rotorjax.analysis.design.optimise_housing``: Adam on
   log design parameters, gradients through the beam-frame assembly and the eigen
   solver) so that Mode-in I and Mode-out I leave the band widened by a margin. The
   band to clear spans ``--regimes`` (default Sub 2 and Sub 3): a mode pushed below
   the Sub 2 band, the nearer side for Mode-in I, lands in the band of Sub 3 (the
   outer-film whirl) and is excited there instead; ``--regimes sub2`` shows that;
3. re-simulate the decoupled housing response of the original and of the optimised
   housing, both driven by the SAME recorded bearing-shell forces, and compare the
   resonance peaks (``rotorjax.find_housing_resonances``) and the shell response along
   the Sub 2 line.

Usage::

    python examples/optimise_housing.py --runup results/runup.h5 --out results/design

Writes ``design.json`` (band, parameters, eigenfrequencies, masses, peaks before and
after) and ``design.png`` (optimisation history; Sub 2 line amplitude and shell
deformation over rotor speed, before and after) to ``--out``.
"""

import argparse
import json
from pathlib import Path

import numpy as np

import rotorjax as rj
from rotorjax.analysis.design import (
    DEFAULT_MARGIN_HZ,
    DESIGN_MODES,
    DESIGN_PARAMETERS,
    excitation_band,
    line_amplitude,
    optimise_housing,
    sub2_band,
)
from rotorjax.analysis.housing_summary import housing_analysis
from rotorjax.analysis.subsync import REGIMES
from rotorjax.model.housing_frame import housing_frame_mass

N_MODES_SHOWN = 6
PLOT_EVERY = 20  # samples between plotted points of the 70 kHz response


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runup", type=Path, default=Path("results/runup.h5"),
                        help="rigid-shell run-up result (HDF5)")
    parser.add_argument("--out", type=Path, default=Path("results/design"))
    parser.add_argument("--names", nargs="+", default=list(DESIGN_PARAMETERS),
                        help="HousingFrameParams fields to optimise")
    parser.add_argument("--modes", nargs="+", default=list(DESIGN_MODES),
                        help="housing modes to move out of the band (labels)")
    parser.add_argument("--regimes", nargs="+", default=["sub2", "sub3"],
                        help="whirl regimes whose frequency span the modes must clear")
    parser.add_argument("--margin-hz", type=float, default=DEFAULT_MARGIN_HZ)
    parser.add_argument("--percentiles", type=float, nargs=2, default=(0.0, 100.0),
                        help="percentiles of each regime's frequencies spanning its band")
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--learning-rate", type=float, default=0.02)
    parser.add_argument("--no-progress", action="store_true")
    return parser.parse_args(argv)


def mode_rows(housing, band):
    modal = rj.modal_analysis(housing)
    labels = rj.label_housing_modes(housing, modal)
    low, high = band
    return [{"mode": row["mode"], "name": row["name"], "direction": row["direction"],
                     "frequency_hz": row["frequency_hz"],
                     "in_band": bool(low <= row["frequency_hz"] <= high)}
                    for row in labels.table(N_MODES_SHOWN)]


def print_modes(before, after, band, followed):
    """Eigenfrequency table; ``followed``: {mode index after: followed mode's name}.

    The labels number the bending modes of each phase by frequency, so a mode that
    rose past another is renamed: the "followed" column names the original mode.
    """
    print(f"\nHousing eigenfrequencies ('in': inside the band to clear, {band[0]:.0f}-"
          f"{band[1]:.0f} Hz; dir: direction of the section motion)")
    print(f"{'mode':>4}  {'before':<11} {'dir':>3} {'f [Hz]':>7} {'band':>4}   {'after':<11} "
          f"{'dir':>3} {'f [Hz]':>7} {'band':>4}  followed")
    for b, a in zip(before, after):
        print(f"{b['mode']:>4}  {b['name']:<11} {b['direction']:>3} {b['frequency_hz']:7.1f} "
              f"{'in' if b['in_band'] else '-':>4}   {a['name']:<11} {a['direction']:>3} "
              f"{a['frequency_hz']:7.1f} {'in' if a['in_band'] else '-':>4}  "
              f"{followed.get(a['mode'], '')}")


def print_peaks(title, table):
    print(f"\nResonance peaks, {title} (compressor shell x)")
    print(f"{'speed [Hz]':>10} {'order':>6} {'f [Hz]':>7} {'mode':<11} {'ampl [C_o]':>10} "
          f"{'shell def. [% C_o] c / t':>25}")
    for row in table:
        deformation = row["shell_deformation_percent"]
        print(f"{row['speed_hz']:10.0f} {row['order']:>6} {row['frequency_hz']:7.0f} "
              f"{row['mode']:<11} {row['amplitude_C_o']:10.4f} "
              f"{deformation['compressor']:12.2f} / {deformation['turbine']:.2f}")


def sub2_peak_amplitude(table):
    amplitudes = [row["amplitude_C_o"] for row in table if row["order"] == "Sub 2"]
    return max(amplitudes) if amplitudes else 0.0


def plot(path, design, cases, band):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 9.0), layout="constrained")
    history, line, deformation = fig.subplots(3, 1)
    design.plot(history)
    history.set_title("(a) followed eigenfrequencies during the optimisation")
    for (label, case), colour in zip(cases.items(), ("C0", "C3")):
        for regime, style in (("sub2", "-"), ("sub3", ":")):
            speed, amplitude = case[f"{regime}_line"]
            line.plot(speed, amplitude, style, color=colour, label=f"{label}, Sub {regime[-1]}")
        response = case["response"]
        deformation.plot(np.asarray(response.speed_hz)[::PLOT_EVERY],
                         np.asarray(response.shell_deformation_percent)[::PLOT_EVERY, 0],
                         lw=0.5, color=colour, label=label)
    line.set_xlabel("rotor speed [Hz]")
    line.set_ylabel("compressor shell x on the line [C_o]")
    line.set_title(f"(b) shell response along the Sub 2 line ({band[0]:.0f}-{band[1]:.0f} Hz) "
                   "and the Sub 3 line")
    line.legend()
    deformation.set_xlabel("rotor speed [Hz]")
    deformation.set_ylabel("compressor shell deformation [% C_o]")
    deformation.set_title("(c) decoupled housing response to the same recorded shell forces")
    deformation.legend()
    fig.savefig(path, dpi=150)


def main(argv=None):
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    result = rj.RunUpResult.load(args.runup)
    subsync = rj.classify_subsynchronous(result)
    percentiles = tuple(args.percentiles)
    for regime in REGIMES:
        if not subsync.intervals(regime):
            print(f"{regime}: absent")
            continue
        runs = ", ".join(f"{a:.0f}-{b:.0f}" for a, b in subsync.intervals(regime))
        low, high = excitation_band(subsync, (regime,), percentiles=percentiles)
        print(f"{regime}: whirl {low:6.1f}-{high:6.1f} Hz at rotor speeds {runs} Hz")
    sub2 = sub2_band(subsync, percentiles=percentiles)
    band = excitation_band(subsync, tuple(args.regimes), percentiles=percentiles)
    print(f"band to clear ({' + '.join(args.regimes)}): {band[0]:.1f}-{band[1]:.1f} Hz, "
          f"margin {args.margin_hz:g} Hz")

    design = optimise_housing(rj.HousingFrameParams(), band, names=tuple(args.names),
                              modes=tuple(args.modes), margin_hz=args.margin_hz,
                              steps=args.steps, learning_rate=args.learning_rate,
                              progress=not args.no_progress)
    print("\nDesign parameters [SI]")
    for row in design.parameter_table():
        print(f"  {row['name']:<18} {row['before']:.5g} -> {row['after']:.5g} "
              f"(x {row['ratio']:.3f})")
    print("\nFollowed modes")
    for row in design.table():
        print(f"  {row['mode']:<11} {row['before_hz']:7.1f} -> {row['after_hz']:7.1f} Hz "
              f"(sent {row['side']} the band; cleared: {row['cleared']})")

    cases, modes = {}, {}
    for label, params in (("original", design.initial_params), ("optimised", design.params)):
        housing = rj.build_housing_frame(params)
        modes[label] = mode_rows(housing, band)
        response, _, resonances = housing_analysis(result, housing, rj.reduce_housing(housing),
                                                   subsync, "decoupled")
        cases[label] = {"response": response, "peaks": resonances.table(),
                        "sub2_line": line_amplitude(response, subsync, "sub2"),
                        "sub3_line": line_amplitude(response, subsync, "sub3"),
                        "mass_kg": float(housing_frame_mass(params))}
    followed = {row["index_after"]: row["mode"] for row in design.table()}
    print_modes(modes["original"], modes["optimised"], band, followed)
    print(f"\nHousing mass: {cases['original']['mass_kg']:.3f} kg -> "
          f"{cases['optimised']['mass_kg']:.3f} kg")
    for label, case in cases.items():
        print_peaks(label, case["peaks"])
    summary = {"runup": str(args.runup), "sub2_band_hz": sub2, "regimes": args.regimes,
               "band_hz": band, "margin_hz": args.margin_hz,
               "parameters": design.parameter_table(), "tracked_modes": design.table(),
               "steps": args.steps, "final_loss": float(design.loss[-1])}
    print("\nSubsynchronous excitation of the housing  original  optimised")
    for label, case in cases.items():
        amplitude, sub3 = case["sub2_line"][1], case["sub3_line"][1]
        case_summary = {
            "mass_kg": case["mass_kg"],
            "modes": modes[label],
            "resonance_peaks": case["peaks"],
            "max_sub2_peak_C_o": sub2_peak_amplitude(case["peaks"]),
            "max_sub2_line_C_o": float(np.nanmax(amplitude)),
            "mean_sub2_line_C_o": float(np.nanmean(amplitude)),
            "max_sub3_line_C_o": float(np.nanmax(sub3)),
            "max_shell_deformation_percent": float(
                np.max(np.asarray(case["response"].shell_deformation_percent))),
        }
        summary[label] = case_summary
    for key, text in (("max_sub2_peak_C_o", "largest Sub 2 resonance peak [C_o]"),
                      ("max_sub2_line_C_o", "largest shell x on the Sub 2 line [C_o]"),
                      ("mean_sub2_line_C_o", "mean shell x on the Sub 2 line [C_o]"),
                      ("max_sub3_line_C_o", "largest shell x on the Sub 3 line [C_o]"),
                      ("max_shell_deformation_percent", "largest shell deformation [% C_o]")):
        print(f"  {text:<40} {summary['original'][key]:8.4f} {summary['optimised'][key]:10.4f}")
    (args.out / "design.json").write_text(json.dumps(summary, indent=2))
    plot(args.out / "design.png", design, cases, sub2)
    print(f"\nwrote {args.out / 'design.json'} and {args.out / 'design.png'}")


if __name__ == "__main__":
    main()
