"""The batch mission runner: one sense -> update -> plan -> step loop for every planner."""
from himos_core.planner_api import MissionContext, Planner, PlannerTimings
from himos_core.results import MissionResult
from himos_sim.runner.mission import run_mission

__all__ = ["MissionContext", "MissionResult", "Planner", "PlannerTimings", "run_mission"]
