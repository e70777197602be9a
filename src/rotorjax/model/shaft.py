"""Stepped circular shaft of Timoshenko beam elements (lateral bending, 4 DOF per node).

Each element joins two consecutive nodes and carries the DOFs
``(x, y, rot_x, rot_y)`` of both (docs/conventions.md). In the x-z plane the pair
``(x, rot_y)`` is the planar pair ``(w, phi)`` with ``phi = +dw/dz``; in the y-z plane
``(y, rot_x) = S (w, phi)`` with ``S = diag(1, -1)`` because ``rot_x = -dy/dz``.

Element matrices (Friswell, Penny, Garvey, Lees, *Dynamics of Rotating Machines*,
2010, Sec. 5.4, Timoshenko beam element; Nelson, J. Mech. Des. 102, 1980, 793-803) use the
shear parameter ``Phi = 12 E I / (kappa G A L^2)`` with Cowper's shear coefficient
``kappa`` of a hollow circle (Cowper, J. Appl. Mech. 33, 1966, 335-340, Table 1):

    kappa = 6 (1 + nu) (1 + m^2)^2 / ((7 + 6 nu) (1 + m^2)^2 + (20 + 12 nu) m^2),
    m = d_inner / d_outer.

The gyroscopic matrix follows from the polar angular momentum per unit length
``rho J Omega n`` of the section (``J = 2 I``, unit axis ``n = (rot_y, -rot_x, 1)``);
its moment ``d/dt (rho J Omega n)`` gives ``Omega G`` acting on ``q'`` and, for a
varying speed, ``dOmega/dt K_acc`` acting on ``q`` with the same matrix (see
``rotorjax.model.rotor``).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from rotorjax.model.materials import Material
from rotorjax.model.validation import is_concrete, require_nonnegative, require_positive

DOF_PER_NODE = 4
_X_PLANE = np.array([0, 3, 4, 7])  # (x1, rot_y1, x2, rot_y2): planar (w, phi), phi = dx/dz
_Y_PLANE = np.array([1, 2, 5, 6])  # (y1, rot_x1, y2, rot_x2) = S (w, phi), phi = dy/dz
_S = np.diag([1.0, -1.0, 1.0, -1.0])
_PICK_X = np.eye(2 * DOF_PER_NODE)[_X_PLANE]  # (4, 8) selection of the x-z plane DOFs
_PICK_Y = np.eye(2 * DOF_PER_NODE)[_Y_PLANE]


def cowper_shear_coefficient(inner_diameter, outer_diameter, nu):
    """Cowper's (1966) shear coefficient of a hollow circular section (solid: m = 0)."""
    m2 = (inner_diameter / outer_diameter) ** 2
    return 6.0 * (1.0 + nu) * (1.0 + m2) ** 2 / (
        (7.0 + 6.0 * nu) * (1.0 + m2) ** 2 + (20.0 + 12.0 * nu) * m2
    )


