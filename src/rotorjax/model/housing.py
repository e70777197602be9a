"""The housing: a linear, non-rotating structure with named interface points.

A :class:`Housing` provides the interface of every linear structure (``M, K, C,
G, K_acc, dof_names``, see :mod:`rotorjax.model.structure`), so
``rotorjax.modal_analysis`` and ``rotorjax.craig_bampton`` accept it, and in
addition names its points:

- **bearing shells** (``bearing_names``, default ``("compressor", "turbine")``):
  the ``(x, y)`` DOFs of each shell centre, where the outer film of the floating
  ring bearing acts (docs/conventions.md: the film force acts on the ring, its
  reaction on the shell);
- **measurement points** (``probe_names``): ``(x, y, z)`` DOFs of each point;
- **mounts**: clamped mounts are DOFs removed by the builder (a boundary
  condition); elastic mounts are grounded springs on ``mount_dofs`` with the
  stiffnesses ``mount_stiffness`` [N/m or N m/rad], a float design parameter.

Damping is classical modal damping with one ratio ``damping_ratio`` for every
mode: ``C = M Phi diag(2 zeta w_k) Phi^T M`` with the mass-normalised undamped
modes ``Phi`` (Chopra, *Dynamics of Structures*, 4th ed., 2012, Sec. 11.5, eq.
11.5.3). Default ``zeta = 0.02`` (2 %, a usual value for bolted cast housings).
The reduced housing applies the same rule to its own modes, so its modal form is
exactly diagonal. The matrix is formed with the gap-safe ``generalized_eigh`` of
:mod:`rotorjax.linalg.eigen`; it does not depend on the basis chosen inside a
repeated eigenvalue, so its derivatives are finite there.
"""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from rotorjax.linalg.eigen import undamped_modes
from rotorjax.model.validation import is_concrete, require_nonnegative

BEARINGS = ("compressor", "turbine")
DEFAULT_DAMPING_RATIO = 0.02


def modal_damping_matrix(M, K, damping_ratio):
    """``C = M Phi diag(2 zeta omega) Phi^T M`` (Chopra 2012, eq. 11.5.3)."""
    omega, phi = undamped_modes(M, K)
    modal = M @ phi
    return (modal * (2.0 * damping_ratio * omega)) @ modal.T


class HousingGeometry(eqx.Module):
    """Node coordinates, edges and sections of a housing (for mode plots and labels).

    ``node_dofs[k]`` are the ``(x, y, z)`` DOF indices of node ``k`` in the housing
    (``-1`` where the node is clamped in that direction). ``sections`` names groups
    of nodes, e.g. ``(("compressor", (0, 11, 12, ...)), ("turbine", (...)))``; a
    section's motion is the mean translation of its nodes.
    """

    nodes: Float[Array, "n_nodes 3"]
    edges: tuple[tuple[int, int], ...] = eqx.field(static=True)
    node_dofs: tuple[tuple[int, int, int], ...] = eqx.field(static=True)
    sections: tuple[tuple[str, tuple[int, ...]], ...] = eqx.field(static=True, default=())

    def translations(self, shapes):
        """Nodal translations ``(n_nodes, 3, n_modes)`` of DOF vectors ``(n_dof, n_modes)``."""
        index = np.asarray(self.node_dofs, dtype=int)
        values = jnp.asarray(shapes)[np.maximum(index, 0)]
        return jnp.where((index >= 0)[..., None], values, 0.0)


