"""Housing response of a run-up and its resonance table (paper Secs. 3.1.2 and 3.2).

Two ways to the housing motion, one analysis after them:

- decoupled (sequential): the shell forces of a rigid-shell run-up drive the linear
  housing (:func:`rotorjax.dynamics.housing_response.housing_response`);
- coupled: the shell displacements come straight out of the coupled run-up.
"""

import jax.numpy as jnp
import numpy as np

from rotorjax.analysis.resonance import find_housing_resonances
from rotorjax.analysis.waterfall import as_dataset
from rotorjax.dynamics.coupling import Coupling
from rotorjax.dynamics.housing_response import HousingResponse, housing_response
from rotorjax.model.housing import label_housing_modes
from rotorjax.reduction.modal import modal_analysis


def decoupled_housing_response(reduced_housing, result) -> HousingResponse:
    """Drive ``reduced_housing`` with the shell forces recorded by a rigid-shell run-up
    (a ``RunUpResult`` or its Dataset, docs/results.md: ``shell_force``, ``time``,
    ``clearance_outer``, ``speed_hz``)."""
    data = as_dataset(result)
    if "shell_force" not in data:
        raise ValueError("result: the run-up Dataset has no 'shell_force' (docs/results.md)")
    return housing_response(
        reduced_housing, data["shell_force"].transpose("time", "bearing", "axis").values,
        times=data["time"].values, clearance_outer=data["clearance_outer"].values,
        speed_hz=data["speed_hz"].values if "speed_hz" in data else None)


def coupled_housing_response(result) -> HousingResponse:
    """The bearing-shell and housing-probe motion recorded by a coupled run-up."""
    data = as_dataset(result)
    return HousingResponse(
        time=jnp.asarray(data["time"].values),
        shell_disp=jnp.asarray(data["shell_disp"].values),
        probe_disp=jnp.asarray(data["housing_probe_disp"].values),
        clearance_outer=jnp.asarray(data["clearance_outer"].values),
        speed_hz=jnp.asarray(data["speed_hz"].values),
        bearing_names=tuple(str(b) for b in data["bearing"].values),
        probe_names=tuple(str(p) for p in data["housing_probe"].values),
    )


def housing_analysis(result, housing, reduced_housing, subsync, coupling: Coupling | str):
    """Housing response, mode labels and resonance peaks of a run-up.

    ``coupling`` (a :class:`rotorjax.Coupling` or its name) ``"decoupled"``: drive
    ``reduced_housing`` with the recorded shell forces of a rigid-shell ``result``;
    ``"coupled"``: read the shell motion of a coupled ``result``. Returns
    ``(response, labels, resonances)``.
    """
    coupling = Coupling.parse(coupling)
    if coupling is Coupling.DECOUPLED:
        response = decoupled_housing_response(reduced_housing, result)
    elif coupling is Coupling.COUPLED:
        response = coupled_housing_response(result)
    else:
        raise ValueError(f"coupling must be 'decoupled' or 'coupled', got {coupling.value!r}")
    labels = label_housing_modes(housing, modal_analysis(housing))
    resonances = find_housing_resonances(response, labels, subsync_tracks=subsync)
    return response, labels, resonances


def housing_summary(response, resonances) -> dict:
    """The summary.json entries of a housing analysis."""
    deformation = np.asarray(response.shell_deformation_percent)
    return {
        "housing_resonances": resonances.table(),
        "max_shell_deformation_percent": {
            name: float(deformation[:, b].max()) for b, name in enumerate(response.bearing_names)
        },
        "background_shell_deformation_percent": {
            name: float(resonances.background_percent[b])
            for b, name in enumerate(response.bearing_names)
        },
    }
