"""3D Euler-Bernoulli frame element (12 DOF) and loop-free frame assembly.

Each node carries six DOF in the global frame, in the order
``(x, y, z, rx, ry, rz)`` (translations, then rotations by the right-hand rule;
names ``x{i}, y{i}, z{i}, rx{i}, ry{i}, rz{i}``). An element between nodes ``i``
and ``j`` has axial stretching, Saint-Venant torsion and bending in its two
principal planes. Its local axes are: ``e1`` from node ``i`` to node ``j``,
``e2`` the component of the element's orientation vector normal to ``e1``, and
``e3 = e1 x e2``. ``I2`` is the second moment of area for bending *in* the
``e1-e2`` plane (deflection along ``e2``, about ``e3``), ``I3`` for bending in
the ``e1-e3`` plane.

Element matrices: Przemieniecki, *Theory of Matrix Structural Analysis* (1968),
stiffness eq. (5.116) without shear deformation, consistent mass eq. (11.42)
without rotary inertia of bending, torsional inertia ``rho I_p L / 6 [[2, 1],
[1, 2]]`` with ``I_p = I2 + I3``; transformation to global axes by the
direction-cosine block matrix, Przemieniecki Sec. 6.4 (also Cook, Malkus, Plesha
and Witt, *Concepts and Applications of Finite Element Analysis*, 4th ed., 2002,
Sec. 2.10). The element matrices are computed with ``jax.vmap`` and assembled by
one scatter-add, so the assembly is differentiable with respect to every float
input (coordinates, sections, material data, point masses).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

DOF_PER_NODE = 6
DOF_LABELS = ("x", "y", "z", "rx", "ry", "rz")


class FrameSection(eqx.Module):
    """Cross-section constants of frame elements (arrays of equal shape).

    ``area`` A [m^2], ``inertia_2`` / ``inertia_3`` the second moments of area for
    bending in the element's ``e1-e2`` / ``e1-e3`` plane [m^4], ``torsion``
    the Saint-Venant torsion constant J [m^4].
    """

    area: Float[Array, "..."]
    inertia_2: Float[Array, "..."]
    inertia_3: Float[Array, "..."]
    torsion: Float[Array, "..."]


def circular_tube(diameter, wall):
    """Hollow circular section, outer ``diameter`` and ``wall`` thickness [m].

    ``A = pi (D^2 - d^2) / 4``, ``I = pi (D^4 - d^4) / 64``, ``J = 2 I``
    (Young and Budynas, *Roark's Formulas for Stress and Strain*, 7th ed., Table
    A.1 and Table 10.1 case 10).
    """
    outer = jnp.asarray(diameter, dtype=float)
    inner = outer - 2.0 * jnp.asarray(wall, dtype=float)
    area = jnp.pi * (outer**2 - inner**2) / 4.0
    inertia = jnp.pi * (outer**4 - inner**4) / 64.0
    return FrameSection(area, inertia, inertia, 2.0 * inertia)


def rectangular_tube(width_2, width_3, wall):
    """Thin-walled rectangular tube: outer widths along ``e2`` and ``e3``, wall [m].

    Areas and second moments are those of the outer minus the inner rectangle;
    the torsion constant is Bredt's ``J = 4 A_m^2 t / s_m`` on the wall's mid-line
    (Roark, 7th ed., Table 10.7 case 16).
    """
    b = jnp.asarray(width_2, dtype=float)
    h = jnp.asarray(width_3, dtype=float)
    t = jnp.asarray(wall, dtype=float)
    bi, hi = b - 2.0 * t, h - 2.0 * t
    area = b * h - bi * hi
    inertia_2 = (h * b**3 - hi * bi**3) / 12.0
    inertia_3 = (b * h**3 - bi * hi**3) / 12.0
    mid_area = (b - t) * (h - t)
    mid_perimeter = 2.0 * ((b - t) + (h - t))
    return FrameSection(area, inertia_2, inertia_3, 4.0 * mid_area**2 * t / mid_perimeter)


def solid_rectangle(width_2, width_3):
    """Solid rectangular section with widths along ``e2`` and ``e3`` [m].

    Torsion constant ``J = a b^3 (1/3 - 0.21 (b/a)(1 - b^4 / (12 a^4)))`` with
    ``a >= b`` (Roark, 7th ed., Table 10.7 case 4).
    """
    b2 = jnp.asarray(width_2, dtype=float)
    b3 = jnp.asarray(width_3, dtype=float)
    a = jnp.maximum(b2, b3)
    b = jnp.minimum(b2, b3)
    torsion = a * b**3 * (1.0 / 3.0 - 0.21 * (b / a) * (1.0 - b**4 / (12.0 * a**4)))
    return FrameSection(b2 * b3, b3 * b2**3 / 12.0, b2 * b3**3 / 12.0, torsion)


def local_axes(node_i, node_j, orientation):
    """Direction cosines (rows ``e1, e2, e3``) and length of an element."""
    axis = node_j - node_i
    length = jnp.linalg.norm(axis)
    e1 = axis / length
    e2 = orientation - jnp.dot(orientation, e1) * e1
    e2 = e2 / jnp.linalg.norm(e2)
    e3 = jnp.cross(e1, e2)
    return jnp.stack([e1, e2, e3]), length


def _bending_stiffness(EI, L):
    """4x4 bending stiffness on (w, theta, w, theta) with theta = +dw/ds."""
    return (EI / L**3) * jnp.array(
        [
            [12.0, 6.0 * L, -12.0, 6.0 * L],
            [6.0 * L, 4.0 * L**2, -6.0 * L, 2.0 * L**2],
            [-12.0, -6.0 * L, 12.0, -6.0 * L],
            [6.0 * L, 2.0 * L**2, -6.0 * L, 4.0 * L**2],
        ]
    )


def _bending_mass(mass, L):
    """4x4 consistent bending mass on (w, theta, w, theta) with theta = +dw/ds."""
    return (mass / 420.0) * jnp.array(
        [
            [156.0, 22.0 * L, 54.0, -13.0 * L],
            [22.0 * L, 4.0 * L**2, 13.0 * L, -3.0 * L**2],
            [54.0, 13.0 * L, 156.0, -22.0 * L],
            [-13.0 * L, -3.0 * L**2, -22.0 * L, 4.0 * L**2],
        ]
    )


def _two_node_rod(value):
    return value * jnp.array([[1.0, -1.0], [-1.0, 1.0]])


def _two_node_mass(value):
    return (value / 6.0) * jnp.array([[2.0, 1.0], [1.0, 2.0]])


# Local DOF index (0..11, order u, v, w, theta1, theta2, theta3 per node) of each sub-matrix.
_AXIAL = np.array([0, 6])
_TORSION = np.array([3, 9])
# Bending in the e1-e2 plane: deflection v along e2, slope dv/ds = +theta3.
_BENDING_2 = np.array([1, 5, 7, 11])
# Bending in the e1-e3 plane: deflection w along e3, slope dw/ds = -theta2.
_BENDING_3 = np.array([2, 4, 8, 10])
_BENDING_3_SIGN = np.array([1.0, -1.0, 1.0, -1.0])


def _place(matrix, index, block):
    return matrix.at[np.ix_(index, index)].add(block)


def element_matrices(node_i, node_j, orientation, section, youngs, shear, density):
    """Global 12x12 stiffness and consistent mass of one frame element.

    ``youngs`` E and ``shear`` G moduli [Pa], ``density`` rho [kg/m^3]; see the
    module docstring for the references.
    """
    rotation, L = local_axes(node_i, node_j, orientation)
    A, I2, I3, J = section.area, section.inertia_2, section.inertia_3, section.torsion
    mass = density * A * L
    sign = jnp.outer(_BENDING_3_SIGN, _BENDING_3_SIGN)
    K = jnp.zeros((12, 12))
    K = _place(K, _AXIAL, _two_node_rod(youngs * A / L))
    K = _place(K, _TORSION, _two_node_rod(shear * J / L))
    K = _place(K, _BENDING_2, _bending_stiffness(youngs * I2, L))
    K = _place(K, _BENDING_3, sign * _bending_stiffness(youngs * I3, L))
    M = jnp.zeros((12, 12))
    M = _place(M, _AXIAL, _two_node_mass(mass))
    M = _place(M, _TORSION, _two_node_mass(density * (I2 + I3) * L))
    M = _place(M, _BENDING_2, _bending_mass(mass, L))
    M = _place(M, _BENDING_3, sign * _bending_mass(mass, L))
    transform = jnp.kron(jnp.eye(4), rotation)
    return transform.T @ K @ transform, transform.T @ M @ transform


class BeamFrame(eqx.Module):
    """A frame of 3D beam elements plus point masses; every float is a leaf.

    ``nodes`` (n_nodes, 3) coordinates [m]; ``elements`` the static node pairs;
    ``orientation`` (n_el, 3) a vector in each element's ``e1-e2`` plane;
    ``section`` per-element :class:`FrameSection`; ``youngs``, ``shear``,
    ``density`` per-element material data; ``mass_nodes`` (static) the nodes that
    carry point masses ``point_mass`` (n_pm,) [kg] and diagonal rotational
    inertias ``point_inertia`` (n_pm, 3) about the global axes [kg m^2].
    """

    nodes: Float[Array, "n_nodes 3"]
    orientation: Float[Array, "n_el 3"]
    section: FrameSection
    youngs: Float[Array, " n_el"]
    shear: Float[Array, " n_el"]
    density: Float[Array, " n_el"]
    point_mass: Float[Array, " n_pm"]
    point_inertia: Float[Array, "n_pm 3"]
    elements: tuple[tuple[int, int], ...] = eqx.field(static=True)
    mass_nodes: tuple[int, ...] = eqx.field(static=True, default=())

    def __check_init__(self):
        n_nodes = self.nodes.shape[0]
        for i, j in self.elements:
            if not (0 <= i < n_nodes and 0 <= j < n_nodes) or i == j:
                raise ValueError(f"elements: bad node pair ({i}, {j}) for {n_nodes} nodes")
        for k in self.mass_nodes:
            if not 0 <= k < n_nodes:
                raise ValueError(f"mass_nodes: node {k} out of range")
        n_el = len(self.elements)
        for name in ("orientation", "youngs", "shear", "density"):
            if getattr(self, name).shape[0] != n_el:
                raise ValueError(f"{name}: needs one entry per element ({n_el})")
        if self.point_mass.shape[0] != len(self.mass_nodes):
            raise ValueError("point_mass: needs one entry per mass node")

    @property
    def n_dof(self) -> int:
        return DOF_PER_NODE * self.nodes.shape[0]

    @property
    def dof_names(self) -> tuple[str, ...]:
        return frame_dof_names(self.nodes.shape[0])


def frame_dof_names(n_nodes):
    """``("x0", "y0", "z0", "rx0", "ry0", "rz0", "x1", ...)``."""
    return tuple(f"{label}{i}" for i in range(n_nodes) for label in DOF_LABELS)


def _element_dofs(elements):
    pairs = np.asarray(elements, dtype=int).reshape(-1, 2)
    per_node = DOF_PER_NODE * pairs[:, :, None] + np.arange(DOF_PER_NODE)
    return per_node.reshape(len(pairs), 2 * DOF_PER_NODE)


@eqx.filter_jit
def frame_matrices(frame: BeamFrame):
    """Assembled global mass and stiffness matrices (n_dof x n_dof) of a frame.

    Element matrices are vmapped over the elements and scattered into the global
    matrices in one indexed add (no Python loop over elements). Compiled once per
    frame layout (elements and mass nodes are static).
    """
    ends = np.asarray(frame.elements, dtype=int).reshape(-1, 2)
    K_el, M_el = jax.vmap(element_matrices)(
        frame.nodes[ends[:, 0]],
        frame.nodes[ends[:, 1]],
        frame.orientation,
        frame.section,
        frame.youngs,
        frame.shear,
        frame.density,
    )
    dofs = _element_dofs(frame.elements)
    rows, cols = dofs[:, :, None], dofs[:, None, :]
    n = frame.n_dof
    K = jnp.zeros((n, n)).at[rows, cols].add(K_el)
    M = jnp.zeros((n, n)).at[rows, cols].add(M_el)
    if frame.mass_nodes:
        base = DOF_PER_NODE * np.asarray(frame.mass_nodes, dtype=int)
        point_diag = jnp.concatenate(
            [jnp.repeat(frame.point_mass[:, None], 3, axis=1), frame.point_inertia], axis=1
        )
        index = base[:, None] + np.arange(DOF_PER_NODE)
        M = M.at[index, index].add(point_diag)
    return M, K


def frame_mass(frame: BeamFrame):
    """Total translational mass [kg]: the elements' rho A L plus the point masses."""
    ends = np.asarray(frame.elements, dtype=int).reshape(-1, 2)
    lengths = jnp.linalg.norm(frame.nodes[ends[:, 1]] - frame.nodes[ends[:, 0]], axis=1)
    return jnp.sum(frame.density * frame.section.area * lengths) + jnp.sum(frame.point_mass)
