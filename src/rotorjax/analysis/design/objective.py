"""The housing design objective: band clearance of chosen modes of the beam-frame housing.

:class:`ClearanceObjective` is the penalty of :mod:`rotorjax.analysis.design.clearance`
for chosen modes of :func:`rotorjax.build_housing_frame`, followed by their shapes, as
a function of the logarithms of chosen :class:`rotorjax.HousingFrameParams` fields,
plus a ridge on the parameter changes and on the change of the housing mass; a pure
pytree callable (``jit``, ``grad``, ``vmap``).
"""

import dataclasses
from collections.abc import Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from rotorjax.analysis.design.clearance import (
    DEFAULT_MARGIN_HZ,
    DEFAULT_SHARPNESS,
    band_clearance_loss,
    nearest_sides,
    widened_log_edges,
)
from rotorjax.linalg.eigen import undamped_modes
from rotorjax.model.housing import label_mode_shapes, most_similar_modes
from rotorjax.model.housing_frame import (
    HousingFrameParams,
    build_housing_frame,
    housing_frame_mass,
)
from rotorjax.model.validation import is_concrete

DESIGN_PARAMETERS = ("outlet_width_x", "outlet_height_y", "outlet_wall", "neck_width_x",
                     "neck_height_y", "neck_wall")
"""Default design variables: the cross-sections of the outlet duct (the mount at the
turbine outlet, which sets Mode-in I) and of the neck between bearing and turbine
housing (which sets Mode-out I) -- dimensions a housing designer can change without
moving the bearings or the volutes."""
DESIGN_MODES = ("Mode-in I", "Mode-out I")
"""Default modes to keep out of the band: the two the paper sees excited by Sub 2
(Mode-in II has its node at the bearings and is hardly excited, paper Sec. 3.1.2)."""
DEFAULT_PARAMETER_WEIGHT = 0.1
"""Ridge weight on ``sum log(p / p_0)^2``: with the penalty's unit slope inside the band,
a converged mode sits a few ``s`` beyond the widened edge (where the penalty's slope
``sigmoid(v / s)`` balances the ridge)."""
DEFAULT_MASS_WEIGHT = 0.1
"""Ridge weight on ``log(m / m_0)^2`` of the housing mass."""


def _check_names(params, names):
    fields = {f.name for f in dataclasses.fields(params)}
    for name in names:
        if name not in fields or name == "clamped" or np.shape(getattr(params, name)) != ():
            raise ValueError(f"names: {name!r} is not a scalar float field of "
                             "HousingFrameParams")


def scaled_params(params: HousingFrameParams, names, log_ratio) -> HousingFrameParams:
    """``params`` with each field ``names[i]`` multiplied by ``exp(log_ratio[i])``."""
    log_ratio = jnp.asarray(log_ratio, dtype=float)
    values = [getattr(params, n) * jnp.exp(log_ratio[i]) for i, n in enumerate(names)]
    return eqx.tree_at(lambda p: [getattr(p, n) for n in names], params, values)


def followed_modes(params: HousingFrameParams, reference_shapes):
    """``(frequencies_hz, index)`` of the modes of ``build_housing_frame(params)`` most
    like ``reference_shapes`` ``(n_dof, n_modes)``.

    Each reference picks its most similar mode
    (:func:`rotorjax.model.housing.most_similar_modes`), so a mode keeps its identity
    when it crosses another one (Mode-in I rising past Mode-in II). The choice is
    piecewise constant, the frequency differentiable.
    """
    housing = build_housing_frame(params)
    omega, shapes = undamped_modes(housing.M, housing.K)
    index = most_similar_modes(housing.M, reference_shapes, shapes)
    return omega[index] / (2.0 * jnp.pi), index


def resolve_modes(params: HousingFrameParams, modes: Sequence[str | int]):
    """``(shapes (n_dof, n_modes), frequencies_hz, names)`` of ``modes`` of the housing
    ``build_housing_frame(params)``: labels such as ``"Mode-out I"``
    (:func:`rotorjax.model.housing.label_mode_shapes`) or indices of the ascending
    spectrum. Concrete values only (labels are strings)."""
    housing = build_housing_frame(params)
    omega, shapes = (np.asarray(a) for a in undamped_modes(housing.M, housing.K))
    frequencies = omega / (2.0 * np.pi)
    labels = label_mode_shapes(housing, frequencies, shapes)
    index = [labels.index(m) if isinstance(m, str) else int(m) for m in modes]
    if not index:
        raise ValueError("modes: choose at least one mode")
    return shapes[:, index], frequencies[index], tuple(labels.name[k] for k in index)


