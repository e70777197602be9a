"""ROSS import: lateral damped natural frequencies of rj.modal_analysis equal ROSS's run_modal.

ROSS (ross-rotordynamics, the extra ``rotorjax[ross]``) is the independent computation:
its own element matrices, assembly and eigensolver, with 6 DOF per node (axial and
torsional modes are filtered out by their mode shapes)."""

import numpy as np
import pytest
import ross as rs  # the extra rotorjax[ross], part of the dev install

import rotorjax as rj

SPEEDS_HZ = (0.0, 3500.0)
N_COMPARED = 8
LATERAL = (0, 1, 3, 4)  # x, y, alpha, beta of ROSS's (x, y, z, alpha, beta, theta) per node


def ross_lateral_hz(rotor, speed_hz, n):
    """The lowest ``n`` lateral damped natural frequencies [Hz] of ROSS's run_modal."""
    # ROSS counts each mode's conjugate pair: 2 (n + 3) leaves room for axial / torsional modes
    modal = rotor.run_modal(speed=2 * np.pi * speed_hz, num_modes=2 * (n + 3), sparse=False)
    shapes = np.abs(modal.evectors[: rotor.ndof]) ** 2
    lateral = np.isin(np.arange(rotor.ndof) % 6, LATERAL)
    fraction = shapes[lateral].sum(axis=0) / shapes.sum(axis=0)
    wd = np.imag(modal.evalues)
    keep = (fraction > 0.5) & (wd > 0)
    found = np.sort(wd[keep]) / (2 * np.pi)
    assert found.size >= n
    return found[:n]


def stepped_compressor_rotor():
    """rotorjax's reference turbocharger rotor (stepped 7-11 mm shaft, 26 elements, two
    wheels) built in ROSS, on two damped linear journal bearings."""
    reference = rj.reference_rotor()
    shaft = reference.shaft
    steel = rs.Material(name="steel_ref", rho=float(shaft.material.rho),
                        E=float(shaft.material.E), G_s=float(shaft.material.G))
    lengths = np.diff(np.asarray(shaft.nodes))
    elements = [rs.ShaftElement(L=float(L), idl=0.0, odl=float(d), material=steel, n=k)
                for k, (L, d) in enumerate(zip(lengths, np.asarray(shaft.outer_diameters)))]
    disks = [rs.DiskElement(n=d.node, m=float(d.mass), Id=float(d.Id), Ip=float(d.Ip))
             for d in reference.disks]
    bearings = [rs.BearingElement(n=n, kxx=1e6, kyy=1.2e6, kxy=2e5, kyx=-2e5, cxx=30.0,
                                  cyy=40.0) for n in (10, 16)]
    return rs.Rotor(elements, disks, bearings)


@pytest.fixture(scope="module", params=["rotor_example", "stepped_compressor"])
def ross_rotor(request):
    return rs.rotor_example() if request.param == "rotor_example" else stepped_compressor_rotor()


@pytest.mark.parametrize("speed_hz", SPEEDS_HZ)
def test_lateral_frequencies_equal_ross(ross_rotor, speed_hz):
    rotor, supports = rj.from_ross(ross_rotor)
    assert rotor.shaft.n_elements == len(ross_rotor.shaft_elements)
    assert float(rotor.mass) == pytest.approx(float(ross_rotor.m), rel=1e-9)
    ours = np.asarray(rj.modal_analysis(rotor, speed_hz, supports).frequencies_hz)[:N_COMPARED]
    np.testing.assert_allclose(ours, ross_lateral_hz(ross_rotor, speed_hz, N_COMPARED),
                               rtol=1e-6)  # the issue asks 0.5 %; both are the same FE model


def test_the_imported_stepped_rotor_is_the_reference_rotor():
    rotor, supports = rj.from_ross(stepped_compressor_rotor())
    reference = rj.reference_rotor()
    np.testing.assert_allclose(rotor.shaft.nodes, reference.shaft.nodes, atol=1e-15)
    np.testing.assert_allclose(rotor.M, reference.M, rtol=1e-12, atol=1e-15)
    assert [s.node for s in supports] == [10, 16]
    assert float(supports[0].kxy) == 2e5 and float(supports[1].cyy) == 40.0


def test_what_has_no_counterpart_is_one_clear_error():
    steel = rs.Material(name="steel_err", rho=7810.0, E=211e9, G_s=81.2e9)

    def rotor(elements=None, bearings=None):
        elements = elements or [rs.ShaftElement(L=0.1, idl=0.0, odl=0.02, material=steel, n=k)
                                for k in range(2)]
        bearings = bearings or [rs.BearingElement(n=n, kxx=1e6, cxx=0.0) for n in (0, 2)]
        return rs.Rotor(elements, [], bearings)

    tapered = [rs.ShaftElement(L=0.1, idl=0.0, odl=0.02, odr=0.03, material=steel, n=0),
               rs.ShaftElement(L=0.1, idl=0.0, odl=0.02, material=steel, n=1)]
    with pytest.raises(rj.RossImportError, match="tapered"):
        rj.from_ross(rotor(elements=tapered))
    hutchinson = [rs.ShaftElement(L=0.1, idl=0.0, odl=0.02, material=steel, n=k,
                                  shear_method_calc="hutchinson") for k in range(2)]
    with pytest.raises(rj.RossImportError, match="Cowper"):
        rj.from_ross(rotor(elements=hutchinson))
    speed_dependent = [rs.BearingElement(n=0, kxx=[1e6, 2e6], cxx=[0.0, 0.0],
                                         frequency=[0.0, 1000.0]),
                       rs.BearingElement(n=2, kxx=1e6, cxx=0.0)]
    with pytest.raises(rj.RossImportError, match="depends on the speed"):
        rj.from_ross(rotor(bearings=speed_dependent))

