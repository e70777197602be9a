"""rotorjax: differentiable nonlinear rotordynamics of turbochargers on JAX.

Importing the package enables float64 in JAX (the dynamics need it, see
docs/numerics.md), runs XLA on the CPU with one thread per device and each small loop compiled as one
kernel unless told otherwise (rotorjax._runtime: it starts JAX's backends on import) and prints nothing
(a ``RuntimeWarning`` where JAX had started its backends before the import, too early for
those settings). The public API is re-exported flat here;
grouped by topic below; each name lives in one small module of its own (the layers:
docs/architecture.md).
"""

import os as _os

from rotorjax._runtime import configure_xla_loops as _configure_xla_loops
from rotorjax._runtime import configure_xla_threads as _configure_xla_threads
from rotorjax._runtime import start_backends as _start_backends
from rotorjax._runtime import warn_if_started_too_early as _warn_if_started_too_early

_flags_before = _os.environ.get("XLA_FLAGS", "")
_configure_xla_loops()
_configure_xla_threads()

import jax as _jax  # noqa: E402
from jax._src import xla_bridge as _xla_bridge  # noqa: E402

_jax.config.update("jax_enable_x64", True)
_started_before = _xla_bridge.backends_are_initialized()
_start_backends()
_warn_if_started_too_early(_flags_before, _started_before)

from rotorjax._version import __version__ as __version__  # noqa: E402

# --- Models: rotor, bearings, housing, turbocharger ---
from rotorjax.model.structure import LinearStructure as LinearStructure  # noqa: E402
from rotorjax.model.disk import Disk as Disk  # noqa: E402
from rotorjax.model.disk import PointMass as PointMass  # noqa: E402
from rotorjax.model.disk import Unbalance as Unbalance  # noqa: E402
from rotorjax.model.linear_bearing import LinearBearing as LinearBearing  # noqa: E402
from rotorjax.model.materials import Material as Material  # noqa: E402
from rotorjax.model.rotor import Rotor as Rotor  # noqa: E402
from rotorjax.model.shaft import Shaft as Shaft  # noqa: E402
from rotorjax.presets import REFERENCE_ROTOR_NODES as REFERENCE_ROTOR_NODES  # noqa: E402
from rotorjax.presets import reference_rotor as reference_rotor  # noqa: E402
from rotorjax.model.films import Film as Film  # noqa: E402
from rotorjax.model.films import FilmResult as FilmResult  # noqa: E402
from rotorjax.model.films import film_state as film_state  # noqa: E402
from rotorjax.model.films import short_bearing_force as short_bearing_force  # noqa: E402
from rotorjax.model.films import film_temperature as film_temperature  # noqa: E402
from rotorjax.model.films import film_viscosity as film_viscosity  # noqa: E402
from rotorjax.model.film_thermal import FilmThermal as FilmThermal  # noqa: E402
from rotorjax.model.oil_viscosity import VogelViscosity as VogelViscosity  # noqa: E402
from rotorjax.model.floating_ring import BearingForces as BearingForces  # noqa: E402
from rotorjax.model.floating_ring import FloatingRingBearing as FloatingRingBearing  # noqa: E402
from rotorjax.model.turbocharger import Turbocharger as Turbocharger  # noqa: E402
from rotorjax.model.beam_frame import BeamFrame as BeamFrame  # noqa: E402
from rotorjax.model.beam_frame import FrameSection as FrameSection  # noqa: E402
from rotorjax.model.housing import Housing as Housing  # noqa: E402
from rotorjax.model.housing import HousingGeometry as HousingGeometry  # noqa: E402
from rotorjax.model.housing import HousingModeLabels as HousingModeLabels  # noqa: E402
from rotorjax.model.housing import label_housing_modes as label_housing_modes  # noqa: E402
from rotorjax.model.housing_source import HousingSource as HousingSource  # noqa: E402
from rotorjax.model.housing_frame import HousingFrameParams as HousingFrameParams  # noqa: E402
from rotorjax.model.housing_frame import build_housing_frame as build_housing_frame  # noqa: E402
from rotorjax.model.housing_frame import (  # noqa: E402
    passenger_car_housing as passenger_car_housing,
)
from rotorjax.model.parameter_paths import ParameterPathError as ParameterPathError  # noqa: E402
from rotorjax.model.parameter_paths import parameter_paths as parameter_paths  # noqa: E402
from rotorjax.model.parameter_paths import scale_parameters as scale_parameters  # noqa: E402
from rotorjax.model.parameter_paths import set_parameters as set_parameters  # noqa: E402

