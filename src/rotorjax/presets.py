"""Ready-made models.

``reference_rotor``: a small passenger-car turbocharger rotor, 0.20 kg and 130 mm long,
with the masses and positions of the project's starting parameter set (compressor
wheel 35 g at 15 mm, journals at 50 and 80 mm, turbine wheel 95 g at 110 mm, shaft
about 70 g, z from the compressor nose).
"""

from typing import NamedTuple

import numpy as np

from rotorjax.model.disk import Disk, Unbalance
from rotorjax.model.materials import Material
from rotorjax.model.rotor import Rotor
from rotorjax.model.shaft import Shaft
from rotorjax.model.turbocharger import GRAVITY


class ReferenceRotorNodes(NamedTuple):
    """Node indices of the wheels and journals of ``reference_rotor``."""

    compressor: int
    compressor_bearing: int
    turbine_bearing: int
    turbine: int


REFERENCE_ROTOR_NODES = ReferenceRotorNodes(compressor=3, compressor_bearing=10,
                                            turbine_bearing=16, turbine=22)

# Shaft sections [mm]: (start, end, outer diameter); None: the journal elements'
# diameter (below). The thrust collar, seal and turbine hub are modelled as shaft
# sections of 10-11 mm, which gives the ~70 g shaft of the parameter set.
_SECTIONS_MM = (
    (0.0, 10.0, 7.0),  # nose: thread and nut
    (10.0, 25.0, 8.0),  # compressor wheel bore
    (25.0, 45.0, 10.0),  # thrust collar and oil slinger
    (45.0, 55.0, None),  # compressor-side journal
    (55.0, 75.0, 9.0),  # between the bearings
    (75.0, 85.0, None),  # turbine-side journal
    (85.0, 100.0, 10.0),  # piston-ring seal and heat shield
    (100.0, 130.0, 11.0),  # turbine hub (friction weld)
)
_ELEMENT_LENGTH_MM = 5.0
JOURNAL_ELEMENTS = (9, 10, 15, 16)
"""The four 5 mm shaft elements around the two bearing nodes (45-55 mm, 75-85 mm)."""
PRE_CALIBRATION_JOURNAL_DIAMETER = 7.0e-3
"""The journal elements' diameter before the calibration: that of the film land."""
JOURNAL_DIAMETER = 8.0e-3
"""The journal elements' equivalent bending diameter [m], fitted (docs/calibration.md).

Each 10 mm journal section holds the 4.5 mm wide film land of 7 mm (the inner film
radius R_i = 3.5 mm stays that of the land) and its shoulders. In bending the section
is a series of the two, ``L / d_eq^4 = L_land / d_land^4 + L_shoulder / d_shoulder^4``
(equal bending moment over a short section): 8.0 mm is the land with shoulders of
9.9 mm, as wide as the shaft beside them; 7 mm would be shoulders as thin as the land.
"""
# Wheel inertias of a wheel of diameter D and axial length h: Ip = c m (D/2)^2 with
# c = 0.45 between a solid disk (1/2) and a solid cone (3/10), Id = Ip / 2 + m h^2 / 12.
_WHEEL_SHAPE_FACTOR = 0.45
_COMPRESSOR_WHEEL_DIAMETER = 0.044  # m (tuned, see passenger_car)
_TURBINE_WHEEL_DIAMETER = 0.0385  # m (tuned, see passenger_car)
_UNBALANCE = 1e-7  # kg m (0.1 g mm on each wheel, docs/physics.md)


def wheel_inertias(mass, diameter, axial_length, shape_factor=_WHEEL_SHAPE_FACTOR):
    """``(Ip, Id)`` [kg m^2] of a turbocharger wheel, see the module constants."""
    Ip = shape_factor * mass * (diameter / 2.0) ** 2
    return Ip, Ip / 2.0 + mass * axial_length**2 / 12.0


