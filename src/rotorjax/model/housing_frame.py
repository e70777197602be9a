"""The built-in parametric turbocharger housing made of 3D beam elements.

Frame: the rotor's (docs/conventions.md), z along the axis from the compressor
nose to the turbine, x horizontal, y up. Parts (paper, Sec. 2.2 and Fig. 1b):

- **compressor-side section**: the compressor housing, a volute ring of radius
  ``compressor_radius`` in the plane ``z = compressor_z`` with spokes to its
  centre, joined to the bearing housing by the back-plate member (``plate_*``);
- **bearing housing**: a tube on the axis from ``bearing_housing_start`` to
  ``bearing_housing_end`` whose nodes at ``shell_z`` (50 and 80 mm, the rotor's
  bearings) are the bearing-shell centres;
- **turbine-side section**: the neck from the bearing housing to the turbine
  housing (``neck_*``), the turbine volute ring at ``turbine_z``, clamped at the
  twin-scroll inlet flange (a plate below the volute) and at the outlet flange
  (a short tube on the axis); both clamps can be replaced by elastic mounts.

All dimensions, moduli, densities, added masses and mount stiffnesses are float
leaves of :class:`HousingFrameParams`, and :func:`build_housing_frame` is a pure
function of them, so eigenfrequencies can be differentiated (``jax.grad``) and
batched (``jax.vmap``) over any of them.
"""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from rotorjax.model.beam_frame import (
    DOF_PER_NODE,
    BeamFrame,
    FrameSection,
    circular_tube,
    frame_dof_names,
    frame_mass,
    frame_matrices,
    rectangular_tube,
    solid_rectangle,
)
from rotorjax.model.housing import Housing, HousingGeometry
from rotorjax.model.materials import Material
from rotorjax.model.validation import require_nonnegative, require_positive

N_RING = 8  # nodes on each volute ring


def _param(default):
    """A float design parameter: stored as a float64 array, so that ``jit`` traces it."""
    return eqx.field(default=default, converter=lambda v: jnp.asarray(v, dtype=float))
PROBE_NAMES = ("compressor", "turbine")


class HousingFrameParams(eqx.Module):
    """Design parameters of the beam-frame housing, SI units, every one a float leaf.

    The defaults are the tuned ``passenger_car`` housing (:func:`passenger_car_housing`):
    the four parameters of :data:`TUNED_PARAMETERS` were solved for the paper's three
    eigenfrequencies and the Mode-out I nodal point by :func:`tune_housing_frame`; the
    others are plausible dimensions of a small passenger-car turbocharger.
    Materials: aluminium compressor housing, cast-iron bearing housing, cast-steel
    turbine housing. Members: the two *legs* (compressor housing to bearing-housing
    flange, at the top and bottom of the volute) model the compressor-housing joint,
    compliant in y only; the *neck* joins bearing and turbine housing; the *inlet*
    (twin-scroll flange plate below the turbine volute) and *outlet* (duct on the
    axis) end in the clamps. ``turbine_added_inertia`` is the turbine section's
    rotational inertia about the vertical (y) axis beyond that of its ring (volute
    spiral, inlet duct) [kg m^2]; ``*_added_mass`` are lumped at the volute centres.
    """

    # compressor-side section: aluminium volute ring, spokes (back wall), two legs
    compressor_material: Material = Material(E=72e9, nu=0.33, rho=2700.0)
    compressor_z: Float[Array, ""] = _param(0.018)
    compressor_radius: Float[Array, ""] = _param(0.055)
    compressor_ring_width: Float[Array, ""] = _param(0.024)
    compressor_spoke_width: Float[Array, ""] = _param(0.014)
    compressor_added_mass: Float[Array, ""] = _param(0.0)
    leg_width_x: Float[Array, ""] = _param(0.040)
    leg_thickness_y: Float[Array, ""] = _param(0.0020047852629123336)
    # bearing housing: cast-iron tube carrying both shells, flange to the legs
    bearing_material: Material = Material(E=110e9, nu=0.28, rho=7200.0)
    bearing_housing_start: Float[Array, ""] = _param(0.035)
    bearing_housing_end: Float[Array, ""] = _param(0.090)
    bearing_housing_diameter: Float[Array, ""] = _param(0.050)
    bearing_housing_wall: Float[Array, ""] = _param(0.012)
    flange_width: Float[Array, ""] = _param(0.035)
    shell_z: Float[Array, "2"] = _param((0.050, 0.080))
    # turbine-side section: neck, cast-steel volute ring, inlet and outlet flanges
    turbine_material: Material = Material(E=180e9, nu=0.3, rho=7800.0)
    neck_width_x: Float[Array, ""] = _param(0.023880436805105786)
    neck_height_y: Float[Array, ""] = _param(0.100)
    neck_wall: Float[Array, ""] = _param(0.003)
    turbine_z: Float[Array, ""] = _param(0.115)
    turbine_radius: Float[Array, ""] = _param(0.045)
    turbine_ring_width: Float[Array, ""] = _param(0.020)
    turbine_spoke_width: Float[Array, ""] = _param(0.025)
    turbine_added_mass: Float[Array, ""] = _param(0.0)
    turbine_added_inertia: Float[Array, ""] = _param(0.036277477279319875)
    inlet_length: Float[Array, ""] = _param(0.030)
    inlet_thickness_x: Float[Array, ""] = _param(0.006)
    inlet_depth_z: Float[Array, ""] = _param(0.080)
    outlet_length: Float[Array, ""] = _param(0.040)
    outlet_width_x: Float[Array, ""] = _param(0.035)
    outlet_height_y: Float[Array, ""] = _param(0.080)
    outlet_wall: Float[Array, ""] = _param(0.0016113446557844912)
    # mounts (used only when clamped is False): translational and rotational springs
    mount_stiffness: Float[Array, ""] = _param(1e9)
    mount_rotational_stiffness: Float[Array, ""] = _param(1e6)
    damping_ratio: Float[Array, ""] = _param(0.02)
    clamped: bool = eqx.field(static=True, default=True)

    def __check_init__(self):
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name == "clamped" or isinstance(value, Material):
                continue
            check = require_nonnegative if "added" in field.name or field.name == "damping_ratio" \
                else require_positive
            check(f"HousingFrameParams.{field.name}", value)


