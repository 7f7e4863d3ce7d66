"""Joint limits of the serial robot for planning: the path constraints of eq. 4.5, plus
acceleration and jerk bounds.

Position and velocity limits are the public ROS-Industrial values carried by the robot's
parameters. The M-20iA's torque, torque-rate, acceleration and jerk limits are not published:
the defaults below are ESTIMATES. Torques are sized from the static load of the model (the
largest gravity torque over the joint range is ~1072 N m on joint 2, ~271 N m on joint 3,
~20 N m on joints 4-5) with headroom for acceleration; the torque rate lets each drive swing its
full torque in 0.1 s; accelerations and jerks are of the order an arm of this class reaches.
Change them through `dataclasses.replace` or `JointLimits.from_robot(...)`.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from afp_cell.m20ia import M20iAParameters
from planning.errors import PlanningError

Vec6 = tuple[float, float, float, float, float, float]

#: the names of the limited quantities, in the order of the dense check's report
QUANTITIES = ("velocity", "acceleration", "jerk", "torque", "torque rate")


@dataclass(frozen=True)
class JointLimits:
    """Symmetric bounds |x_i| <= max_i per joint (eq. 4.5), positions in [q_min, q_max]."""

    q_min: Vec6
    q_max: Vec6
    qd_max: Vec6  # rad/s, public
    qdd_max: Vec6 = (12.0, 12.0, 14.0, 24.0, 24.0, 30.0)  # rad/s^2, ESTIMATE
    jerk_max: Vec6 = (150.0, 150.0, 180.0, 300.0, 300.0, 400.0)  # rad/s^3, ESTIMATE
    tau_max: Vec6 = (1200.0, 1700.0, 600.0, 90.0, 90.0, 45.0)  # N m, ESTIMATE
    tau_rate_max: Vec6 = (12000.0, 17000.0, 6000.0, 900.0, 900.0, 450.0)  # N m/s, ESTIMATE

    @classmethod
    def from_robot(cls, params: M20iAParameters | None = None, **overrides) -> JointLimits:
        """Position and velocity limits of `params` (default M-20iA), estimates for the rest."""
        p = params or M20iAParameters()
        return cls(q_min=p.q_min, q_max=p.q_max, qd_max=p.qd_max, **overrides)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = np.asarray(getattr(self, f.name), dtype=float)
            if v.shape != (6,) or not np.all(np.isfinite(v)):
                raise PlanningError(f"limits: {f.name} must be 6 finite numbers, got {v}")
            if f.name not in ("q_min", "q_max") and np.any(v <= 0.0):
                j = int(np.argmax(v <= 0.0)) + 1
                raise PlanningError(f"limits: {f.name} of joint {j} must be > 0, got {v[j - 1]}")
        if np.any(np.asarray(self.q_min) >= np.asarray(self.q_max)):
            raise PlanningError("limits: q_min must be below q_max for every joint")

    def array(self, name: str) -> np.ndarray:
        return np.asarray(getattr(self, name), dtype=float)

    def bound(self, quantity: str) -> np.ndarray:
        """The bound of one of QUANTITIES as an array."""
        return self.array(_FIELD[quantity])

    def check_position(self, label: str, q: np.ndarray) -> None:
        """PlanningError naming the joint if q is outside [q_min, q_max]."""
        lo, hi = self.array("q_min"), self.array("q_max")
        for j in range(6):
            if not lo[j] <= q[j] <= hi[j]:
                raise PlanningError(
                    f"{label}: joint {j + 1} = {q[j]:.4f} rad ({np.degrees(q[j]):.1f} deg) is "
                    f"outside its limits [{lo[j]:.4f}, {hi[j]:.4f}] rad"
                )


_FIELD = {
    "velocity": "qd_max",
    "acceleration": "qdd_max",
    "jerk": "jerk_max",
    "torque": "tau_max",
    "torque rate": "tau_rate_max",
}