def reference_rotor(journal_diameter: float = JOURNAL_DIAMETER) -> Rotor:
    """The reference turbocharger rotor: 26 Timoshenko elements of 5 mm, steel shaft.

    Compressor wheel: 35 g, 44 mm diameter, 20 mm long, at 15 mm; turbine wheel: 95 g,
    38.5 mm diameter, 20 mm long, at 110 mm; 0.1 g mm unbalance on each wheel (phase 0).
    ``journal_diameter``: of the ``JOURNAL_ELEMENTS`` [m] (default the fitted
    ``JOURNAL_DIAMETER``). Node indices: ``REFERENCE_ROTOR_NODES``. No damping of its own.
    """
    steel = Material(E=211e9, G=81.2e9, rho=7810.0)
    nodes_mm = np.arange(0.0, _SECTIONS_MM[-1][1] + _ELEMENT_LENGTH_MM / 2, _ELEMENT_LENGTH_MM)
    centres_mm = 0.5 * (nodes_mm[:-1] + nodes_mm[1:])
    journal_mm = 1e3 * float(journal_diameter)
    diameters_mm = np.select([(centres_mm > a) & (centres_mm < b) for a, b, _ in _SECTIONS_MM],
                             [journal_mm if d is None else d for _, _, d in _SECTIONS_MM])
    shaft = Shaft(nodes=nodes_mm * 1e-3, outer_diameters=diameters_mm * 1e-3, material=steel)

    n = REFERENCE_ROTOR_NODES
    compressor = Disk(n.compressor, 0.035,
                      *wheel_inertias(0.035, _COMPRESSOR_WHEEL_DIAMETER, 0.020))
    turbine = Disk(n.turbine, 0.095, *wheel_inertias(0.095, _TURBINE_WHEEL_DIAMETER, 0.020))
    return Rotor(
        shaft=shaft,
        disks=(compressor, turbine),
        unbalances=(Unbalance(compressor, _UNBALANCE), Unbalance(turbine, _UNBALANCE)),
    )


class PassengerCarFilms(NamedTuple):
    """Film and ring parameters of the ``passenger_car`` floating ring bearings (SI)."""

    inner_radius: float = 3.5e-3
    inner_length: float = 4.5e-3
    inner_clearance: float = 13e-6
    inner_viscosity: float = 6e-3
    outer_radius: float = 5.75e-3
    outer_length: float = 5.8e-3
    outer_clearance: float = 29e-6
    outer_viscosity: float = 10e-3
    ring_mass: float = 2.5e-3
    ring_inertia: float = 5.7e-8


PASSENGER_CAR_FILMS = PassengerCarFilms()
PASSENGER_CAR_PROBES = {"compressor_nose": 0, "turbine_end": 26}


def passenger_car_bearings(films: PassengerCarFilms = PASSENGER_CAR_FILMS):
    """The two identical full-floating ring bearings at the journals of ``reference_rotor``."""
    from rotorjax.model.films import Film
    from rotorjax.model.floating_ring import FloatingRingBearing

    inner = Film(radius=films.inner_radius, length=films.inner_length,
                 clearance=films.inner_clearance, viscosity=films.inner_viscosity)
    outer = Film(radius=films.outer_radius, length=films.outer_length,
                 clearance=films.outer_clearance, viscosity=films.outer_viscosity)
    nodes = (REFERENCE_ROTOR_NODES.compressor_bearing, REFERENCE_ROTOR_NODES.turbine_bearing)
    return tuple(FloatingRingBearing(node=n, inner=inner, outer=outer, ring_mass=films.ring_mass,
                                     ring_inertia=films.ring_inertia) for n in nodes)


