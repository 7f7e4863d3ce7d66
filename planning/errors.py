"""The planner's one exception: bad input or an infeasible problem, said in one line."""

from __future__ import annotations

from cosim.errors import CosimError


class PlanningError(CosimError, ValueError):
    """A plan that cannot be made: input outside its range (a joint position outside its limits,
    lambda outside (0, 1), a non-positive limit) or limits no trajectory can hold; the message
    names the joint and the constraint that binds."""
