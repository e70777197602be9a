"""Damped modal analysis and Campbell diagrams of any linear structure.

The structure's equation of motion at constant speed (docs/conventions.md) with the
bearings ``supports`` added, ``M q'' + (C + C_b + Omega G) q' + (K + K_b) q = 0``, is
written in state space ``x = (q, q')``, ``x' = A x`` and its eigenvalues
``lambda = sigma +- i omega_d`` give (e.g. Friswell et al. 2010, Sec. 3.6)

    frequency = omega_d / (2 pi),  damping ratio = -sigma / |lambda|,
    logarithmic decrement = -2 pi sigma / omega_d.

The DOFs are scaled by ``diag(M)^-1/2`` before forming ``A``, so that wheels, shaft
rotations and modal coordinates of very different sizes keep full accuracy.

Whirl direction. For a mode ``x = Re(u e^{i omega t})``, ``y = Re(v e^{i omega t})`` at
each node, the orbit runs from +x toward +y (forward, with the spin) when
``Im(u conj(v)) > 0``. The mode's label is the sign of this orbit area summed over all
nodes that have ``x{i}`` and ``y{i}`` DOFs (for a reduced model, in physical DOFs).
Where x and y modes are degenerate (an isotropic rotor at rest) any combination is an
eigenvector and the label is arbitrary; at speed the gyroscopic splitting fixes it.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Complex, Float, Int

from rotorjax.linalg.eigen import eig
from rotorjax.model.linear_bearing import support_matrices
from rotorjax.reduction.reduced_model import ReducedModel

FORWARD, BACKWARD = 1, -1


def _whirl_labels(sign):
    """``"forward"`` (+1), ``"backward"`` (-1) or ``"none"`` (0: no x/y DOF pairs)."""
    sign = np.asarray(sign)
    return np.where(sign > 0, "forward", np.where(sign < 0, "backward", "none"))


class _Modes(eqx.Module):
    """Eigenvalues ``sigma + i omega_d`` and whirl signs (+1 forward, -1 backward)."""

    eigenvalues: Complex[Array, "... n_modes"]
    whirl_sign: Int[Array, "... n_modes"]

    @property
    def frequencies_hz(self) -> Float[Array, "... n_modes"]:
        """Damped natural frequencies [Hz]."""
        return self.eigenvalues.imag / (2.0 * jnp.pi)

    @property
    def damping_ratio(self) -> Float[Array, "... n_modes"]:
        return -self.eigenvalues.real / jnp.abs(self.eigenvalues)

    @property
    def log_dec(self) -> Float[Array, "... n_modes"]:
        """Logarithmic decrement ``-2 pi sigma / omega_d`` (inf for a real root)."""
        return -2.0 * jnp.pi * self.eigenvalues.real / self.eigenvalues.imag

    @property
    def whirl(self) -> np.ndarray:
        """``"forward"`` / ``"backward"`` for each mode (strings, not traceable)."""
        return _whirl_labels(self.whirl_sign)


class ModalResult(_Modes):
    """Modes of a structure at one speed, ascending in damped natural frequency.

    Only roots with ``Im(lambda) >= 0`` are kept (one per conjugate pair). Mode shapes
    are displacement parts of the eigenvectors in physical DOFs (``dof_names``),
    scaled so that the largest entry is 1.
    """

    speed_hz: Float[Array, ""]
    mode_shapes: Complex[Array, "n_dof n_modes"]
    dof_names: tuple[str, ...] = eqx.field(static=True)


def _physical(structure):
    """Matrix from the structure's coordinates to physical DOFs, and their names."""
    if isinstance(structure, ReducedModel):
        return structure.T, structure.full_dof_names
    return None, tuple(structure.dof_names)


def _orbit_pairs(names):
    """Indices of ``(x{i}, y{i})`` pairs among ``names``."""
    index = {name: k for k, name in enumerate(names)}
    pairs = [(k, index["y" + name[1:]]) for name, k in index.items()
             if name.startswith("x") and "y" + name[1:] in index]
    return np.asarray(pairs, dtype=int).reshape(-1, 2)


def supported_matrices(structure, supports=()):
    """``(M, K + K_b, C + C_b, G)`` of a structure with linear bearings placed by DOF name."""
    K_b, C_b = support_matrices(tuple(supports), tuple(structure.dof_names))
    return structure.M, structure.K + K_b, structure.C + C_b, structure.G