def passenger_car(films: PassengerCarFilms = PASSENGER_CAR_FILMS, n_modes: int = 8,
                  housing: bool = False, journal_diameter: float = JOURNAL_DIAMETER):
    """The paper's small passenger-car turbocharger (docs/targets.md): rotor in two floating rings.

    Rotor: ``reference_rotor`` (0.2 kg, 130 mm, 0.1 g mm unbalance on each wheel).
    Bearings: ``PASSENGER_CAR_FILMS`` (docs/physics.md, "Passenger-car parameter set"; C_i, L_o
    tuned). ``journal_diameter``: of the journal elements (default the calibrated
    ``JOURNAL_DIAMETER``; ``PRE_CALIBRATION_JOURNAL_DIAMETER`` gives the previous release's
    rotor).

    How it was tuned (the paper publishes no parameters; docs/tuning.md and
    docs/calibration.md): masses, positions and films are the starting set of
    docs/physics.md. One-parameter run-ups over the films, the ring and the wheel
    inertias showed that larger wheel inertias (wheel diameters 44 / 38.5 mm instead
    of 40 / 35 mm, shape factor 0.45) improve every target at once, that a larger inner
    clearance brings the Sub 1 -> Sub 2 jump earlier (and Sub 3 too, sharply above
    13 um: C_i = 13 um) and that a longer outer film delays both. The whirl-branch
    predictor (rj.calibrate_whirl) then found what no film parameter changes: the Sub 2
    cycle keeps its stability, and so its 0.42x whirl to 2170 Hz, only with stiffer
    journal elements (``JOURNAL_DIAMETER`` = 8 mm equivalent, from 7 mm: the 7 mm land
    with ~10 mm shoulders). Full run-ups of the fitted candidates set L_o = 5.8 mm (the
    jump at 524 Hz, Sub 3 at 1792 Hz, Sub 2 912 Hz at 2170 Hz).
    Probes: the compressor nose (the paper's compressor-side measurement point) and the
    turbine end. Gravity 9.81 m/s^2 along -y. ``housing=True`` attaches the reduced
    ``passenger_car_housing`` (for ``run_up(..., coupling="coupled")``).
    """
    from rotorjax.model.housing_frame import passenger_car_housing
    from rotorjax.model.turbocharger import Turbocharger
    from rotorjax.reduction.housing import reduce_housing

    return Turbocharger(
        rotor=reference_rotor(journal_diameter),
        bearings=passenger_car_bearings(films),
        probe_nodes=tuple(PASSENGER_CAR_PROBES.values()),
        probe_names=tuple(PASSENGER_CAR_PROBES),
        n_modes=n_modes,
        housing=reduce_housing(passenger_car_housing()) if housing else None,
    )


class JeffcottFloatingRing(NamedTuple):
    """Parameters of ``jeffcott_floating_ring`` (SI): the issue-16 reference system.

    The one floating ring bearing stands for the two bearings of the rotor: its film
    forces and torques are those of both together, obtained by doubling the viscosities
    (``2 x 0.01`` and ``2 x 0.02`` Pa s; short-bearing forces and torques are linear in
    the viscosity). The ring mass and polar inertia are those of the one lumped ring as
    the reference system states them (see ``jeffcott_floating_ring``).
    """

    disk_mass: float = 3.0
    journal_mass: float = 0.01
    shaft_stiffness: float = 1e7
    shaft_damping_ratio: float = 0.01
    """c = ratio x sqrt(k m_disk): 54.8 N s/m, in parallel with the shaft spring."""
    unbalance: float = 3e-5
    unbalance_phase: float = 0.0
    inner_radius: float = 12.5e-3
    inner_length: float = 20e-3
    inner_clearance: float = 50e-6
    inner_viscosity: float = 2 * 0.01
    outer_radius: float = 20e-3
    outer_length: float = 20e-3
    outer_clearance: float = 70e-6
    outer_viscosity: float = 2 * 0.02
    ring_mass: float = 0.08
    ring_inertia: float = 20e-6
    gravity: float = GRAVITY


JEFFCOTT_FLOATING_RING = JeffcottFloatingRing()
JEFFCOTT_DOF_NAMES = ("x0", "y0", "x1", "y1")
"""Node 0: the journal (in the bearing); node 1: the disk (unbalance)."""