class Housing(eqx.Module):
    """Mass and structural stiffness of a housing plus its named interface points.

    ``K`` (a property) is ``K_structure`` plus the elastic mount springs.
    """

    M: Float[Array, "n n"]
    K_structure: Float[Array, "n n"]
    mount_stiffness: Float[Array, " n_mount"]
    damping_ratio: Float[Array, ""]
    dof_names: tuple[str, ...] = eqx.field(static=True)
    shell_dofs: tuple[tuple[int, int], ...] = eqx.field(static=True)
    probe_names: tuple[str, ...] = eqx.field(static=True)
    probe_dofs: tuple[tuple[int, int, int], ...] = eqx.field(static=True)
    mount_dofs: tuple[int, ...] = eqx.field(static=True)
    bearing_names: tuple[str, ...] = eqx.field(static=True)
    geometry: HousingGeometry | None

    def __init__(
        self,
        M,
        K,
        *,
        dof_names,
        shell_dofs,
        probe_names=(),
        probe_dofs=(),
        mount_dofs=(),
        mount_stiffness=(),
        damping_ratio=DEFAULT_DAMPING_RATIO,
        bearing_names=BEARINGS,
        geometry=None,
    ):
        self.M = jnp.asarray(M, dtype=float)
        self.K_structure = jnp.asarray(K, dtype=float)
        self.mount_stiffness = jnp.asarray(mount_stiffness, dtype=float).reshape(-1)
        self.damping_ratio = jnp.asarray(damping_ratio, dtype=float)
        self.dof_names = tuple(dof_names)
        self.shell_dofs = tuple(tuple(int(i) for i in pair) for pair in shell_dofs)
        self.probe_names = tuple(probe_names)
        self.probe_dofs = tuple(tuple(int(i) for i in dofs) for dofs in probe_dofs)
        self.mount_dofs = tuple(int(i) for i in mount_dofs)
        self.bearing_names = tuple(bearing_names)
        self.geometry = geometry

    def __check_init__(self):
        n = self.M.shape[0]
        for name in ("M", "K_structure"):
            if getattr(self, name).shape != (n, n):
                raise ValueError(f"Housing.{name} must be square {n} x {n}")
        if len(self.dof_names) != n:
            raise ValueError(f"Housing.dof_names has {len(self.dof_names)} names for {n} DOFs")
        if len(self.shell_dofs) != len(self.bearing_names) or any(
            len(pair) != 2 for pair in self.shell_dofs
        ):
            raise ValueError("Housing.shell_dofs needs one (x, y) DOF pair per bearing")
        if len(self.probe_dofs) != len(self.probe_names) or any(
            len(dofs) != 3 for dofs in self.probe_dofs
        ):
            raise ValueError("Housing.probe_dofs needs one (x, y, z) DOF triple per probe")
        if self.mount_stiffness.shape[0] != len(self.mount_dofs):
            raise ValueError("Housing.mount_stiffness needs one value per mount DOF")
        dofs = [*np.ravel(self.shell_dofs), *np.ravel(self.probe_dofs), *self.mount_dofs]
        bad = [int(i) for i in dofs if not 0 <= int(i) < n]
        if bad:
            raise ValueError(f"Housing interface DOFs {bad} out of range 0..{n - 1}")
        require_nonnegative("Housing.mount_stiffness", self.mount_stiffness)
        require_nonnegative("Housing.damping_ratio", self.damping_ratio)
        if is_concrete((self.M, self.K_structure)):
            for name in ("M", "K_structure"):
                A = np.asarray(getattr(self, name))
                if not np.all(np.isfinite(A)):
                    raise ValueError(f"Housing.{name} must be finite")
                if not np.allclose(A, A.T, rtol=0.0, atol=1e-10 * np.abs(A).max()):
                    raise ValueError(f"Housing.{name} must be symmetric")

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def K(self):
        index = np.asarray(self.mount_dofs, dtype=int)
        return self.K_structure.at[index, index].add(self.mount_stiffness)

    @property
    def C(self):
        return modal_damping_matrix(self.M, self.K, self.damping_ratio)

    @property
    def G(self):
        return jnp.zeros_like(self.M)

    @property
    def K_acc(self):
        return jnp.zeros_like(self.M)

    @property
    def shell_dof_vector(self) -> tuple[int, ...]:
        """Shell DOFs flattened in (bearing, axis) order: ``(c_x, c_y, t_x, t_y)``."""
        return tuple(i for pair in self.shell_dofs for i in pair)


# --- mode labels ----------------------------------------------------------------------

BENDING_SHARE = 0.3  # a section's mean translation / its largest nodal one, for "bending"
_ROMAN = ("I", "II", "III", "IV", "V", "VI", "VII", "VIII")


class HousingModeLabels(eqx.Module):
    """What each housing mode looks like, in the paper's terms (Sec. 2.2, Fig. 2).

    Per mode (ascending frequency): ``kind`` ``"bending"`` (the sections translate
    laterally) or ``"other"`` (torsion, axial, local); ``direction`` of the dominant
    section translation (``"x"``, ``"y"``, ``"z"``); ``phase`` ``"in"`` / ``"out"``
    (sign of the compressor and turbine sections' translations along it);
    ``moving_most`` the section with the larger mean translation; ``name``
    ``"Mode-in I"``, ``"Mode-in II"``, ``"Mode-out I"``, ... numbering the bending
    modes of each phase by frequency, ``"other"`` otherwise. ``section_amplitude``
    ``(n_modes, 2)`` the sections' mean translations and ``shell_participation``
    ``(n_modes, n_bearing)`` each shell's lateral displacement, both relative to the
    larger section amplitude (so a shell near a node has a small value). Strings are
    static: labelling needs concrete mode shapes.
    """

    frequencies_hz: Float[Array, " n_modes"]
    section_amplitude: Float[Array, "n_modes 2"]
    shell_participation: Float[Array, "n_modes n_bearing"]
    name: tuple[str, ...] = eqx.field(static=True)
    kind: tuple[str, ...] = eqx.field(static=True)
    direction: tuple[str, ...] = eqx.field(static=True)
    phase: tuple[str, ...] = eqx.field(static=True)
    moving_most: tuple[str, ...] = eqx.field(static=True)

    def index(self, name: str) -> int:
        """Mode index of the mode called ``name`` (e.g. ``"Mode-out I"``)."""
        if name not in self.name:
            raise ValueError(f"no mode named {name!r}; modes: {sorted(set(self.name))}")
        return self.name.index(name)

    def table(self, n_modes=None):
        """Rows ``{"mode", "name", "frequency_hz", "direction", "phase", ...}``."""
        rows = []
        for k in range(len(self.name) if n_modes is None else n_modes):
            rows.append({
                "mode": k,
                "name": self.name[k],
                "frequency_hz": float(self.frequencies_hz[k]),
                "kind": self.kind[k],
                "direction": self.direction[k],
                "phase": self.phase[k],
                "moving_most": self.moving_most[k],
                "shell_participation": [float(v) for v in self.shell_participation[k]],
            })
        return rows