# --- Reduction and modal analysis ---
from rotorjax.reduction.craig_bampton import craig_bampton as craig_bampton  # noqa: E402
from rotorjax.reduction.craig_bampton import reduction_error as reduction_error  # noqa: E402
from rotorjax.reduction.modal import CampbellResult as CampbellResult  # noqa: E402
from rotorjax.reduction.modal import ModalResult as ModalResult  # noqa: E402
from rotorjax.reduction.modal import campbell as campbell  # noqa: E402
from rotorjax.reduction.modal import modal_analysis as modal_analysis  # noqa: E402
from rotorjax.reduction.reduced_model import ReducedModel as ReducedModel  # noqa: E402
from rotorjax.reduction.housing import HousingModes as HousingModes  # noqa: E402
from rotorjax.reduction.housing import ReducedHousing as ReducedHousing  # noqa: E402
from rotorjax.reduction.housing import reduce_housing as reduce_housing  # noqa: E402
from rotorjax.reduction.housing import (  # noqa: E402
    reduce_housing_source as reduce_housing_source,
)
from rotorjax.reduction.sparse_craig_bampton import (  # noqa: E402
    sparse_craig_bampton as sparse_craig_bampton,
)

# --- Bearings: static equilibrium and linearised coefficients ---
from rotorjax.analysis.bearing_equilibrium import FilmEquilibrium as FilmEquilibrium  # noqa: E402
from rotorjax.analysis.bearing_equilibrium import (  # noqa: E402
    FloatingRingEquilibrium as FloatingRingEquilibrium,
)
from rotorjax.analysis.bearing_equilibrium import (  # noqa: E402
    static_equilibrium as static_equilibrium,
)
from rotorjax.analysis.linearise import FilmCoefficients as FilmCoefficients  # noqa: E402
from rotorjax.analysis.linearise import (  # noqa: E402
    FloatingRingCoefficients as FloatingRingCoefficients,
)
from rotorjax.analysis.linearise import linearise as linearise  # noqa: E402

# --- Run-ups and sweeps ---
from rotorjax.dynamics.rosenbrock import Rodas4 as Rodas4  # noqa: E402
from rotorjax.dynamics.rosenbrock import Rodas5P as Rodas5P  # noqa: E402
from rotorjax.dynamics.runup import RunUpError as RunUpError  # noqa: E402
from rotorjax.io.runs import run_up as run_up  # noqa: E402
from rotorjax.dynamics.solve import SolverSettings as SolverSettings  # noqa: E402
from rotorjax.dynamics.solve import WindowSolution as WindowSolution  # noqa: E402
from rotorjax.dynamics.solve import solve_window as solve_window  # noqa: E402
from rotorjax.dynamics.speed import AbstractSpeedProfile as AbstractSpeedProfile  # noqa: E402
from rotorjax.dynamics.speed import ConstantSpeed as ConstantSpeed  # noqa: E402
from rotorjax.dynamics.speed import LinearRamp as LinearRamp  # noqa: E402
from rotorjax.dynamics.speed import TabulatedSpeed as TabulatedSpeed  # noqa: E402
from rotorjax.dynamics.coupling import Coupling as Coupling  # noqa: E402
from rotorjax.dynamics.system import RunUpSystem as RunUpSystem  # noqa: E402
from rotorjax.dynamics.system import build_system as build_system  # noqa: E402
from rotorjax.io.results import RunUpResult as RunUpResult  # noqa: E402
from rotorjax.dynamics.housing_response import HousingResponse as HousingResponse  # noqa: E402
from rotorjax.dynamics.housing_response import housing_response as housing_response  # noqa: E402
from rotorjax.io.sweeps import SweepResult as SweepResult  # noqa: E402
from rotorjax.io.sweeps import sweep as sweep  # noqa: E402