def jeffcott_matrices(p: JeffcottFloatingRing = JEFFCOTT_FLOATING_RING):
    """``(M, K, C)`` of the Jeffcott rotor over ``JEFFCOTT_DOF_NAMES``: two point masses
    joined by the shaft spring ``k`` and the damper ``c = ratio sqrt(k m_disk)`` in
    parallel, per direction ``k [[1, -1], [-1, 1]]`` (no gyroscopic terms)."""
    link = np.kron(np.array([[1.0, -1.0], [-1.0, 1.0]]), np.eye(2))
    M = np.diag([p.journal_mass, p.journal_mass, p.disk_mass, p.disk_mass])
    damping = p.shaft_damping_ratio * np.sqrt(p.shaft_stiffness * p.disk_mass)
    return M, p.shaft_stiffness * link, damping * link


def jeffcott_floating_ring(p: JeffcottFloatingRing = JEFFCOTT_FLOATING_RING):
    """A Jeffcott rotor (disk 3 kg, journal 0.01 kg, 1e7 N/m) in one floating ring bearing.

    The reference system of issue 16, checked there against an independent transient
    code (SciPy LSODA, short-bearing films): the matrix rotor of ``jeffcott_matrices``
    (``rotorjax.Rotor.from_matrices``, DOFs ``x0, y0`` journal, ``x1, y1`` disk), the
    unbalance on the disk, one full-floating ring bearing at the journal for both
    bearings of the rotor (viscosities doubled, :class:`JeffcottFloatingRing`),
    gravity on journal, disk and ring. Probes: the journal and the disk. ``n_modes = 2``
    keeps the disk's x, y (the interior DOFs of the reduction) exactly.
    """
    from rotorjax.model.disk import Unbalance
    from rotorjax.model.films import Film
    from rotorjax.model.floating_ring import FloatingRingBearing
    from rotorjax.model.turbocharger import Turbocharger

    M, K, C = jeffcott_matrices(p)
    rotor = Rotor.from_matrices(
        M, K, C=C, dof_names=JEFFCOTT_DOF_NAMES,
        unbalances=[Unbalance(node=1, mass_radius=p.unbalance, phase=p.unbalance_phase)])
    inner = Film(radius=p.inner_radius, length=p.inner_length, clearance=p.inner_clearance,
                 viscosity=p.inner_viscosity)
    outer = Film(radius=p.outer_radius, length=p.outer_length, clearance=p.outer_clearance,
                 viscosity=p.outer_viscosity)
    bearing = FloatingRingBearing(node=0, inner=inner, outer=outer, ring_mass=p.ring_mass,
                                  ring_inertia=p.ring_inertia)
    return Turbocharger(rotor=rotor, bearings=(bearing,), bearing_names=("bearing",),
                        probe_nodes=(0, 1), probe_names=("journal", "disk"), n_modes=2,
                        gravity=p.gravity)


JEFFCOTT_RUN_UP = (0.0, 2000.0, 10.0)
"""``LinearRamp`` arguments of the issue-16 run-up: 0 -> 2000 Hz in 10 s."""
JEFFCOTT_WINDOW_S = 0.068
"""Hann STFT window of the issue-16 table [s]."""
JEFFCOTT_REFERENCE = {
    # speed [Hz]: (ring speed ratio, mean inner ecc., mean outer ecc., whirl [Hz], amp [C_i])
    150.0: (0.138, 0.07, 0.20, None, None),
    300.0: (0.144, 0.14, 0.08, None, None),
    450.0: (0.199, 0.76, 0.30, 245.0, 0.755),
    600.0: (0.166, 0.59, 0.32, 260.0, 0.584),
    800.0: (0.149, 0.33, 0.22, 267.0, 0.325),
}
"""The table of issue 16 from an independent transient code (SciPy LSODA, short-bearing
films) for ``jeffcott_floating_ring`` under ``JEFFCOTT_RUN_UP`` (rtol 1e-6, atol 1e-8):
ring speed ratio median and eccentricity means over a window, inner-film whirl
frequency and amplitude (medians of a 68 ms Hann STFT). Above 1000 Hz up to 1900 Hz:
ring speed ratio 0.145, eccentricities 0.02-0.03, no whirl."""
JEFFCOTT_REFERENCE_WHIRL_END_HZ = 932.0
"""Where the inner-film whirl ends in that run-up (same source)."""
