"""rotorjax: differentiable nonlinear rotordynamics of turbochargers on JAX.

Importing the package enables float64 in JAX (the dynamics need it, see
docs/numerics.md), runs XLA on the CPU with one thread per device unless told otherwise
(rotorjax._runtime) and prints nothing. The public API is re-exported flat here;
each name lives in one small module of its own.
"""

from rotorjax._runtime import configure_xla_threads as _configure_xla_threads

_configure_xla_threads()

import jax as _jax  # noqa: E402

_jax.config.update("jax_enable_x64", True)

from rotorjax._version import __version__ as __version__  # noqa: E402
from rotorjax.model.structure import LinearStructure as LinearStructure  # noqa: E402

# --- foundation: rotor FE, modal analysis, Craig-Bampton (issue 2) ---
from rotorjax.model.disk import Disk as Disk  # noqa: E402
from rotorjax.model.disk import PointMass as PointMass  # noqa: E402
from rotorjax.model.disk import Unbalance as Unbalance  # noqa: E402
from rotorjax.model.linear_bearing import LinearBearing as LinearBearing  # noqa: E402
from rotorjax.model.materials import Material as Material  # noqa: E402
from rotorjax.model.rotor import Rotor as Rotor  # noqa: E402
from rotorjax.model.shaft import Shaft as Shaft  # noqa: E402
from rotorjax.presets import REFERENCE_ROTOR_NODES as REFERENCE_ROTOR_NODES  # noqa: E402
from rotorjax.presets import reference_rotor as reference_rotor  # noqa: E402
from rotorjax.reduction.craig_bampton import craig_bampton as craig_bampton  # noqa: E402
from rotorjax.reduction.craig_bampton import reduction_error as reduction_error  # noqa: E402
from rotorjax.reduction.modal import CampbellResult as CampbellResult  # noqa: E402
from rotorjax.reduction.modal import ModalResult as ModalResult  # noqa: E402
from rotorjax.reduction.modal import campbell as campbell  # noqa: E402
from rotorjax.reduction.modal import modal_analysis as modal_analysis  # noqa: E402
from rotorjax.reduction.reduced_model import ReducedModel as ReducedModel  # noqa: E402

# --- films and floating ring bearings (issue 3) ---
from rotorjax.analysis.bearing_equilibrium import FilmEquilibrium as FilmEquilibrium  # noqa: E402
from rotorjax.analysis.bearing_equilibrium import (  # noqa: E402
    FloatingRingEquilibrium as FloatingRingEquilibrium,
)
from rotorjax.analysis.bearing_equilibrium import static_equilibrium as static_equilibrium  # noqa: E402
from rotorjax.analysis.linearise import FilmCoefficients as FilmCoefficients  # noqa: E402
from rotorjax.analysis.linearise import (  # noqa: E402
    FloatingRingCoefficients as FloatingRingCoefficients,
)
from rotorjax.analysis.linearise import linearise as linearise  # noqa: E402
from rotorjax.model.films import Film as Film  # noqa: E402
from rotorjax.model.films import FilmResult as FilmResult  # noqa: E402
from rotorjax.model.films import film_state as film_state  # noqa: E402
from rotorjax.model.films import short_bearing_force as short_bearing_force  # noqa: E402
from rotorjax.model.floating_ring import BearingForces as BearingForces  # noqa: E402
from rotorjax.model.floating_ring import FloatingRingBearing as FloatingRingBearing  # noqa: E402

# --- run-up engine, speed profiles, results (issue 4) ---
from rotorjax.dynamics.rosenbrock import Rodas4 as Rodas4
from rotorjax.dynamics.rosenbrock import Rodas5P as Rodas5P
from rotorjax.dynamics.runup import RunUpError as RunUpError
from rotorjax.io.runs import run_up as run_up
from rotorjax.dynamics.solve import SolverSettings as SolverSettings
from rotorjax.dynamics.solve import WindowSolution as WindowSolution
from rotorjax.dynamics.solve import solve_window as solve_window
from rotorjax.dynamics.speed import AbstractSpeedProfile as AbstractSpeedProfile
from rotorjax.dynamics.speed import ConstantSpeed as ConstantSpeed
from rotorjax.dynamics.speed import LinearRamp as LinearRamp
from rotorjax.dynamics.speed import TabulatedSpeed as TabulatedSpeed
from rotorjax.dynamics.system import RunUpSystem as RunUpSystem
from rotorjax.dynamics.system import build_system as build_system
from rotorjax.io.results import RunUpResult as RunUpResult
from rotorjax.model.turbocharger import Turbocharger as Turbocharger

# --- analysis of run-ups: waterfall, Sub 1/2/3 (issue 4) ---
from rotorjax.analysis.subsync import SubsyncResult as SubsyncResult  # noqa: E402
from rotorjax.analysis.subsync import classify_subsynchronous as classify_subsynchronous  # noqa: E402
from rotorjax.analysis.waterfall import WaterfallResult as WaterfallResult  # noqa: E402
from rotorjax.analysis.waterfall import signal_waterfall as signal_waterfall  # noqa: E402
from rotorjax.analysis.waterfall import stft as stft  # noqa: E402
from rotorjax.analysis.waterfall import waterfall as waterfall  # noqa: E402
from rotorjax.analysis.waterfall import whirl_signal as whirl_signal  # noqa: E402
from rotorjax.plots.runup import plot_runup as plot_runup  # noqa: E402

