"""The flatness planner (paper §3-4): α(s), the flat output H, the pendulum direction u
through free fall, S, the joint references, the reference torques and their checks.

`plan(maneuver, ...)` returns a core.reference.Reference or raises PlanError.
"""

from .maneuvers import DEFAULT_HOLD_TIME, DEFAULT_SAMPLE_PERIOD, plan
from .validate import MANEUVERS, PlanError

__all__ = ["DEFAULT_HOLD_TIME", "DEFAULT_SAMPLE_PERIOD", "MANEUVERS", "PlanError", "plan"]
