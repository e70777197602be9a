"""Housing design against the "constant tone": eigenfrequencies out of the Sub 2 band.

The seed paper's conclusion (Sec. 4): the Sub 2 whirl of the inner films is the
critical excitation of the housing, and a housing eigenfrequency inside the band of
frequencies that Sub 2 sweeps over the run-up magnifies it (a broad resonance, the
"constant tone", where Sub 2 changes slowly with speed); "the turbocharger design
demands to avoid magnification ... by shifting the housing's eigenfrequencies out of
the Sub 2 excitation frequency range". This package does that with gradients, one
stage per module (every name is importable from ``rotorjax.analysis.design``):

1. ``band``: :func:`sub2_band`, the band ``(low, high)`` [Hz] swept by Sub 2 in a
   run-up (from the tracks of :func:`rotorjax.classify_subsynchronous`; NumPy analysis
   of a finished result); :func:`excitation_band` spans several regimes.
2. ``clearance``: :func:`band_clearance_loss`, a smooth exterior penalty on
   eigenfrequencies inside the band widened by a margin, in log frequency.
3. ``objective``: :class:`ClearanceObjective`, that penalty for chosen modes of the
   beam-frame housing (:func:`rotorjax.build_housing_frame`), followed by their shapes,
   as a function of the logarithms of chosen :class:`rotorjax.HousingFrameParams`
   fields, plus a ridge on the parameter changes and on the change of the housing
   mass; a pure pytree callable (``jit``, ``grad``, ``vmap``).
4. ``optimiser``: :func:`optimise_housing`, Adam (optax) on that objective with box
   bounds on the parameter changes, returning a :class:`HousingDesign` with the
   history.
5. ``line_check``: :func:`line_amplitude`, the check by re-simulation -- the shell
   response at the Sub 2 frequency over the run-up (e.g. before and after the design
   change).

Which way each mode moves (``sides``): to the band edge that is nearer in *log*
frequency (:func:`nearest_sides`). An eigenfrequency ``f ~ sqrt(k / m)`` changes by
``d log f = (d log k - d log m) / 2``, so the relative frequency change measures the
relative change of stiffness or mass needed: the nearer edge in log frequency is the
cheaper design change. Modes already outside the band get the side they lie on, so the
penalty keeps them there while the others move (the parameters couple the modes).
Cheaper is not always better: a mode sent below Sub 2 may land in the band of Sub 3
(the outer-film whirl, lower in frequency), so the band to clear should span every
whirl the mode must avoid (:func:`excitation_band` of ``("sub2", "sub3")``), or the
``sides`` be given.

Transforms: the loss and the objective work under ``jit``, ``grad``, ``vmap`` and
``vmap(grad(...))`` (a batch of design gradients in one compiled call: the eigenproblem's
derivative, :func:`rotorjax.linalg.eigen.generalized_eigh`, is free of the batched
triangular solves that deadlock XLA:CPU in jax 0.10.2, docs/gradients.md).
"""

from rotorjax.analysis.design.band import excitation_band as excitation_band
from rotorjax.analysis.design.band import sub2_band as sub2_band
from rotorjax.analysis.design.clearance import DEFAULT_MARGIN_HZ as DEFAULT_MARGIN_HZ
from rotorjax.analysis.design.clearance import DEFAULT_SHARPNESS as DEFAULT_SHARPNESS
from rotorjax.analysis.design.clearance import band_clearance_loss as band_clearance_loss
from rotorjax.analysis.design.clearance import nearest_sides as nearest_sides
from rotorjax.analysis.design.line_check import line_amplitude as line_amplitude
from rotorjax.analysis.design.objective import DEFAULT_MASS_WEIGHT as DEFAULT_MASS_WEIGHT
from rotorjax.analysis.design.objective import (
    DEFAULT_PARAMETER_WEIGHT as DEFAULT_PARAMETER_WEIGHT,
)
from rotorjax.analysis.design.objective import DESIGN_MODES as DESIGN_MODES
from rotorjax.analysis.design.objective import DESIGN_PARAMETERS as DESIGN_PARAMETERS
from rotorjax.analysis.design.objective import ClearanceObjective as ClearanceObjective
from rotorjax.analysis.design.objective import ObjectiveTerms as ObjectiveTerms
from rotorjax.analysis.design.objective import followed_modes as followed_modes
from rotorjax.analysis.design.objective import resolve_modes as resolve_modes
from rotorjax.analysis.design.objective import scaled_params as scaled_params
from rotorjax.analysis.design.optimiser import DEFAULT_BOUNDS as DEFAULT_BOUNDS
from rotorjax.analysis.design.optimiser import HousingDesign as HousingDesign
from rotorjax.analysis.design.optimiser import optimise_housing as optimise_housing
