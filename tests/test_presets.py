import numpy as np
import pytest

import rotorjax as rj


def test_reference_rotor_matches_the_parameter_set():
    rotor = rj.reference_rotor()
    nodes = rj.REFERENCE_ROTOR_NODES
    z_mm = np.asarray(rotor.shaft.nodes) * 1e3
    assert rotor.shaft.n_elements == 26 and z_mm[-1] == pytest.approx(130.0)
    positions = [z_mm[nodes.compressor], z_mm[nodes.compressor_bearing],
                 z_mm[nodes.turbine_bearing], z_mm[nodes.turbine]]
    np.testing.assert_allclose(positions, [15.0, 50.0, 80.0, 110.0], atol=1e-9)
    compressor, turbine = rotor.disks
    assert (compressor.node, turbine.node) == (nodes.compressor, nodes.turbine)
    assert float(compressor.mass) == 0.035 and float(turbine.mass) == 0.095
    assert float(rotor.shaft.mass) == pytest.approx(0.070, abs=0.005)
    assert float(rotor.mass) == pytest.approx(0.200, abs=0.005)
    d = np.asarray(rotor.shaft.outer_diameters)
    # the journal elements at both bearings have the fitted equivalent diameter; the
    # film land keeps 7 mm (inner film radius 3.5 mm)
    from rotorjax.presets import JOURNAL_DIAMETER, JOURNAL_ELEMENTS, PASSENGER_CAR_FILMS

    assert JOURNAL_ELEMENTS == (nodes.compressor_bearing - 1, nodes.compressor_bearing,
                                nodes.turbine_bearing - 1, nodes.turbine_bearing)
    np.testing.assert_allclose(d[list(JOURNAL_ELEMENTS)], JOURNAL_DIAMETER)
    assert PASSENGER_CAR_FILMS.inner_radius == pytest.approx(3.5e-3)
    assert 7e-3 <= JOURNAL_DIAMETER <= 8.2e-3  # the range docs/calibration.md justifies
    others = np.delete(d, list(JOURNAL_ELEMENTS))
    assert others.min() == pytest.approx(7e-3) and others.max() == pytest.approx(11e-3)
    np.testing.assert_allclose(np.asarray(rj.reference_rotor(7e-3).shaft.outer_diameters)[
        list(JOURNAL_ELEMENTS)], 7e-3)
    assert [u.node for u in rotor.unbalances] == [nodes.compressor, nodes.turbine]
    assert all(float(u.mass_radius) == pytest.approx(1e-7) for u in rotor.unbalances)


def test_wheel_inertias():
    from rotorjax.presets import wheel_inertias

    Ip, Id = wheel_inertias(0.035, 0.040, 0.020)
    assert Ip == pytest.approx(0.45 * 0.035 * 0.02**2)
    assert Id == pytest.approx(Ip / 2 + 0.035 * 0.02**2 / 12)
    # thin uniform disk limit: Ip = m R^2 / 2, Id = Ip / 2
    assert wheel_inertias(1.0, 2.0, 0.0, shape_factor=0.5) == pytest.approx((0.5, 0.25))