def _planar_matrices(length, area, inertia, kappa, material):
    """Planar Timoshenko element in ``(w1, phi1, w2, phi2)``, ``phi = dw/dz``.

    Returns translational mass, rotary-inertia mass and stiffness (Friswell et al. 2010,
    Sec. 5.4; Przemieniecki, *Theory of Matrix Structural Analysis*, 1968).
    """
    L, E, G, rho = length, material.E, material.G, material.rho
    Phi = 12.0 * E * inertia / (kappa * G * area * L**2)

    m1 = 312.0 + 588.0 * Phi + 280.0 * Phi**2
    m2 = (44.0 + 77.0 * Phi + 35.0 * Phi**2) * L
    m3 = 108.0 + 252.0 * Phi + 140.0 * Phi**2
    m4 = (26.0 + 63.0 * Phi + 35.0 * Phi**2) * L
    m5 = (8.0 + 14.0 * Phi + 7.0 * Phi**2) * L**2
    m6 = (6.0 + 14.0 * Phi + 7.0 * Phi**2) * L**2
    translational = rho * area * L / (840.0 * (1.0 + Phi) ** 2) * jnp.array(
        [[m1, m2, m3, -m4], [m2, m5, m4, -m6], [m3, m4, m1, -m2], [-m4, -m6, -m2, m5]]
    )

    r1 = (3.0 - 15.0 * Phi) * L
    r2 = (4.0 + 5.0 * Phi + 10.0 * Phi**2) * L**2
    r3 = (-1.0 - 5.0 * Phi + 5.0 * Phi**2) * L**2
    rotary = rho * inertia / (30.0 * L * (1.0 + Phi) ** 2) * jnp.array(
        [[36.0, r1, -36.0, r1], [r1, r2, -r1, r3], [-36.0, -r1, 36.0, -r1], [r1, r3, -r1, r2]]
    )

    k1 = 6.0 * L
    k2 = (4.0 + Phi) * L**2
    k3 = (2.0 - Phi) * L**2
    stiffness = E * inertia / ((1.0 + Phi) * L**3) * jnp.array(
        [[12.0, k1, -12.0, k1], [k1, k2, -k1, k3], [-12.0, -k1, 12.0, -k1], [k1, k3, -k1, k2]]
    )
    return translational, rotary, stiffness


def _embed(xx, yy, xy=None, yx=None):
    """Place planar 4x4 blocks into the 8x8 element matrix of ``(x, y, rot_x, rot_y)``."""
    out = _PICK_X.T @ xx @ _PICK_X + _PICK_Y.T @ yy @ _PICK_Y
    if xy is not None:
        out = out + _PICK_X.T @ xy @ _PICK_Y + _PICK_Y.T @ yx @ _PICK_X
    return out


def _element_matrices(length, area, inertia, kappa, material):
    """8x8 mass, stiffness and gyroscopic matrices of one element."""
    translational, rotary, stiffness = _planar_matrices(length, area, inertia, kappa, material)
    planar_mass = translational + rotary
    mass = _embed(planar_mass, _S @ planar_mass @ _S)
    stiff = _embed(stiffness, _S @ stiffness @ _S)
    # G = rho J int(N_rx^T N_ry - N_ry^T N_rx) dz with rho J = 2 rho I, N_ry = N_phi on the
    # x-plane DOFs and N_rx = -N_phi S on the y-plane DOFs.
    zero = jnp.zeros((4, 4))
    gyro = _embed(zero, zero, 2.0 * rotary @ _S, -2.0 * _S @ rotary)
    return mass, stiff, gyro


@jax.jit
def _all_element_matrices(lengths, areas, inertias, kappas, material):
    """Element matrices vectorised over the elements (jit-compiled once per mesh size)."""
    return jax.vmap(_element_matrices, in_axes=(0, 0, 0, 0, None))(
        lengths, areas, inertias, kappas, material
    )


@jax.jit
def _assemble(element_matrices):
    """Scatter-add ``(n_elements, 8, 8)`` matrices of a chain of elements into ``(n, n)``."""
    n_elements = element_matrices.shape[0]
    n_dof = DOF_PER_NODE * (n_elements + 1)
    dofs = DOF_PER_NODE * np.arange(n_elements)[:, None] + np.arange(2 * DOF_PER_NODE)
    rows, cols = dofs[:, :, None], dofs[:, None, :]
    return jnp.zeros((n_dof, n_dof)).at[rows, cols].add(element_matrices)


