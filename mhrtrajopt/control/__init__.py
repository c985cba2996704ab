"""Control design: linear models, PD tuning checked with python-control, shaping, the digital controller
for the simulator, the hop-level apex-height loop, closed-loop checks against the mission, robustness,
export of the tuned loops, and the impact map."""

from mhrtrajopt.control.apex import ApexLoopDesign, ApexPoint, ApexRegulator, HopTable, command_schedule, design_apex_loop
from mhrtrajopt.control.controller import (
    CascadeGains,
    ContinuousCascadePD,
    ControlEffort,
    PlacementGains,
    SampledCascadePD,
    mix,
)
from mhrtrajopt.control.export import loop_indicators, loop_systems, system_from_dict, system_to_dict
from mhrtrajopt.control.feedforward import (
    C1Knob,
    C3Knob,
    EnergyKnob,
    FeedForwardPolicy,
    NoFeedForward,
    OptimalKnob,
    ReboundFeedForward,
    TimedReboundFeedForward,
    TrimmedFeedForward,
    steady_knob,
)
from mhrtrajopt.control.flown import FlownCheck, SqrtFeasibility, StepResponse, check_flown, simulated_step, sqrt_feasibility
from mhrtrajopt.control.hop_map import HopMap, hop_map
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
from mhrtrajopt.control.mission import Criterion, MissionResult, judge_commands, judge_run
from mhrtrajopt.control.pipeline import design_controller
from mhrtrajopt.control.placement import HopSensitivities, PlacementDesign, hop_sensitivities, tune_placement
from mhrtrajopt.control.design_result import ControlDesignReport, FeedForwardDesign
from mhrtrajopt.control.return_map import ReturnMap, periodic_apex, return_map
from mhrtrajopt.control.robustness import PlantCase, RobustnessReport, perturbed_plant, robust_margins, robustness_cases
from mhrtrajopt.control.shaping import ShapingReport, describing_function, equivalent_gain, shape_output, shaping_analysis
from mhrtrajopt.control.spec import (
    ControlSpec,
    FeedForwardKind,
    LoopSpec,
    OrientationSource,
    RegulationSpec,
    RobustnessSpec,
    SensorSpec,
    Shaping,
    ShapingSpec,
    SpecificationError,
    VerificationSpec,
    default_spec,
)
from mhrtrajopt.control.spec_file import load_spec, spec_from_mapping, spec_to_mapping
from mhrtrajopt.control.tuning import CascadeDesign, LoopDesign, LoopMetrics, check_feasibility, evaluate_loop, tune_attitude, tune_cascade, tune_position
from mhrtrajopt.control.verify import ClosedLoopRun, compare_gains, run_closed_loop, run_closed_loops, steady_alpha_p

__all__ = [
    "ApexLoopDesign", "ApexPoint", "ApexRegulator", "HopTable", "command_schedule", "design_apex_loop",
    "CascadeGains", "ContinuousCascadePD", "ControlEffort", "PlacementGains", "SampledCascadePD", "mix",
    "loop_indicators", "loop_systems", "system_from_dict", "system_to_dict",
    "C1Knob", "C3Knob", "EnergyKnob", "FeedForwardPolicy", "NoFeedForward", "OptimalKnob", "ReboundFeedForward",
    "TimedReboundFeedForward", "TrimmedFeedForward", "steady_knob",
    "FlownCheck", "SqrtFeasibility", "StepResponse", "check_flown", "simulated_step", "sqrt_feasibility",
    "HopMap", "hop_map",
    "HopSensitivities", "PlacementDesign", "hop_sensitivities", "tune_placement",
    "ImpactMap", "ImpactOutcome", "impact_map", "stance_from_touchdown",
    "PhaseLinearization", "flight_jacobians", "linearize_flight", "linearize_hop", "linearize_samples",
    "stance_jacobians",
    "LoopModel", "LoopOptions", "PDGains", "attitude_loop", "attitude_plant", "position_loop", "position_plant",
    "Criterion", "MissionResult", "judge_commands", "judge_run",
    "ControlDesignReport", "FeedForwardDesign", "design_controller",
    "ReturnMap", "periodic_apex", "return_map",
    "PlantCase", "RobustnessReport", "perturbed_plant", "robust_margins", "robustness_cases",
    "ShapingReport", "describing_function", "equivalent_gain", "shape_output", "shaping_analysis",
    "ControlSpec", "FeedForwardKind", "LoopSpec", "OrientationSource", "RegulationSpec", "RobustnessSpec",
    "SensorSpec", "Shaping", "ShapingSpec", "SpecificationError", "VerificationSpec",
    "default_spec", "load_spec", "spec_from_mapping",
    "CascadeDesign", "LoopDesign", "LoopMetrics", "check_feasibility", "evaluate_loop", "tune_attitude",
    "tune_cascade", "tune_position",
    "ClosedLoopRun", "compare_gains", "run_closed_loop", "run_closed_loops", "steady_alpha_p",
]
