"""Control design: linear models, PD tuning checked with python-control, shaping,
the digital controller for the simulator, closed-loop verification and the impact map."""

from mhrtrajopt.control.controller import (
    CascadeGains,
    ContinuousCascadePD,
    NoFeedForward,
    PlacementGains,
    ReboundFeedForward,
    SampledCascadePD,
    mix,
)
from mhrtrajopt.control.impact_map import ImpactMap, ImpactOutcome, impact_map, stance_from_touchdown
from mhrtrajopt.control.linearize import (
    PhaseLinearization,
    flight_jacobians,
    linearize_flight,
    linearize_hop,
    linearize_samples,
    stance_jacobians,
)
from mhrtrajopt.control.loop import LoopModel, LoopOptions, PDGains, attitude_loop, attitude_plant, position_loop, position_plant
from mhrtrajopt.control.placement import HopSensitivities, PlacementDesign, hop_sensitivities, tune_placement
from mhrtrajopt.control.report import ControlDesignReport, design_controller
from mhrtrajopt.control.return_map import ReturnMap, periodic_apex, return_map
from mhrtrajopt.control.shaping import ShapingReport, describing_function, equivalent_gain, shape_output, shaping_analysis
from mhrtrajopt.control.spec import (
    ControlSpec,
    LoopSpec,
    SensorSpec,
    Shaping,
    ShapingSpec,
    SpecificationError,
    VerificationSpec,
    default_spec,
    load_spec,
    spec_from_mapping,
)
from mhrtrajopt.control.tuning import CascadeDesign, LoopDesign, LoopMetrics, check_feasibility, evaluate_loop, tune_attitude, tune_cascade, tune_position
from mhrtrajopt.control.verify import ClosedLoopRun, compare_gains, run_closed_loop, run_closed_loops, steady_alpha_p

__all__ = [
    "CascadeGains", "ContinuousCascadePD", "NoFeedForward", "PlacementGains", "ReboundFeedForward",
    "SampledCascadePD", "mix",
    "HopSensitivities", "PlacementDesign", "hop_sensitivities", "tune_placement",
    "ImpactMap", "ImpactOutcome", "impact_map", "stance_from_touchdown",
    "PhaseLinearization", "flight_jacobians", "linearize_flight", "linearize_hop", "linearize_samples",
    "stance_jacobians",
    "LoopModel", "LoopOptions", "PDGains", "attitude_loop", "attitude_plant", "position_loop", "position_plant",
    "ControlDesignReport", "design_controller",
    "ReturnMap", "periodic_apex", "return_map",
    "ShapingReport", "describing_function", "equivalent_gain", "shape_output", "shaping_analysis",
    "ControlSpec", "LoopSpec", "SensorSpec", "Shaping", "ShapingSpec", "SpecificationError", "VerificationSpec",
    "default_spec", "load_spec", "spec_from_mapping",
    "CascadeDesign", "LoopDesign", "LoopMetrics", "check_feasibility", "evaluate_loop", "tune_attitude",
    "tune_cascade", "tune_position",
    "ClosedLoopRun", "compare_gains", "run_closed_loop", "run_closed_loops", "steady_alpha_p",
]