# --- Analysis of run-ups: waterfalls, Sub 1/2/3, order tracks, resonances, audio ---
from rotorjax.analysis.regimes import Regime as Regime  # noqa: E402
from rotorjax.analysis.subsync import SubsyncResult as SubsyncResult  # noqa: E402
from rotorjax.analysis.subsync import (  # noqa: E402
    classify_subsynchronous as classify_subsynchronous,
)
from rotorjax.analysis.waterfall import WaterfallResult as WaterfallResult  # noqa: E402
from rotorjax.analysis.waterfall import signal_waterfall as signal_waterfall  # noqa: E402
from rotorjax.analysis.waterfall import stft as stft  # noqa: E402
from rotorjax.analysis.waterfall import waterfall as waterfall  # noqa: E402
from rotorjax.analysis.waterfall import whirl_signal as whirl_signal  # noqa: E402
from rotorjax.analysis.resonance import HousingResonances as HousingResonances  # noqa: E402
from rotorjax.analysis.resonance import (  # noqa: E402
    find_housing_resonances as find_housing_resonances,
)
from rotorjax.analysis.order_tracks import OrderTracks as OrderTracks  # noqa: E402
from rotorjax.analysis.order_tracks import order_tracks as order_tracks  # noqa: E402
from rotorjax.analysis.audio import AudioClip as AudioClip  # noqa: E402
from rotorjax.analysis.housing_summary import (  # noqa: E402
    decoupled_housing_response as decoupled_housing_response,
)
from rotorjax.analysis.audio import render_audio as render_audio  # noqa: E402

# --- Housing design against the constant tone ---
from rotorjax.analysis.housing_tuning import tune_housing_frame as tune_housing_frame  # noqa: E402
from rotorjax.analysis.design import ClearanceObjective as ClearanceObjective  # noqa: E402
from rotorjax.analysis.design import HousingDesign as HousingDesign  # noqa: E402
from rotorjax.analysis.design import ObjectiveTerms as ObjectiveTerms  # noqa: E402
from rotorjax.analysis.design import band_clearance_loss as band_clearance_loss  # noqa: E402
from rotorjax.analysis.design import excitation_band as excitation_band  # noqa: E402
from rotorjax.analysis.design import followed_modes as followed_modes  # noqa: E402
from rotorjax.analysis.design import line_amplitude as line_amplitude  # noqa: E402
from rotorjax.analysis.design import optimise_housing as optimise_housing  # noqa: E402
from rotorjax.analysis.design import sub2_band as sub2_band  # noqa: E402

# --- Files and figures ---
from rotorjax.plots.runup import plot_runup as plot_runup  # noqa: E402
from rotorjax.io.fe_import import FEModel as FEModel  # noqa: E402
from rotorjax.io.fe_import import housing_from_fe as housing_from_fe  # noqa: E402
from rotorjax.io.fe_import import read_fe_model as read_fe_model  # noqa: E402
from rotorjax.io.fe_import import write_fe_model as write_fe_model  # noqa: E402
from rotorjax.plots.housing import plot_housing_modes as plot_housing_modes  # noqa: E402
from rotorjax.plots.housing import plot_housing_response as plot_housing_response  # noqa: E402
from rotorjax.io.export import export_results as export_results  # noqa: E402
from rotorjax.io.housing_file import read_housing_response as read_housing_response  # noqa: E402
from rotorjax.io.housing_file import write_housing_response as write_housing_response  # noqa: E402
from rotorjax.plots.orders import plot_order_tracks as plot_order_tracks  # noqa: E402
from rotorjax.io.audio import listen as listen  # noqa: E402
from rotorjax.io.audio import write_wav as write_wav  # noqa: E402
from rotorjax.io.ross_import import RossImportError as RossImportError  # noqa: E402
from rotorjax.io.ross_import import from_ross as from_ross  # noqa: E402

# --- Gradients through the dynamics and the eigenproblem ---
from rotorjax.analysis.window_quantity import window_quantity as window_quantity  # noqa: E402
from rotorjax.linalg.eigen import generalized_eigh as generalized_eigh  # noqa: E402

# --- Stability map, Hopf points, whirl branches (harmonic balance) ---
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
from rotorjax.analysis.whirl_branches import continue_orbit as continue_orbit  # noqa: E402
from rotorjax.analysis.sampled_cycle import branch_from_state as branch_from_state  # noqa: E402
from rotorjax.analysis.sampled_cycle import cycle_from_samples as cycle_from_samples  # noqa: E402
from rotorjax.analysis.whirl_calibration import Calibration as Calibration  # noqa: E402
from rotorjax.analysis.whirl_calibration import CalibrationError as CalibrationError  # noqa: E402
from rotorjax.analysis.whirl_calibration import FitParameter as FitParameter  # noqa: E402
from rotorjax.analysis.whirl_calibration import WhirlTargets as WhirlTargets  # noqa: E402
from rotorjax.analysis.whirl_calibration import calibrate_whirl as calibrate_whirl  # noqa: E402