def _ring(centre_z, radius):
    angles = 2.0 * jnp.pi * jnp.arange(N_RING) / N_RING
    return jnp.stack(
        [radius * jnp.cos(angles), radius * jnp.sin(angles), jnp.full(N_RING, centre_z)], axis=1
    )


def _axis(z):
    return jnp.stack([jnp.zeros_like(z), jnp.zeros_like(z), z], axis=-1)


# Node numbering (static): axis nodes, bearing-housing flange, rings, inlet flange.
(C_CENTRE, BH_START, SHELL_C, BH_MID, SHELL_T, BH_END, T_CENTRE, OUTLET_MID, OUTLET_CLAMP,
 FLANGE_TOP, FLANGE_BOTTOM) = range(11)
C_RING = FLANGE_BOTTOM + 1
T_RING = C_RING + N_RING
INLET_MID = T_RING + N_RING
INLET_CLAMP = INLET_MID + 1
N_NODES = INLET_CLAMP + 1
_TOP = N_RING // 4  # ring node at +90 degrees (above the axis)
_BOTTOM = 3 * N_RING // 4  # ring node at -90 degrees (below the axis)


def _ring_elements(first):
    return [(first + k, first + (k + 1) % N_RING) for k in range(N_RING)]


def _spokes(centre, first):
    return [(centre, first + k) for k in range(N_RING)]


_GROUPS = {
    "compressor_ring": _ring_elements(C_RING),
    "compressor_spokes": _spokes(C_CENTRE, C_RING),
    "legs": [(C_RING + _TOP, FLANGE_TOP), (C_RING + _BOTTOM, FLANGE_BOTTOM)],
    "flange": [(BH_START, FLANGE_TOP), (BH_START, FLANGE_BOTTOM)],
    "bearing_housing": [(BH_START, SHELL_C), (SHELL_C, BH_MID), (BH_MID, SHELL_T),
                        (SHELL_T, BH_END)],
    "neck": [(BH_END, T_CENTRE)],
    "turbine_ring": _ring_elements(T_RING),
    "turbine_spokes": _spokes(T_CENTRE, T_RING),
    "outlet": [(T_CENTRE, OUTLET_MID), (OUTLET_MID, OUTLET_CLAMP)],
    "inlet": [(T_RING + _BOTTOM, INLET_MID), (INLET_MID, INLET_CLAMP)],
}
ELEMENTS = tuple(pair for group in _GROUPS.values() for pair in group)
CLAMP_NODES = (OUTLET_CLAMP, INLET_CLAMP)
# Sections for the mode labels: the compressor housing and the turbine housing.
SECTIONS = (
    ("compressor", (C_CENTRE, *range(C_RING, C_RING + N_RING))),
    ("turbine", (T_CENTRE, *range(T_RING, T_RING + N_RING))),
)
# Nodes on the rotor axis, from the compressor volute to the turbine volute.
AXIS_NODES = (C_CENTRE, BH_START, SHELL_C, BH_MID, SHELL_T, BH_END, T_CENTRE)


