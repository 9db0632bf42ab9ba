"""The batch mission runner: one sense -> update -> plan -> step loop for every planner."""
from himos_planning.runner.mission import MissionContext, MissionResult, Planner, PlannerTimings, run_mission

__all__ = ["MissionContext", "MissionResult", "Planner", "PlannerTimings", "run_mission"]
