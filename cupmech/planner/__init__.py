"""Perching planner of paper Sec. III: minimum-jerk trajectories, flatness, time search,
surface prediction, tracking controller and planar closed-loop flight.

Modules: :mod:`~cupmech.planner.minjerk` (Eqs. 7-10), :mod:`~cupmech.planner.flatness`
(Eqs. 4-6, 11-12), :mod:`~cupmech.planner.search` (Algorithm 1 and the fast search),
:mod:`~cupmech.planner.surface` (least-squares prediction), :mod:`~cupmech.planner.conditions`
(perching conditions, GetTerminalStates, ``summary.json`` loader),
:mod:`~cupmech.planner.limits`, :mod:`~cupmech.planner.controller` (Eqs. 13-15),
:mod:`~cupmech.planner.closedloop`, :mod:`~cupmech.planner.vehicle` (what the real flight adds: latency, the
autopilot's own attitude loop, rotor-flow torque, ground effect). numpy only (scipy for :meth:`AttitudeLoop.bandwidth`,
pandas for ``to_pandas``, both imported lazily).
"""

from cupmech.planner.closedloop import (
    ClosedLoopConfig, ClosedLoopResult, FlightTerminal, PlantParams, SurfaceMotion, calibrate_l_zs,
    simulate_closed_loop,
)
from cupmech.planner.conditions import TerminalConditions, get_terminal_states, terminal_conditions_from_summary
from cupmech.planner.controller import AttitudeLoop, ControllerGains, PositionController, feedforward_gain
from cupmech.planner.flatness import FeasibilityChecker, FlatInputs, constraint_violations, flat_inputs
from cupmech.planner.limits import PlannerLimits
from cupmech.planner.minjerk import PlanarTrajectory, QuadState, plan_planar
from cupmech.planner.search import T_STOP, Algorithm1, FastSearch, SearchResult, plan
from cupmech.planner.surface import SurfaceEstimator, SurfacePrediction, fit_surface
from cupmech.planner.vehicle import FlightErrors, GustTorque, rotor_pair_ground_effect

__all__ = [
    "PlannerLimits", "QuadState", "PlanarTrajectory", "plan_planar",
    "FlatInputs", "flat_inputs", "FeasibilityChecker", "constraint_violations",
    "SearchResult", "Algorithm1", "FastSearch", "plan", "T_STOP",
    "SurfacePrediction", "SurfaceEstimator", "fit_surface",
    "TerminalConditions", "get_terminal_states", "terminal_conditions_from_summary",
    "ControllerGains", "AttitudeLoop", "PositionController", "feedforward_gain",
    "SurfaceMotion", "PlantParams", "ClosedLoopConfig", "ClosedLoopResult", "FlightTerminal",
    "simulate_closed_loop", "calibrate_l_zs", "FlightErrors", "GustTorque", "rotor_pair_ground_effect",
]
