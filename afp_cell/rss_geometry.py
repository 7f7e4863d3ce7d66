"""Geometry and inertia of the 6-RSS parallel robot (710LP-6-500-220 class) and its rotary stage.

No public geometry or mass data of the Servo & Simulation 710LP-6-500-220 exists, so every number
here is an ESTIMATE chosen to be plausible for a robot of that class: base and platform anchors
in three pairs (120 deg symmetry), short cranks, a home pose [0, 0, 0.116, 0, 0, 0] (the thesis'
modelling value of the platform height, chapter 5) at which every crank is horizontal (angle 0),
the middle of the singularity-free actuator range (-0.9948, 0.9948) rad (section 4.5).

Frames: the base frame O has its origin at the symmetric centre of the crank pivots, z up.
Leg k (k = 0..5) belongs to pair k // 2; its crank pivot B_k lies on a circle of radius
`base_radius` at angle 120 deg * (k // 2) -/+ `base_half_angle` (even/odd k). The crank turns
about the horizontal radial axis through B_k; its tip is C_k = B_k + a (cos t e1_k + sin t e2),
with e1_k the horizontal tangent pointing away from the pair partner and e2 = z. The platform
anchor p_k (in the platform frame E) is at radius `platform_radius`, angle
120 deg * (k // 2) -/+ (60 deg - `platform_half_angle`). The rod length L follows from the home
pose (crank angle 0 at home) unless given.

The rotary stage (Aerotech AGR75 class) sits on the platform: its axis is the platform z axis,
its rotating table is `stage_height` above the platform frame; the mandrel is fixed to the table.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

CRANK_LIMIT = 0.9948
"""Singularity- and bifurcation-free actuator range (-0.9948, 0.9948) rad (thesis section 4.5)."""

GRAVITY = np.array([0.0, 0.0, -9.81])


@dataclass(frozen=True)
class RigidInertia:
    """Mass (kg), centre of mass (m) and inertia tensor about the COM (kg m^2), in a body frame."""

    mass: float
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[tuple[float, float, float], ...] = ((0.0,) * 3,) * 3

    def com_array(self) -> np.ndarray:
        return np.asarray(self.com, dtype=float)

    def inertia_array(self) -> np.ndarray:
        return np.asarray(self.inertia, dtype=float)


def disk_inertia(mass: float, radius: float, thickness: float, z_com: float) -> RigidInertia:
    """Solid disk with axis z, COM at (0, 0, z_com)."""
    ixx = mass * (3.0 * radius**2 + thickness**2) / 12.0
    izz = 0.5 * mass * radius**2
    return RigidInertia(mass, (0.0, 0.0, z_com), ((ixx, 0, 0), (0, ixx, 0), (0, 0, izz)))


@dataclass(frozen=True)
class RSSGeometry:
    """Kinematic and inertial parameters of the 6-RSS robot (estimates, see module docstring)."""

    base_radius: float = 0.25
    base_half_angle: float = np.radians(20.0)
    platform_radius: float = 0.20
    platform_half_angle: float = np.radians(20.0)
    crank_length: float = 0.13
    home_height: float = 0.116
    rod_length: float = 0.0  # 0 -> derived so that every crank is at angle 0 in the home pose
    # crank: uniform bar of `crank_mass` from the pivot to the tip, plus a hub (estimates)
    crank_mass: float = 0.8
    crank_hub_inertia: float = 2.0e-4  # motor-side rotor + hub about the crank axis, kg m^2
    crank_damping: float = 0.05  # viscous friction at each crank joint, N m s/rad
    # moving platform with the stage's fixed part (estimates: aluminium plate + AGR75 housing)
    platform: RigidInertia = field(default_factory=lambda: disk_inertia(9.0, 0.2, 0.04, 0.02))
    stage_height: float = 0.07  # stage table above the platform frame, m
    stage_rotor: RigidInertia = field(
        default_factory=lambda: disk_inertia(0.6, 0.05, 0.03, -0.015)
    )  # AGR75-class table + chuck, in the stage frame (table top at z = 0)
    stage_damping: float = 0.02  # N m s/rad

    def __post_init__(self) -> None:
        if min(self.base_radius, self.platform_radius, self.crank_length) <= 0.0:
            raise ValueError("radii and crank length must be positive")
        if self.rod_length <= 0.0:
            object.__setattr__(self, "rod_length", _home_rod_length(self))

    def leg_sign(self, k: int) -> float:
        return -1.0 if k % 2 == 0 else 1.0

    # The three below are constant for a geometry and sit on the plant's every step
    # (kinematics, Jacobians): computed once per geometry, handed out read-only.

    def base_pivots(self) -> np.ndarray:
        """B_k, 6x3, in the base frame (read-only)."""
        return _base_pivots(self)

    def crank_frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(e1, e2, axis), each 6x3: crank plane directions and rotation axis e1 x e2
        (read-only)."""
        return _crank_frames(self)

    def platform_anchors(self) -> np.ndarray:
        """p_k, 6x3, in the platform frame (read-only)."""
        return _platform_anchors(self)

    def crank_inertia_about_axis(self) -> float:
        """Uniform bar about its end, plus the hub: m a^2 / 3 + J_hub."""
        return self.crank_mass * self.crank_length**2 / 3.0 + self.crank_hub_inertia

    def crank_com_distance(self) -> float:
        return 0.5 * self.crank_length

    def home_pose(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.home_height, 0.0, 0.0, 0.0])

    def _base_angle(self, k: int) -> float:
        return np.radians(120.0) * (k // 2) + self.leg_sign(k) * self.base_half_angle

    def _angles(self):
        return [(k, self._base_angle(k)) for k in range(6)]

    @staticmethod
    def _circle(radius: float, angle: float, z: float) -> np.ndarray:
        return np.array([radius * np.cos(angle), radius * np.sin(angle), z])


def _read_only(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@lru_cache(maxsize=32)
def _base_pivots(g: RSSGeometry) -> np.ndarray:
    return _read_only(np.array([g._circle(g.base_radius, g._base_angle(k), 0.0) for k in range(6)]))


@lru_cache(maxsize=32)
def _crank_frames(g: RSSGeometry) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    e1 = np.array([g.leg_sign(k) * np.array([-np.sin(a), np.cos(a), 0.0]) for k, a in g._angles()])
    e2 = np.tile([0.0, 0.0, 1.0], (6, 1))
    return _read_only(e1), _read_only(e2), _read_only(np.cross(e1, e2))


@lru_cache(maxsize=32)
def _platform_anchors(g: RSSGeometry) -> np.ndarray:
    out = []
    for k in range(6):
        s = g.leg_sign(k)
        angle = np.radians(120.0) * (k // 2) + s * (np.radians(60.0) - g.platform_half_angle)
        out.append(g._circle(g.platform_radius, angle, 0.0))
    return _read_only(np.array(out))


def _home_rod_length(g: RSSGeometry) -> float:
    e1, _, _ = g.crank_frames()
    tips = g.base_pivots() + g.crank_length * e1
    anchors = g.platform_anchors() + np.array([0.0, 0.0, g.home_height])
    lengths = np.linalg.norm(anchors - tips, axis=1)
    return float(lengths[0])
