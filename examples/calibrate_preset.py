"""Calibrate a turbocharger model to whirl targets with the whirl-branch predictor.

    python examples/calibrate_preset.py --out results/calibration [--confirm]

Starts from the passenger-car preset as it was before its calibration (7 mm journal
elements, the previous release's model), fits the journal elements' equivalent
diameter and the outer film length (each within the range that
docs/calibration.md justifies) to the paper's Sub 2 frequency at 2170 Hz (917 Hz)
and Sub 3 onset (1890 Hz) with ``rj.calibrate_whirl`` (optax Adam, derivatives
through the harmonic-balance cycles), prints the fitted set and the predicted
values, writes ``calibration.json`` and ``calibration.png`` (loss and parameters over
the iterations). ``--confirm`` then runs the full 10 s run-up of the start and of the
fit (about 2.5 minutes each) and prints their summaries side by side: the predictor
approximates a run-up, so each candidate is confirmed this way.
"""

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import rotorjax as rj  # noqa: E402
from rotorjax.analysis.summary import runup_summary  # noqa: E402
from rotorjax.presets import (  # noqa: E402
    JOURNAL_ELEMENTS,
    PRE_CALIBRATION_JOURNAL_DIAMETER,
    PassengerCarFilms,
    passenger_car,
)

JOURNAL = rj.FitParameter(
    "journal elements' diameter", tuple(f"rotor.outer_diameters[{k}]" for k in JOURNAL_ELEMENTS),
    lower=0.98, upper=8.2 / 7.0,
    reason="equivalent bending diameter of the 7 mm land with its shoulders (7-11 mm)")
OUTER_LENGTH = rj.FitParameter(
    "outer film length", ("bearings.outer.length",), lower=5.0 / 5.9, upper=7.0 / 5.9,
    reason="ring width 5-7 mm for a 7 mm journal")
TARGETS = rj.WhirlTargets(sub2_frequency_hz=((2170.0, 917.0),), sub3_onset_hz=1890.0)
SUMMARY_KEYS = ("sub1_onset_hz", "sub1_to_sub2_hz", "sub3_onset_hz", "sub2_freq_at_630hz",
                "sub2_freq_at_2170hz", "max_eccentricity_inner", "ring_speed_ratio_at_1000hz")


def starting_model():
    """The preset before its calibration: 7 mm journal elements, L_o = 5.9 mm."""
    return passenger_car(PassengerCarFilms(outer_length=5.9e-3),
                         journal_diameter=PRE_CALIBRATION_JOURNAL_DIAMETER)


def _plot(cal, path):
    steps = np.arange(len(cal.history))
    fig, (ax_loss, ax_par) = plt.subplots(1, 2, figsize=(10, 3.8))
    ax_loss.semilogy(steps, [s.loss for s in cal.history], "o-")
    ax_loss.set(xlabel="Adam step", ylabel="loss (sum of squared relative errors)")
    for j, p in enumerate(cal.parameters):
        ax_par.plot(steps, [s.factors[j] for s in cal.history], "o-", label=p.name)
    ax_par.set(xlabel="Adam step", ylabel="factor on the start")
    ax_par.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _summary(model):
    result = rj.run_up(model, progress=False)
    summary = runup_summary(result)
    return {k: summary[k] for k in SUMMARY_KEYS}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/calibration"))
    parser.add_argument("--steps", type=int, default=120)
    parser.add_argument("--confirm", action="store_true",
                        help="full run-ups of the start and of the fit")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    start = starting_model()
    cal = rj.calibrate_whirl(start, (JOURNAL, OUTER_LENGTH), TARGETS, steps=args.steps,
                             learning_rate=0.2, decay=0.99, tolerance=1e-6)
    print(cal.table())
    best = cal.best
    print("predicted:", {k: np.round(np.asarray(v), 2).tolist() for k, v in best.values.items()})
    record = {"parameters": [p.name for p in cal.parameters], "factors": cal.factors.tolist(),
              "values": cal.values.tolist(), "loss": best.loss, "steps": len(cal.history),
              "wall_time_s": cal.wall_time_s,
              "predicted": {k: np.asarray(v).tolist() for k, v in best.values.items()}}
    if args.confirm:
        record["runup_start"] = _summary(start)
        record["runup_fitted"] = _summary(cal.model)
        for key in SUMMARY_KEYS:
            start_value, fitted_value = record["runup_start"][key], record["runup_fitted"][key]
            print(f"{key:28s} {start_value!s:>22} {fitted_value!s:>22}")
    (args.out / "calibration.json").write_text(json.dumps(record, indent=2))
    _plot(cal, args.out / "calibration.png")
    print(f"wrote {args.out / 'calibration.json'} and {args.out / 'calibration.png'}")


if __name__ == "__main__":
    main()