class ObjectiveTerms(eqx.Module):
    """The parts of one objective evaluation: the clearance penalty, the ridge terms,
    the followed eigenfrequencies [Hz] and their positions in the ascending spectrum,
    and the housing mass [kg]."""

    clearance: Float[Array, ""]
    regularisation: Float[Array, ""]
    frequencies_hz: Float[Array, " n_modes"]
    mode_index: Int[Array, " n_modes"]
    mass_kg: Float[Array, ""]


class ClearanceObjective(eqx.Module):
    """Band clearance of chosen housing modes as a function of log parameter ratios.

    ``objective(log_ratio) -> (loss, ObjectiveTerms)`` with ``log_ratio[i] =
    log(p_i / p_i0)`` for the fields ``names`` of the start design ``params``:

        loss = band_clearance_loss(f, band, margin_hz, sides)
               + parameter_weight * sum_i log_ratio_i^2
               + mass_weight * log(m / m_0)^2,

    with the undamped eigenfrequencies ``f`` of the modes of
    :func:`rotorjax.build_housing_frame` that follow the start design's ``modes``
    (:func:`followed_modes`) and the frame mass ``m``. The ridge (Tikhonov) terms keep
    the design near the start: among the changes that clear the band, small relative
    ones, and little added mass. ``sides`` default: :func:`nearest_sides` of the start
    frequencies. Construct it with concrete values (the modes are found by their
    labels); the call is pure: jit, grad and vmap over ``log_ratio`` and the float
    leaves.
    """

    params: HousingFrameParams
    reference_shapes: Float[Array, "n_dof n_modes"]
    band: Float[Array, "2"]
    margin_hz: Float[Array, ""]
    sides: Float[Array, " n_modes"]
    parameter_weight: Float[Array, ""]
    mass_weight: Float[Array, ""]
    sharpness: Float[Array, ""]
    names: tuple[str, ...] = eqx.field(static=True)
    mode_names: tuple[str, ...] = eqx.field(static=True)

    def __init__(self, params, band, *, names=DESIGN_PARAMETERS, modes=DESIGN_MODES,
                 sides=None, margin_hz=DEFAULT_MARGIN_HZ,
                 parameter_weight=DEFAULT_PARAMETER_WEIGHT, mass_weight=DEFAULT_MASS_WEIGHT,
                 sharpness=DEFAULT_SHARPNESS):
        _check_names(params, names)
        shapes, frequencies, self.mode_names = resolve_modes(params, modes)
        self.params = params
        self.reference_shapes = jnp.asarray(shapes)
        self.band = jnp.asarray(band, dtype=float)
        self.margin_hz = jnp.asarray(margin_hz, dtype=float)
        self.names = tuple(names)
        if sides is None:
            sides = nearest_sides(frequencies, self.band, self.margin_hz)
        self.sides = jnp.broadcast_to(jnp.asarray(sides, dtype=float), frequencies.shape)
        self.parameter_weight = jnp.asarray(parameter_weight, dtype=float)
        self.mass_weight = jnp.asarray(mass_weight, dtype=float)
        self.sharpness = jnp.asarray(sharpness, dtype=float)

    def __check_init__(self):
        widened_log_edges(self.band, self.margin_hz)
        if is_concrete(self.sides) and not np.all(np.abs(np.asarray(self.sides)) == 1.0):
            raise ValueError(f"sides: each must be -1 or +1, got {np.asarray(self.sides)}")

    def __call__(self, log_ratio):
        design = scaled_params(self.params, self.names, log_ratio)
        frequencies, index = followed_modes(design, self.reference_shapes)
        mass = housing_frame_mass(design)
        clearance = band_clearance_loss(frequencies, self.band, self.margin_hz,
                                        sides=self.sides, sharpness=self.sharpness)
        regularisation = (self.parameter_weight * jnp.sum(jnp.asarray(log_ratio) ** 2)
                          + self.mass_weight
                          * jnp.log(mass / housing_frame_mass(self.params)) ** 2)
        return clearance + regularisation, ObjectiveTerms(clearance, regularisation,
                                                          frequencies, index, mass)

    @eqx.filter_jit
    def value_and_grad(self, log_ratio):
        """``((loss, ObjectiveTerms), d loss / d log_ratio)``, jit-compiled once per
        structure (names, modes) and shared by every objective of that structure."""
        return jax.value_and_grad(self, has_aux=True)(log_ratio)
