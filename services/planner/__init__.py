"""The 3D path planner: Dubins-airplane steering, RRT* and CasADi smoothing, with no bus in it.

`plan(start, goal, ...)` is the entry point (design 4.5); `PlanError.reason` says why a query
could not be answered.
"""

from services.planner.plan import PlanResult, plan
from services.planner.problem import PlanError

__all__ = ["PlanError", "PlanResult", "plan"]
