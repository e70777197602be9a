"""Housing resonance peaks on a synthetic run-up response."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from rotorjax.analysis.resonance import classify_order, find_housing_resonances
from rotorjax.dynamics.housing_response import HousingResponse

FS, DURATION, TOP = 20_000.0, 4.0, 2000.0  # run-up 0 -> 2000 Hz in 4 s
MODES_HZ = (371.0, 526.0, 917.0)
NAMES = ("Mode-in I", "Mode-in II", "Mode-out I")
C_O = 30e-6
SUB2_ORDER = 0.55


def resonance(f, f_mode, peak, width=15.0):
    return peak / np.sqrt(1.0 + ((f - f_mode) / width) ** 2)


@pytest.fixture(scope="module")
def response():
    t = np.arange(int(FS * DURATION)) / FS
    speed = TOP * t / DURATION
    phase_1x = 2 * np.pi * 0.5 * TOP / DURATION * t**2
    phase_sub = SUB2_ORDER * phase_1x
    f_sub = SUB2_ORDER * speed
    # 1x meets Mode-in I at 371 Hz; Sub 2 (0.55 x speed) meets Mode-out I at 1667 Hz.
    a_1x = 0.002 + resonance(speed, MODES_HZ[0], 0.03)
    a_sub = 0.004 * (speed > 300) + resonance(f_sub, MODES_HZ[2], 0.05)
    x = C_O * (a_1x * np.cos(phase_1x) + a_sub * np.cos(phase_sub))
    y = C_O * (a_1x * np.sin(phase_1x) + a_sub * np.sin(phase_sub))
    shell = np.stack([np.stack([x, y], 1), 0.3 * np.stack([x, y], 1)], axis=1)
    return HousingResponse(
        time=jnp.asarray(t), shell_disp=jnp.asarray(shell), probe_disp=jnp.zeros((t.size, 1, 3)),
        clearance_outer=jnp.array([C_O, C_O]), speed_hz=jnp.asarray(speed),
        bearing_names=("compressor", "turbine"), probe_names=("compressor",),
    )


def test_finds_the_1x_and_sub2_resonances(response):
    speeds = np.linspace(0, TOP, 50)
    found = find_housing_resonances(
        response, MODES_HZ, mode_names=NAMES,
        subsync_tracks={"Sub 1": (speeds, 0.3 * speeds), "Sub 2": (speeds, SUB2_ORDER * speeds)},
    )
    assert found.order == ("1x", "Sub 2")
    assert found.mode_name == ("Mode-in I", "Mode-out I")
    np.testing.assert_allclose(found.speed_hz, [371.0, 917.0 / SUB2_ORDER], rtol=0.02)
    np.testing.assert_allclose(found.frequency_hz, [371.0, 917.0], rtol=0.01)
    # amplitudes in units of C_o (peak + background of that line)
    np.testing.assert_allclose(found.amplitude, [0.032, 0.054], rtol=0.1)
    # shell deformation: both lines add up at worst, |x + i y| <= a_1x + a_sub
    assert 100 * 0.05 < found.shell_deformation_percent[1, 0] < 100 * 0.062
    np.testing.assert_allclose(found.shell_deformation_percent[:, 1],
                               0.3 * found.shell_deformation_percent[:, 0], rtol=1e-6)
    assert np.all(found.background_percent < 1.0)
    rows = found.table()
    assert rows[1]["order"] == "Sub 2" and rows[1]["mode"] == "Mode-out I"


def test_without_tracks_the_subsynchronous_peak_is_unknown(response):
    found = find_housing_resonances(response, MODES_HZ)
    assert found.order == ("1x", "?") and found.mode_name == ("mode 0", "mode 2")


def test_classify_order():
    tracks = {"Sub 3": (np.array([0.0, 3000.0]), np.array([0.0, 300.0]))}
    assert classify_order(1001.0, 1000.0, tracks) == "1x"
    assert classify_order(101.0, 1000.0, tracks) == "Sub 3"
    assert classify_order(400.0, 1000.0, tracks) == "?"
    assert classify_order(400.0, 4000.0, tracks) == "?"  # outside the track: NaN


def test_needs_the_rotor_speed(response):
    no_speed = eqx.tree_at(lambda r: r.speed_hz, response, None, is_leaf=lambda x: x is None)
    with pytest.raises(ValueError, match="speed_hz"):
        find_housing_resonances(no_speed, MODES_HZ)


def test_a_weak_line_resonance_under_a_dominant_whirl_is_found():
    """1x x Mode-out I (0.01 C_o) while a stronger Sub 2 line (0.04 C_o) dominates."""
    t = np.arange(int(FS * DURATION)) / FS
    speed = TOP * t / DURATION
    phase_1x = 2 * np.pi * 0.5 * TOP / DURATION * t**2
    a_1x = 0.001 + resonance(speed, MODES_HZ[2], 0.01)
    a_sub = 0.04 * (speed > 300)
    z = C_O * (a_1x * np.exp(1j * phase_1x) + a_sub * np.exp(1j * SUB2_ORDER * phase_1x))
    shell = np.stack([np.stack([z.real, z.imag], 1)] * 2, axis=1)
    response = HousingResponse(
        time=jnp.asarray(t), shell_disp=jnp.asarray(shell), probe_disp=jnp.zeros((t.size, 0, 3)),
        clearance_outer=jnp.array([C_O, C_O]), speed_hz=jnp.asarray(speed),
        bearing_names=("compressor", "turbine"), probe_names=(),
    )
    speeds = np.linspace(0, TOP, 50)
    found = find_housing_resonances(response, MODES_HZ, mode_names=NAMES,
                                    subsync_tracks={"Sub 2": (speeds, SUB2_ORDER * speeds)})
    weak = [k for k, (o, m) in enumerate(zip(found.order, found.mode_name))
            if (o, m) == ("1x", "Mode-out I")]
    assert len(weak) == 1
    np.testing.assert_allclose(found.speed_hz[weak[0]], MODES_HZ[2], rtol=0.02)
    np.testing.assert_allclose(found.amplitude[weak[0]], 0.011, rtol=0.15)
    # the flat Sub 2 line meets no mode: it is no resonance
    assert "Sub 2" not in found.order
