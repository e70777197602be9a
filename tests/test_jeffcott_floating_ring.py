"""Issue 16's cross-check: a Jeffcott rotor from matrices in one floating ring bearing,
run up 0 -> 2000 Hz in 10 s, against the table of an independent transient code (SciPy
LSODA, short-bearing films; ``rotorjax.presets.JEFFCOTT_REFERENCE``).

The run is the issue's ramp, stopped at 5.1 s (1020 Hz): every compared speed and the
whirl end (~932 Hz) lie below, and an implicit solve up to 5.1 s is the same as the
first 5.1 s of the full run (each 0.1 s segment starts the controller afresh). It costs
about half the full run (the whirl between 400 and 930 Hz takes the most steps): 36 s
including compilation on a shared 2-core machine, the full 10 s about 75-90 s.

Tolerance: 2 % of the table's value, plus half a unit of its last printed digit (the
table gives 0.22, 0.33, ...: a reference value of 0.2150 prints as 0.22).
"""

import numpy as np
import pytest

import rotorjax as rj
from rotorjax.analysis.operating_points import operating_points
from rotorjax.presets import (
    JEFFCOTT_REFERENCE,
    JEFFCOTT_REFERENCE_WHIRL_END_HZ,
    JEFFCOTT_RUN_UP,
    JEFFCOTT_WINDOW_S,
    jeffcott_floating_ring,
)

T_END = 5.1
DECIMALS = {"ring speed ratio": 3, "mean inner ecc.": 2, "mean outer ecc.": 2, "whirl [Hz]": 0,
            "amplitude [C_i]": 3}


def _within(ours, reference, decimals, rel=0.02):
    return abs(ours - reference) <= rel * abs(reference) + 0.5 * 10.0**-decimals


@pytest.fixture(scope="module")
def points():
    result = rj.run_up(jeffcott_floating_ring(), rj.LinearRamp(*JEFFCOTT_RUN_UP), t_end=T_END,
                       progress=False)
    assert result.status == "ok"
    return operating_points(result, [*JEFFCOTT_REFERENCE, 1000.0], window_s=JEFFCOTT_WINDOW_S)


@pytest.mark.slow
def test_jeffcott_floating_ring_reproduces_the_independent_table(points):
    failures = []
    for k, (speed, reference) in enumerate(JEFFCOTT_REFERENCE.items()):
        ours = (points.ring_speed_ratio[k], points.eccentricity_inner[k],
                points.eccentricity_outer[k], points.whirl_hz[k], points.whirl_amplitude[k])
        for (name, decimals), mine, theirs in zip(DECIMALS.items(), ours, reference):
            if theirs is None:  # no inner-film whirl at 150 and 300 Hz
                if not np.isnan(mine):
                    failures.append(f"{speed:g} Hz {name}: {mine:.4g}, expected none")
            elif not _within(mine, theirs, decimals):
                failures.append(f"{speed:g} Hz {name}: {mine:.4g}, reference {theirs}")
    assert not failures, "\n" + "\n".join(failures) + "\n" + points.table()
    end = points.whirl_end_hz
    assert end is not None and end == pytest.approx(JEFFCOTT_REFERENCE_WHIRL_END_HZ, rel=0.03)
    # 1000 Hz: the whirl has ended, ring speed ratio 0.145, eccentricities 0.02-0.03
    assert np.isnan(points.whirl_hz[-1])
    assert _within(points.ring_speed_ratio[-1], 0.145, 3)
    for ecc in (points.eccentricity_inner[-1], points.eccentricity_outer[-1]):
        assert 0.02 - 0.005 <= ecc <= 0.03 + 0.005