# --- housing (issue 5) ---
from rotorjax.analysis.resonance import HousingResonances as HousingResonances  # noqa: E402
from rotorjax.analysis.resonance import find_housing_resonances as find_housing_resonances  # noqa: E402
from rotorjax.dynamics.housing_response import HousingResponse as HousingResponse  # noqa: E402
from rotorjax.dynamics.housing_response import housing_response as housing_response  # noqa: E402
from rotorjax.io.fe_import import FEModel as FEModel  # noqa: E402
from rotorjax.io.fe_import import housing_from_fe as housing_from_fe  # noqa: E402
from rotorjax.io.fe_import import read_fe_model as read_fe_model  # noqa: E402
from rotorjax.io.fe_import import write_fe_model as write_fe_model  # noqa: E402
from rotorjax.io.solid_housing import solid_housing_model as solid_housing_model  # noqa: E402
from rotorjax.model.beam_frame import BeamFrame as BeamFrame  # noqa: E402
from rotorjax.model.beam_frame import FrameSection as FrameSection  # noqa: E402
from rotorjax.model.beam_frame import frame_matrices as frame_matrices  # noqa: E402
from rotorjax.model.housing import Housing as Housing  # noqa: E402
from rotorjax.model.housing import HousingGeometry as HousingGeometry  # noqa: E402
from rotorjax.model.housing import HousingModeLabels as HousingModeLabels  # noqa: E402
from rotorjax.model.housing import HousingModes as HousingModes  # noqa: E402
from rotorjax.model.housing import ReducedHousing as ReducedHousing  # noqa: E402
from rotorjax.model.housing import label_housing_modes as label_housing_modes  # noqa: E402
from rotorjax.model.housing import reduce_housing as reduce_housing  # noqa: E402
from rotorjax.model.housing_frame import HousingFrameParams as HousingFrameParams  # noqa: E402
from rotorjax.model.housing_frame import build_housing_frame as build_housing_frame  # noqa: E402
from rotorjax.model.housing_frame import passenger_car_housing as passenger_car_housing  # noqa: E402
from rotorjax.model.housing_frame import tune_housing_frame as tune_housing_frame  # noqa: E402
from rotorjax.plots.housing import plot_housing_modes as plot_housing_modes  # noqa: E402
from rotorjax.plots.housing import plot_housing_response as plot_housing_response  # noqa: E402
from rotorjax.reduction.sparse_craig_bampton import (  # noqa: E402
    sparse_craig_bampton as sparse_craig_bampton,
)

# --- design optimisation (issue 5) ---
from rotorjax.analysis.design import ClearanceObjective as ClearanceObjective  # noqa: E402
from rotorjax.analysis.design import HousingDesign as HousingDesign  # noqa: E402
from rotorjax.analysis.design import ObjectiveTerms as ObjectiveTerms  # noqa: E402
from rotorjax.analysis.design import band_clearance_loss as band_clearance_loss  # noqa: E402
from rotorjax.analysis.design import excitation_band as excitation_band  # noqa: E402
from rotorjax.analysis.design import followed_modes as followed_modes  # noqa: E402
from rotorjax.analysis.design import line_amplitude as line_amplitude  # noqa: E402
from rotorjax.analysis.design import nearest_sides as nearest_sides  # noqa: E402
from rotorjax.analysis.design import optimise_housing as optimise_housing  # noqa: E402
from rotorjax.analysis.design import sub2_band as sub2_band  # noqa: E402

# --- whirl-branch predictor: linear stability map, Hopf points, harmonic balance (issue 13) ---
from rotorjax.analysis.stability_map import HopfPoint as HopfPoint  # noqa: E402
from rotorjax.analysis.stability_map import LinearStability as LinearStability  # noqa: E402
from rotorjax.analysis.stability_map import StabilityMap as StabilityMap  # noqa: E402
from rotorjax.analysis.stability_map import hopf_speed as hopf_speed  # noqa: E402
from rotorjax.analysis.stability_map import linear_stability as linear_stability  # noqa: E402
from rotorjax.analysis.stability_map import stability_map as stability_map  # noqa: E402
from rotorjax.analysis.system_equilibrium import (  # noqa: E402
    SystemEquilibrium as SystemEquilibrium,
)
from rotorjax.analysis.system_equilibrium import system_equilibrium as system_equilibrium  # noqa: E402
from rotorjax.analysis.whirl_branches import WhirlBranch as WhirlBranch  # noqa: E402
from rotorjax.analysis.whirl_branches import WhirlBranches as WhirlBranches  # noqa: E402
from rotorjax.analysis.whirl_branches import WhirlOrbit as WhirlOrbit  # noqa: E402
from rotorjax.analysis.whirl_branches import whirl_branches as whirl_branches  # noqa: E402
from rotorjax.analysis.whirl_branches import whirl_orbit as whirl_orbit  # noqa: E402
