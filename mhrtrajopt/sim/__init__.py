"""Hybrid simulation: policies, the apex-to-apex simulator and its results."""

from mhrtrajopt.sim.policy import (
    ConstantReboundThrust,
    HybridState,
    NoThrust,
    PairThrustPolicy,
    Phase,
    ThresholdLaw,
    ThrustPolicy,
)
from mhrtrajopt.sim.results import HopResult, Ledger, PhaseTrajectory, SimulationResult
from mhrtrajopt.sim.simulator import (
    ApexState,
    PolicyError,
    SimulationInterrupted,
    SimulationOptions,
    SimulationWarning,
    Violation,
    initial_apex,
    simulate,
    simulate_hop,
)

__all__ = [
    "Phase", "HybridState", "ThrustPolicy", "NoThrust", "ConstantReboundThrust", "PairThrustPolicy", "ThresholdLaw",
    "HopResult", "Ledger", "PhaseTrajectory", "SimulationResult",
    "ApexState", "SimulationOptions", "Violation", "initial_apex", "simulate", "simulate_hop",
    "PolicyError", "SimulationInterrupted", "SimulationWarning",
]
