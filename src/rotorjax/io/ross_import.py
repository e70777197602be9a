"""Import a rotor from ROSS (``ross-rotordynamics``, the optional extra ``rotorjax[ross]``).

``rotor, supports = from_ross(ross_rotor)`` maps a ``ross.Rotor`` onto rotorjax's
lateral model: its shaft elements (lengths, inner and outer diameters, material E, G and
rho) onto one :class:`rotorjax.Shaft` of Timoshenko elements, its disks
(``DiskElement``: mass, Ip, Id) onto :class:`rotorjax.Disk`, and its linear bearings and
seals (``BearingElement``, ``SealElement`` with constant coefficients) onto
:class:`rotorjax.LinearBearing` supports. Both programs build the shaft elements of
Nelson (1980) with shear deformation, rotary inertia and gyroscopic moments, and
rotorjax's shear coefficient is Cowper's (1966), ROSS's default ``shear_method_calc``.
ROSS's 6 DOF per node include the axial and torsional motion, which rotorjax leaves out;
the lateral modes are the same.

What has no counterpart in rotorjax is refused with one :class:`RossImportError` line:
tapered elements, elements with their shear deformation, rotary inertia or gyroscopic
moments switched off, another shear coefficient, several materials, element damping
(``alpha``, ``beta``), elements that do not chain node to node, speed-dependent bearing
coefficients, bearing masses, bearings linked to support nodes, point masses.
"""

import numpy as np

from rotorjax.model.disk import Disk
from rotorjax.model.linear_bearing import LinearBearing
from rotorjax.model.materials import Material
from rotorjax.model.rotor import Rotor
from rotorjax.model.shaft import Shaft

BEARING_COEFFICIENTS = ("kxx", "kyy", "kxy", "kyx", "cxx", "cyy", "cxy", "cyx")
BEARING_MASSES = ("mxx", "myy", "mxy", "myx")
SUPPORTED_BEARINGS = ("BearingElement", "SealElement")
RELATIVE_TOLERANCE = 1e-12


class RossImportError(ValueError):
    """A ROSS rotor with something rotorjax cannot represent (one line, naming it)."""


def _same(a, b) -> bool:
    return bool(np.isclose(float(a), float(b), rtol=RELATIVE_TOLERANCE, atol=0.0))


def _shaft(elements) -> Shaft:
    if not elements:
        raise RossImportError("ross rotor: no shaft elements")
    elements = sorted(elements, key=lambda e: e.n)
    first = elements[0].material
    for k, e in enumerate(elements):
        tag = getattr(e, "tag", f"element {e.n}")
        if e.n != elements[0].n + k:
            raise RossImportError(f"ross shaft element {tag!r}: elements must chain node to "
                                  "node (one per node, no parallel or missing elements)")
        if not (_same(e.idl, e.idr) and _same(e.odl, e.odr)):
            raise RossImportError(f"ross shaft element {tag!r}: tapered (idl/odl {e.idl}/"
                                  f"{e.odl} to idr/odr {e.idr}/{e.odr}): rotorjax elements are "
                                  "cylindrical; split it into cylindrical elements")
        for flag in ("shear_effects", "rotary_inertia", "gyroscopic"):
            if not getattr(e, flag, True):
                raise RossImportError(f"ross shaft element {tag!r}: {flag}=False; rotorjax "
                                      "always includes shear, rotary inertia and gyroscopics")
        method = getattr(e, "shear_method_calc", "cowper")
        if method != "cowper":
            raise RossImportError(f"ross shaft element {tag!r}: shear_method_calc={method!r}; "
                                  "rotorjax uses Cowper's shear coefficient ('cowper')")
        if float(getattr(e, "alpha", 0.0)) != 0.0 or float(getattr(e, "beta", 0.0)) != 0.0:
            raise RossImportError(f"ross shaft element {tag!r}: element damping alpha/beta "
                                  "has no counterpart (use Rotor.damping_alpha / beta)")
        if not all(_same(getattr(e.material, p), getattr(first, p)) for p in ("E", "G_s", "rho")):
            raise RossImportError(f"ross shaft element {tag!r}: material {e.material.name!r} "
                                  f"differs from {first.name!r}; rotorjax shafts have one "
                                  "material")
    lengths = np.array([float(e.L) for e in elements])
    nodes = np.concatenate([[0.0], np.cumsum(lengths)])
    material = Material(E=float(first.E), G=float(first.G_s), rho=float(first.rho))
    return Shaft(nodes=nodes, outer_diameters=[float(e.odl) for e in elements],
                 inner_diameters=[float(e.idl) for e in elements], material=material), \
        elements[0].n


def _constant(bearing, name, tag):
    values = np.atleast_1d(np.asarray(getattr(bearing, name, 0.0), dtype=float))
    if values.size > 1 and not np.allclose(values, values[0], rtol=RELATIVE_TOLERANCE):
        raise RossImportError(f"ross bearing {tag!r}: {name} depends on the speed "
                              f"({values.size} values); rotorjax's LinearBearing is constant "
                              "(evaluate it at one speed first)")
    return float(values[0])


def _bearing(bearing, offset) -> LinearBearing:
    tag = getattr(bearing, "tag", f"bearing {bearing.n}")
    kind = type(bearing).__name__
    if kind not in SUPPORTED_BEARINGS:
        raise RossImportError(f"ross bearing {tag!r}: {kind} has no counterpart in rotorjax "
                              f"(only {', '.join(SUPPORTED_BEARINGS)} with constant "
                              "coefficients)")
    if getattr(bearing, "n_link", None) is not None:
        raise RossImportError(f"ross bearing {tag!r}: linked to node {bearing.n_link}; "
                              "rotorjax supports act between a shaft node and the ground")
    for name in BEARING_MASSES:
        if hasattr(bearing, name) and _constant(bearing, name, tag) != 0.0:
            raise RossImportError(f"ross bearing {tag!r}: {name} (bearing mass) has no "
                                  "counterpart in LinearBearing")
    values = {name: _constant(bearing, name, tag) for name in BEARING_COEFFICIENTS}
    return LinearBearing(node=int(bearing.n) - offset, **values)


def from_ross(ross_rotor) -> tuple[Rotor, list[LinearBearing]]:
    """``(rotor, supports)`` of a ``ross.Rotor`` (see the module docstring).

    Node ``k`` of rotorjax is ROSS's node ``k`` (counted from the first shaft element's
    left node). Raises :class:`RossImportError` for what has no counterpart.
    """
    if getattr(ross_rotor, "point_mass_elements", None):
        raise RossImportError("ross rotor: point mass elements (support nodes) have no "
                              "counterpart; rotorjax supports act on the shaft directly")
    shaft, offset = _shaft(list(ross_rotor.shaft_elements))
    disks = []
    for disk in ross_rotor.disk_elements:
        if not 0 <= int(disk.n) - offset < shaft.n_nodes:
            raise RossImportError(f"ross disk {disk.tag!r}: node {disk.n} is not on the shaft")
        disks.append(Disk(node=int(disk.n) - offset, mass=float(disk.m), Ip=float(disk.Ip),
                          Id=float(disk.Id)))
    supports = [_bearing(b, offset) for b in ross_rotor.bearing_elements]
    for support in supports:
        if not 0 <= support.node < shaft.n_nodes:
            raise RossImportError(f"ross bearing at node {support.node + offset}: not on the "
                                  "shaft")
    return Rotor(shaft=shaft, disks=disks), supports
