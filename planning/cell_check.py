"""The AFP geometric constraints measured from the two plants (thesis 4.6.2): is the roller
normal to the mandrel surface, at the stand-off d?

Inputs are what the plants report, row by row: the serial robot's roller frame F_r in the world
(`roller_pose`) and the parallel robot's mandrel (stage table) frame in its base frame
(`mandrel_pose`), with the base placed in the world by the cell layout. In the mandrel frame M
the roller's contact point C0 = origin(F_r) + d z_r should lie on the path's branch surface; we
measure the roller origin's signed distance to the surface of the branch it is over (minus d,
the stand-off error) and the angle between z_r and the inward surface normal there.

Crank torques: the thesis publishes no torque limit of the 6-RSS actuators (no motor, gearbox
or rating in chapters 3-6; only the crank range (-0.9948, 0.9948) rad, eq. 4.24 and [107]), so
what can be stated is the torque itself: the holding torque of the plant's pose in closed form
(virtual work, afp_cell.rss_statics), against which the run's crank torques are checked, and
their peak over the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from afp_cell.mandrel import YMandrel
from afp_cell.poses import pose_to_transform
from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_statics import static_crank_torques
from planning.fiber_paths import STAND_OFF


@dataclass(frozen=True)
class Contact:
    """Per row: the branch the roller is over, stand-off (m) and normality error (rad)."""

    branch: np.ndarray
    stand_off: np.ndarray
    tilt: np.ndarray

    def stand_off_band(self, mask=None) -> tuple[float, float]:
        d = self.stand_off if mask is None else self.stand_off[mask]
        return float(d.min()), float(d.max())

    def max_tilt(self, mask=None) -> float:
        return float((self.tilt if mask is None else self.tilt[mask]).max())


def roller_contact(
    roller_pose: np.ndarray,
    mandrel_pose: np.ndarray,
    parallel_base,
    mandrel: YMandrel | None = None,
) -> Contact:
    """Contact of the roller with the mandrel for rows of poses (n, 6) each (module docstring).
    The branch is the one whose axis the roller origin projects inside of, nearest first."""
    m = mandrel or YMandrel()
    world_base = pose_to_transform(np.asarray(parallel_base, float))
    n = len(roller_pose)
    branch, dist, tilt = np.zeros(n, int), np.zeros(n), np.zeros(n)
    for k in range(n):
        t_m = world_base @ pose_to_transform(mandrel_pose[k])
        t_r = np.linalg.solve(t_m, pose_to_transform(roller_pose[k]))  # F_r in M
        b, _, normal, signed = m.closest_surface_point(t_r[:3, 3])
        branch[k], dist[k] = b, signed
        tilt[k] = np.arccos(np.clip(-normal @ t_r[:3, 2], -1.0, 1.0))
    return Contact(branch, dist, tilt)


def stand_off_error(contact: Contact) -> np.ndarray:
    """Stand-off minus d (m)."""
    return contact.stand_off - STAND_OFF


def holding_torques(
    pose: np.ndarray, stage: float = 0.0, mandrel: YMandrel | None = None
) -> np.ndarray:
    """Crank torques (n, 6) that hold the parallel robot at rest at each platform pose (n, 6),
    the stage at `stage` (module docstring): the static part of what its cranks must give."""
    geom, m = RSSGeometry(), mandrel or YMandrel()
    return np.array([static_crank_torques(geom, m, p, stage) for p in pose])
