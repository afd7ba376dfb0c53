"""Guidance: safety matrix, dynamical Dijkstra, smoothing, path metrics. Pure; imports only world.

    from cosim.guidance import plan_route, PlanResult, PlanningError
"""

from cosim.guidance.metrics import PlanMetrics
from cosim.guidance.planner import forbidden_distance_m, plan_route
from cosim.guidance.result import PlanningError, PlanResult
from cosim.guidance.safety import SafetyLayers

__all__ = ["plan_route", "PlanResult", "PlanningError", "PlanMetrics", "SafetyLayers", "forbidden_distance_m"]
