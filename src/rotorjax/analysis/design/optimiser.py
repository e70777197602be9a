"""The housing design by gradient descent: Adam (optax) on the clearance objective.

:func:`optimise_housing` minimises the
:class:`rotorjax.analysis.design.objective.ClearanceObjective`
with box bounds on the parameter changes and returns a :class:`HousingDesign` with the
history.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jaxtyping import Array, Float, Int
from tqdm.auto import tqdm

from rotorjax.analysis.design.clearance import DEFAULT_MARGIN_HZ, DEFAULT_SHARPNESS
from rotorjax.analysis.design.objective import (
    DEFAULT_MASS_WEIGHT,
    DEFAULT_PARAMETER_WEIGHT,
    DESIGN_MODES,
    DESIGN_PARAMETERS,
    ClearanceObjective,
    scaled_params,
)
from rotorjax.model.housing_frame import HousingFrameParams

DEFAULT_BOUNDS = (0.5, 2.0)
"""Each design parameter stays within these factors of its start value."""


class HousingDesign(eqx.Module):
    """Result of :func:`optimise_housing`: the designs and the optimisation history.

    ``objective``: the :class:`ClearanceObjective` minimised (start design, band,
    margin, sides, weights, parameter and mode names); ``params``: the optimised
    :class:`rotorjax.HousingFrameParams`, ``log_ratio`` its ``log(p / p_0)`` of the
    fields ``objective.names``. History, one row per step plus the final design
    (``steps + 1`` rows): ``loss``, ``clearance``, ``frequencies_hz`` and
    ``mode_index`` (position in the ascending spectrum) of the followed modes
    ``(steps + 1, n_modes)``, ``mass_kg``.
    """

    objective: ClearanceObjective
    params: HousingFrameParams
    log_ratio: Float[Array, " n_params"]
    loss: Float[Array, " n_rows"]
    clearance: Float[Array, " n_rows"]
    frequencies_hz: Float[Array, "n_rows n_modes"]
    mode_index: Int[Array, "n_rows n_modes"]
    mass_kg: Float[Array, " n_rows"]

    @property
    def initial_params(self) -> HousingFrameParams:
        """The start design."""
        return self.objective.params

    @property
    def cleared(self):
        """Per followed mode: is its final eigenfrequency outside the band (no margin)?"""
        f = np.asarray(self.frequencies_hz[-1])
        low, high = np.asarray(self.objective.band)
        return (f < low) | (f > high)

    def table(self):
        """Rows ``{"mode", "side", "before_hz", "after_hz", "index_before", "index_after",
        "cleared"}`` of the followed modes."""
        return [
            {"mode": name, "side": "below" if side < 0 else "above",
             "before_hz": float(self.frequencies_hz[0, i]),
             "after_hz": float(self.frequencies_hz[-1, i]),
             "index_before": int(self.mode_index[0, i]),
             "index_after": int(self.mode_index[-1, i]), "cleared": bool(self.cleared[i])}
            for i, (name, side) in enumerate(zip(self.objective.mode_names,
                                                 np.asarray(self.objective.sides)))
        ]

    def parameter_table(self):
        """Rows ``{"name", "before", "after", "ratio"}`` of the design parameters [SI]."""
        return [
            {"name": n, "before": float(getattr(self.initial_params, n)),
             "after": float(getattr(self.params, n)), "ratio": float(np.exp(self.log_ratio[i]))}
            for i, n in enumerate(self.objective.names)
        ]

    def plot(self, target=None):
        """Followed eigenfrequencies over the steps; see
        :func:`rotorjax.plots.design.plot_design`."""
        from rotorjax.plots.design import plot_design

        return plot_design(self, target)


def optimise_housing(params: HousingFrameParams, band, *, names=DESIGN_PARAMETERS,
                     modes=DESIGN_MODES, sides=None, margin_hz=DEFAULT_MARGIN_HZ,
                     steps=200, learning_rate=0.02, bounds=DEFAULT_BOUNDS,
                     parameter_weight=DEFAULT_PARAMETER_WEIGHT,
                     mass_weight=DEFAULT_MASS_WEIGHT, sharpness=DEFAULT_SHARPNESS,
                     progress=False) -> HousingDesign:
    """Move housing ``modes`` out of ``band`` by changing the fields ``names`` of ``params``.

    Minimises :class:`ClearanceObjective` over ``log(p / p_0)`` with Adam (Kingma and
    Ba, ICLR 2015; ``optax.adam``) for ``steps`` steps of ``learning_rate`` (in log
    units: about the largest relative change per step), projecting after each step onto
    the box ``bounds`` (factors on the start values). ``modes``: labels (found with
    :func:`rotorjax.model.housing.label_mode_shapes` on the start design) or indices
    of its ascending spectrum, followed by their shapes (:func:`followed_modes`);
    ``sides``: -1/+1 per mode, default the nearer edge in log frequency
    (:func:`nearest_sides`). Each step is one call of the jit-compiled
    :meth:`ClearanceObjective.value_and_grad`; the loop itself is Python (``progress``
    shows a tqdm bar).
    """
    lower, upper = bounds
    if not 0.0 < lower <= 1.0 <= upper:
        raise ValueError(f"bounds: need 0 < lower <= 1 <= upper (factors), got {bounds}")
    if steps < 0:
        raise ValueError(f"steps: must be >= 0, got {steps}")
    objective = ClearanceObjective(params, band, names=names, modes=modes, sides=sides,
                                   margin_hz=margin_hz, parameter_weight=parameter_weight,
                                   mass_weight=mass_weight, sharpness=sharpness)
    optimiser = optax.adam(optax.cosine_decay_schedule(learning_rate, max(steps, 1)))

    @jax.jit
    def update(log_ratio, gradient, state):
        change, state = optimiser.update(gradient, state, log_ratio)
        return jnp.clip(optax.apply_updates(log_ratio, change), np.log(lower),
                        np.log(upper)), state

    log_ratio = jnp.zeros(len(objective.names))
    state = optimiser.init(log_ratio)
    history = []
    bar = tqdm(total=steps, disable=not progress, desc="housing design")
    for _ in range(steps):
        (loss, terms), gradient = objective.value_and_grad(log_ratio)
        history.append((loss, terms))
        log_ratio, state = update(log_ratio, gradient, state)
        bar.update()
        bar.set_postfix(loss=f"{float(loss):.3e}")
    bar.close()
    history.append(objective.value_and_grad(log_ratio)[0])  # the same compiled function
    losses, terms = zip(*history)
    return HousingDesign(
        objective=objective,
        params=scaled_params(params, objective.names, log_ratio),
        log_ratio=log_ratio,
        loss=jnp.stack(losses),
        clearance=jnp.stack([t.clearance for t in terms]),
        frequencies_hz=jnp.stack([t.frequencies_hz for t in terms]),
        mode_index=jnp.stack([t.mode_index for t in terms]),
        mass_kg=jnp.stack([t.mass_kg for t in terms]),
    )