def _nodes(p: HousingFrameParams):
    z_axis = jnp.stack(
        [
            p.compressor_z,
            p.bearing_housing_start,
            p.shell_z[0],
            0.5 * (p.shell_z[0] + p.shell_z[1]),
            p.shell_z[1],
            p.bearing_housing_end,
            p.turbine_z,
            p.turbine_z + 0.5 * p.outlet_length,
            p.turbine_z + p.outlet_length,
        ]
    )
    flange = jnp.stack(
        [
            jnp.stack([0.0, p.compressor_radius, p.bearing_housing_start]),
            jnp.stack([0.0, -p.compressor_radius, p.bearing_housing_start]),
        ]
    )
    bottom = jnp.stack([0.0, -p.turbine_radius, p.turbine_z])
    inlet = bottom - jnp.array([[0.0, 0.5, 0.0], [0.0, 1.0, 0.0]]) * p.inlet_length
    return jnp.concatenate(
        [_axis(z_axis), flange, _ring(p.compressor_z, p.compressor_radius),
         _ring(p.turbine_z, p.turbine_radius), inlet]
    )


def _group_sections(p: HousingFrameParams):
    """Section, material and orientation vector of each element group.

    Orientation (a vector in the element's e1-e2 plane): x for the members along z
    and y (so their ``width_2`` is the width along x), z for the ring and spoke
    members in the volute planes.
    """
    x_axis, z_axis = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    ring_c = solid_rectangle(p.compressor_ring_width, p.compressor_ring_width)
    spoke_c = solid_rectangle(p.compressor_spoke_width, p.compressor_spoke_width)
    ring_t = solid_rectangle(p.turbine_ring_width, p.turbine_ring_width)
    spoke_t = solid_rectangle(p.turbine_spoke_width, p.turbine_spoke_width)
    return {
        "compressor_ring": (ring_c, p.compressor_material, z_axis),
        "compressor_spokes": (spoke_c, p.compressor_material, z_axis),
        # legs along z: width along x, thickness along y (e3 = z x x = y)
        "legs": (solid_rectangle(p.leg_width_x, p.leg_thickness_y), p.compressor_material,
                 x_axis),
        "flange": (solid_rectangle(p.flange_width, p.flange_width), p.bearing_material, x_axis),
        "bearing_housing": (circular_tube(p.bearing_housing_diameter, p.bearing_housing_wall),
                            p.bearing_material, x_axis),
        "neck": (rectangular_tube(p.neck_width_x, p.neck_height_y, p.neck_wall),
                 p.bearing_material, x_axis),
        "turbine_ring": (ring_t, p.turbine_material, z_axis),
        "turbine_spokes": (spoke_t, p.turbine_material, z_axis),
        "outlet": (rectangular_tube(p.outlet_width_x, p.outlet_height_y, p.outlet_wall),
                   p.turbine_material, x_axis),
        "inlet": (solid_rectangle(p.inlet_thickness_x, p.inlet_depth_z), p.turbine_material,
                  x_axis),
    }