def real_mode_shapes(shapes):
    """Real mode shapes: each complex column turned by the phase of its largest entry."""
    shapes = np.asarray(shapes)
    if not np.iscomplexobj(shapes):
        return shapes
    largest = shapes[np.argmax(np.abs(shapes), axis=0), np.arange(shapes.shape[1])]
    return (shapes * (np.conj(largest) / np.abs(largest))[None, :]).real


def label_mode_shapes(housing, frequencies_hz, shapes, sections=("compressor", "turbine")):
    """Label mode shapes ``(n_dof, n_modes)`` of ``housing``; see :class:`HousingModeLabels`."""
    geometry = housing.geometry
    names = dict(geometry.sections) if geometry is not None else {}
    missing = [s for s in sections if s not in names]
    if missing:
        raise ValueError(f"housing.geometry has no sections {missing} to label modes by")
    shapes = real_mode_shapes(shapes)
    moves = np.asarray(geometry.translations(shapes))  # (n_nodes, 3, n_modes)
    mean = np.stack([moves[list(names[s])].mean(axis=0) for s in sections])  # (2, 3, m)
    peak = np.stack([np.linalg.norm(moves[list(names[s])], axis=1).max(axis=0)
                     for s in sections])  # (2, m)
    amplitude = np.linalg.norm(mean, axis=1)  # (2, m)
    larger = np.maximum(amplitude.max(axis=0), np.finfo(float).tiny)
    shells = np.linalg.norm(shapes[np.asarray(housing.shell_dofs, dtype=int)], axis=1)
    name, kind, direction, phase, moving = [], [], [], [], []
    count = {"in": 0, "out": 0}
    for k in range(shapes.shape[1]):
        ref = int(np.argmax(amplitude[:, k]))
        axis = int(np.argmax(np.abs(mean[ref, :, k])))
        bending = axis < 2 and amplitude[ref, k] >= BENDING_SHARE * peak[ref, k]
        ph = "in" if mean[0, axis, k] * mean[1, axis, k] > 0 else "out"
        direction.append("xyz"[axis])
        moving.append(sections[ref])
        kind.append("bending" if bending else "other")
        phase.append(ph if bending else "-")
        if bending:
            count[ph] += 1
            name.append(f"Mode-{ph} {_ROMAN[min(count[ph], len(_ROMAN)) - 1]}")
        else:
            name.append("other")
    return HousingModeLabels(
        frequencies_hz=jnp.asarray(frequencies_hz, dtype=float),
        section_amplitude=jnp.asarray((amplitude / larger).T),
        shell_participation=jnp.asarray((shells / larger).T),
        name=tuple(name),
        kind=tuple(kind),
        direction=tuple(direction),
        phase=tuple(phase),
        moving_most=tuple(moving),
    )


def label_housing_modes(housing, modal_result, sections=("compressor", "turbine")):
    """Labels of the modes of ``rotorjax.modal_analysis(housing)``."""
    return label_mode_shapes(housing, modal_result.frequencies_hz, modal_result.mode_shapes,
                             sections)


def most_similar_modes(M, reference_shapes, shapes):
    """Index of the mode in ``shapes`` ``(n_dof, n)`` most like each column of
    ``reference_shapes`` ``(n_dof, m)``: the largest mass-weighted overlap
    ``|phi_ref^T M phi|`` (the modal assurance criterion weighted by the mass matrix,
    Allemang, "The modal assurance criterion -- twenty years of use and abuse", Sound
    and Vibration 37(8), 2003). A mode so followed keeps its identity where it crosses
    another one. Works on NumPy and JAX arrays (under jit: piecewise constant)."""
    overlap = abs(reference_shapes.T @ M @ shapes)
    return overlap.argmax(axis=1)