def modal_analysis(structure, speed_hz=0.0, supports=(), n_modes=None) -> ModalResult:
    """Damped modes of ``structure`` spinning at ``speed_hz`` on linear ``supports``.

    Works for any LinearStructure (Rotor, ReducedModel, housing). ``supports`` are
    LinearBearings acting on the DOFs named ``x{node}``, ``y{node}``. ``n_modes`` keeps
    the lowest modes only (default: all ``n_dof``). Compiled once per structure layout;
    the speed is traced.
    """
    return _modal_analysis(structure, jnp.asarray(speed_hz, dtype=float), tuple(supports),
                           n_modes)


@eqx.filter_jit
def _modal_analysis(structure, speed_hz, supports, n_modes) -> ModalResult:
    M, K, C, G = supported_matrices(structure, supports)
    n = M.shape[0]
    n_modes = n if n_modes is None else n_modes
    omega = 2.0 * jnp.pi * speed_hz
    scale = 1.0 / jnp.sqrt(jnp.diagonal(M))

    def scaled(X):
        return scale[:, None] * X * scale[None, :]

    Ms = scaled(M)
    stiffness = jnp.linalg.solve(Ms, scaled(K))
    damping = jnp.linalg.solve(Ms, scaled(C + omega * G))
    A = jnp.block([[jnp.zeros((n, n)), jnp.eye(n)], [-stiffness, -damping]])
    lam, vectors = eig(A)

    order = jnp.argsort(lam.imag)[n:][:n_modes]  # upper half, ascending frequency
    lam = lam[order]
    shapes = scale[:, None] * vectors[:n, order]
    T, names = _physical(structure)
    if T is not None:
        shapes = T @ shapes
    largest = jnp.argmax(jnp.abs(shapes), axis=0)
    shapes = shapes / shapes[largest, jnp.arange(shapes.shape[1])]

    pairs = _orbit_pairs(names)
    if len(pairs):
        area = jnp.sum((shapes[pairs[:, 0]] * jnp.conj(shapes[pairs[:, 1]])).imag, axis=0)
        whirl = jnp.where(area >= 0.0, FORWARD, BACKWARD)
    else:
        whirl = jnp.zeros(n_modes, dtype=int)
    return ModalResult(eigenvalues=lam, whirl_sign=whirl, speed_hz=speed_hz, mode_shapes=shapes,
                       dof_names=names)


class CampbellResult(_Modes):
    """Modes over a speed range: ``eigenvalues[s, k]`` of mode ``k`` at ``speeds_hz[s]``.

    At each speed the modes are sorted by frequency, so a column follows the k-th
    frequency, not one mode shape, where branches cross.
    """

    speeds_hz: Float[Array, " n_speeds"]

    def critical_speeds(self, order: float = 1.0):
        """Speeds [Hz] where a branch crosses the excitation line ``f = order * speed``.

        Linear interpolation between grid speeds. Returns ``(speeds_hz, whirl_sign,
        mode_index)`` as numpy arrays sorted by speed; the whirl is that of the nearer
        grid point.
        """
        speeds = np.asarray(self.speeds_hz)
        freqs = np.asarray(self.frequencies_hz)
        signs = np.asarray(self.whirl_sign)
        gap = freqs - order * speeds[:, None]
        left, mode = np.nonzero((gap[:-1] > 0) & (gap[1:] <= 0) | (gap[:-1] < 0) & (gap[1:] >= 0))
        g0, g1 = gap[left, mode], gap[left + 1, mode]
        t = g0 / (g0 - g1)
        crossing = speeds[left] + t * (speeds[left + 1] - speeds[left])
        whirl = np.where(t < 0.5, signs[left, mode], signs[left + 1, mode])
        by_speed = np.argsort(crossing, kind="stable")
        return crossing[by_speed], whirl[by_speed], mode[by_speed]

    @property
    def critical_speeds_hz(self) -> np.ndarray:
        """Crossings of all branches with the 1x line [Hz] (forward and backward)."""
        return self.critical_speeds()[0]

    def plot(self, path_or_ax=None, max_frequency_hz=None):
        """Campbell diagram; see ``rotorjax.plots.campbell.plot_campbell``."""
        from rotorjax.plots.campbell import plot_campbell

        return plot_campbell(self, path_or_ax, max_frequency_hz=max_frequency_hz)


def campbell(structure, speeds_hz, supports=(), n_modes=None) -> CampbellResult:
    """Modal analysis vectorised (``vmap``) over ``speeds_hz``; see ``modal_analysis``."""
    return _campbell(structure, jnp.asarray(speeds_hz, dtype=float), tuple(supports), n_modes)


@eqx.filter_jit
def _campbell(structure, speeds_hz, supports, n_modes) -> CampbellResult:
    modes = jax.vmap(lambda s: _modal_analysis(structure, s, supports, n_modes))(speeds_hz)
    return CampbellResult(eigenvalues=modes.eigenvalues, whirl_sign=modes.whirl_sign,
                          speeds_hz=speeds_hz)