def housing_frame(p: HousingFrameParams) -> BeamFrame:
    """The unconstrained beam frame (all nodes free) of the housing."""
    sections, youngs, shear, density, orientation = [], [], [], [], []
    for name, (section, material, e2) in _group_sections(p).items():
        n = len(_GROUPS[name])
        sections.append(jax.tree.map(lambda a, n=n: jnp.full(n, a), section))
        youngs.append(jnp.full(n, material.E))
        shear.append(jnp.full(n, material.G))
        density.append(jnp.full(n, material.rho))
        orientation.append(jnp.tile(jnp.asarray(e2), (n, 1)))
    section = jax.tree.map(lambda *a: jnp.concatenate(a), *sections)
    added = jnp.stack([p.compressor_added_mass, p.turbine_added_mass])
    return BeamFrame(
        nodes=_nodes(p),
        orientation=jnp.concatenate(orientation),
        section=FrameSection(*(getattr(section, f) for f in
                               ("area", "inertia_2", "inertia_3", "torsion"))),
        youngs=jnp.concatenate(youngs),
        shear=jnp.concatenate(shear),
        density=jnp.concatenate(density),
        point_mass=added,
        point_inertia=jnp.stack(
            [jnp.zeros(3), jnp.stack([0.0, p.turbine_added_inertia, 0.0])]
        ),
        elements=ELEMENTS,
        mass_nodes=(C_CENTRE, T_CENTRE),
    )


def _free_dofs(clamped):
    n = DOF_PER_NODE * N_NODES
    if not clamped:
        return np.arange(n)
    fixed = (DOF_PER_NODE * np.asarray(CLAMP_NODES)[:, None] + np.arange(DOF_PER_NODE)).ravel()
    return np.setdiff1d(np.arange(n), fixed)


@eqx.filter_jit
def build_housing_frame(params: HousingFrameParams) -> Housing:
    """Assemble the beam-frame housing as a :class:`Housing` (pure in ``params``).

    Clamped (``params.clamped``): the six DOFs of the inlet and outlet flange
    nodes are removed. Elastic: they stay and carry grounded springs
    ``mount_stiffness`` (translations) and ``mount_rotational_stiffness``.
    Probes: the top of each volute ring (``"compressor"``, ``"turbine"``).
    Compiled once per layout (``clamped``); every float of ``params`` is traced.
    """
    frame = housing_frame(params)
    M, K = frame_matrices(frame)
    free = _free_dofs(params.clamped)
    position = -np.ones(DOF_PER_NODE * N_NODES, dtype=int)
    position[free] = np.arange(free.size)
    names = frame_dof_names(N_NODES)

    def dofs(node, count):
        return tuple(int(position[DOF_PER_NODE * node + k]) for k in range(count))

    if params.clamped:
        mount_dofs, mount_stiffness = (), jnp.zeros(0)
    else:
        mount_dofs = tuple(int(position[DOF_PER_NODE * node + k])
                           for node in CLAMP_NODES for k in range(DOF_PER_NODE))
        per_node = jnp.concatenate([jnp.full(3, params.mount_stiffness),
                                    jnp.full(3, params.mount_rotational_stiffness)])
        mount_stiffness = jnp.tile(per_node, len(CLAMP_NODES))
    geometry = HousingGeometry(
        nodes=frame.nodes,
        edges=ELEMENTS,
        node_dofs=tuple(dofs(node, 3) for node in range(N_NODES)),
        sections=SECTIONS,
    )
    return Housing(
        M[np.ix_(free, free)],
        K[np.ix_(free, free)],
        dof_names=tuple(names[i] for i in free),
        shell_dofs=(dofs(SHELL_C, 2), dofs(SHELL_T, 2)),
        probe_names=PROBE_NAMES,
        probe_dofs=(dofs(C_RING + _TOP, 3), dofs(T_RING + _TOP, 3)),
        mount_dofs=mount_dofs,
        mount_stiffness=mount_stiffness,
        damping_ratio=params.damping_ratio,
        geometry=geometry,
    )


@eqx.filter_jit
def housing_frame_mass(params: HousingFrameParams):
    """Total mass of the housing frame [kg] (elements plus added masses)."""
    return frame_mass(housing_frame(params))


def passenger_car_housing() -> Housing:
    """The tuned housing of the ``passenger_car`` preset (paper Sec. 2.2, Fig. 2).

    Clamped at the turbine inlet and outlet, free on the compressor side, about 5 kg.
    Eigenfrequencies (undamped): Mode-in I 371 Hz (x, both sections in phase),
    Mode-in II 526 Hz (y, in phase, the compressor housing moving on its joint so that
    the bearing shells hardly move), Mode-out I 917 Hz (x, sections out of phase,
    nodal point at the turbine-side bearing, z = 80 mm); the compressor side moves
    most in each. Damping: 2 % in every mode.
    """
    return build_housing_frame(HousingFrameParams())
