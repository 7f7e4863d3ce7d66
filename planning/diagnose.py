"""Saying why a plan is impossible: static torque at the ends, and which limit binds.

A rest-to-rest plan needs |G(q)| <= tau_max at q0 and qf (at rest tau = G, eq. 4.1 with qd = qdd
= 0; the smoothed friction vanishes at qd = 0): checked before solving. When IPOPT still fails,
`which_binds` re-solves with one family of limits relaxed at a time (x 1000) and then one joint
of that family: the family and joint whose relaxation makes the problem solvable are the ones
that bind. This costs a few solves, only after a failure.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from planning.dynamics import RobotModel
from planning.errors import PlanningError
from planning.limits import QUANTITIES, JointLimits

RELAX = 1e3


def check_static_torques(model: RobotModel, limits: JointLimits, q0, qf) -> None:
    """PlanningError if holding q0 or qf at rest needs more than a joint's torque limit."""
    tau_max = limits.array("tau_max")
    for label, q in (("q0", q0), ("qf", qf)):
        g = np.abs(np.asarray(model.gravity(q)).ravel())
        over = g > tau_max
        if over.any():
            j = int(np.argmax(g / tau_max))
            raise PlanningError(
                f"infeasible: the torque limit of joint {j + 1} ({tau_max[j]:g} N m) is below the "
                f"static torque {g[j]:.1f} N m needed to hold {label} at rest"
            )


#: the order in which `which_binds` tries the families: dynamic limits first
ORDER = ("torque", "torque rate", "acceleration", "jerk", "velocity")


def which_binds(solves: Callable[[dict[str, np.ndarray]], bool]) -> str:
    """'the <quantity> limit of joint <j>' whose relaxation lets `solves(scales)` succeed.

    `solves` takes per-quantity scale arrays (6 each) multiplying the limits and returns whether
    the NLP then solves. Every family whose relaxation helps is named (a robot can trade one
    limit for another: spinning joint 1 fast lifts the arm by centrifugal force), the first
    one in `ORDER` down to its joint."""
    ones = {k: np.ones(6) for k in QUANTITIES}
    helping = [n for n in ORDER if solves(dict(ones, **{n: np.full(6, RELAX)}))]
    if not helping:
        return "no single family of limits binds (several bind together, or the solver failed)"
    first, joint = helping[0], None
    for j in range(6):
        one = np.ones(6)
        one[j] = RELAX
        if solves(dict(ones, **{first: one})):
            joint = j + 1
            break
    what = f"the {first} limit of joint {joint}" if joint else f"the {first} limits together"
    others = ", ".join(helping[1:])
    also = f" (relaxing the {others} limits would also make it solvable)" if others else ""
    return f"{what} binds{also}"