class Shaft(eqx.Module):
    """Node positions ``nodes`` [m] along z and per-element diameters [m].

    Element ``e`` joins nodes ``e`` and ``e + 1``; its section is a circle of
    ``outer_diameters[e]`` with a bore of ``inner_diameters[e]`` (zero: solid).

    >>> import rotorjax as rj
    >>> steel = rj.Material(E=211e9, G=81.2e9, rho=7810.0)
    >>> shaft = rj.Shaft(nodes=[0.0, 0.05, 0.1], outer_diameters=[0.01, 0.01], material=steel)
    >>> shaft.M.shape
    (12, 12)
    """

    nodes: Float[Array, " n_nodes"]
    outer_diameters: Float[Array, " n_elements"]
    inner_diameters: Float[Array, " n_elements"]
    material: Material

    def __init__(self, nodes, outer_diameters, material, inner_diameters=None):
        self.nodes = jnp.asarray(nodes, dtype=float)
        self.outer_diameters = jnp.asarray(outer_diameters, dtype=float)
        self.inner_diameters = (
            jnp.zeros_like(self.outer_diameters)
            if inner_diameters is None
            else jnp.asarray(inner_diameters, dtype=float)
        )
        self.material = material

    def __check_init__(self):
        if self.nodes.ndim != 1 or self.nodes.shape[0] < 2:
            raise ValueError(f"Shaft.nodes must be 1-D with >= 2 positions, got {self.nodes.shape}")
        n_elements = self.nodes.shape[0] - 1
        for field in ("outer_diameters", "inner_diameters"):
            shape = getattr(self, field).shape
            if shape != (n_elements,):
                raise ValueError(
                    f"Shaft.{field} needs one value per element, shape ({n_elements},), "
                    f"got {shape}"
                )
        if is_concrete(self.nodes) and not np.all(np.diff(np.asarray(self.nodes)) > 0):
            raise ValueError(f"Shaft.nodes must be strictly increasing, got {self.nodes}")
        require_positive("Shaft.outer_diameters", self.outer_diameters)
        require_nonnegative("Shaft.inner_diameters", self.inner_diameters)
        if is_concrete((self.inner_diameters, self.outer_diameters)) and not np.all(
            np.asarray(self.inner_diameters) < np.asarray(self.outer_diameters)
        ):
            raise ValueError(
                "Shaft.inner_diameters must be < outer_diameters element by element, got "
                f"{self.inner_diameters} vs {self.outer_diameters}"
            )

    @property
    def n_nodes(self) -> int:
        return self.nodes.shape[0]

    @property
    def n_elements(self) -> int:
        return self.nodes.shape[0] - 1

    @property
    def n_dof(self) -> int:
        return DOF_PER_NODE * self.n_nodes

    @property
    def lengths(self) -> Float[Array, " n_elements"]:
        return jnp.diff(self.nodes)

    @property
    def areas(self) -> Float[Array, " n_elements"]:
        return jnp.pi / 4.0 * (self.outer_diameters**2 - self.inner_diameters**2)

    @property
    def area_moments(self) -> Float[Array, " n_elements"]:
        """Second moment of area ``I = pi (d_o^4 - d_i^4) / 64`` of each element [m^4]."""
        return jnp.pi / 64.0 * (self.outer_diameters**4 - self.inner_diameters**4)

    @property
    def shear_coefficients(self) -> Float[Array, " n_elements"]:
        return cowper_shear_coefficient(
            self.inner_diameters, self.outer_diameters, self.material.nu
        )

    @property
    def mass(self) -> Float[Array, ""]:
        return self.material.rho * jnp.sum(self.areas * self.lengths)

    def element_matrices(self):
        """Mass, stiffness and gyroscopic matrices of all elements, each ``(n_elements, 8, 8)``."""
        return _all_element_matrices(
            self.lengths, self.areas, self.area_moments, self.shear_coefficients, self.material
        )

    def assemble(self, element_matrices: Float[Array, "n_elements 8 8"]) -> Float[Array, "n n"]:
        """Scatter-add element matrices into the global ``(n_dof, n_dof)`` matrix."""
        return _assemble(element_matrices)

    @property
    def M(self) -> Float[Array, "n n"]:
        """Assembled consistent mass matrix (translational + rotary inertia)."""
        return self.assemble(self.element_matrices()[0])

    @property
    def K(self) -> Float[Array, "n n"]:
        """Assembled stiffness matrix (bending + shear)."""
        return self.assemble(self.element_matrices()[1])

    @property
    def G(self) -> Float[Array, "n n"]:
        """Assembled gyroscopic matrix per unit spin speed (skew-symmetric)."""
        return self.assemble(self.element_matrices()[2])
