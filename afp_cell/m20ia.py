"""Parameters of the Fanuc M-20iA serial robot with the AFP head, in one frozen dataclass.

Sources and status of every group of numbers:
- Kinematics (public): joint origins, axes, limits and speeds of ROS-Industrial's
  `fanuc_m20ia_support/urdf/m20ia_macro.xacro`. All link frames are parallel to the base frame
  at q = 0; joint i sits at `joint_offsets[i]` in link i-1 and turns about the signed unit
  vector `joint_axes[i]`. The flange frame F_es is ROS-I `tool0`: link 6 rotated by
  rpy = (pi, -pi/2, 0), so its z axis (the tool axis) points along link 6's x axis.
  Joint angles are ROS-I's, not the pendant's (the pendant couples J3 to J2).
  Reach check: 0.150 + 0.790 + hypot(0.835, 0.250) = 1.8116 m = the 1811 mm of the data sheet.
- Link masses (public estimates from the meshes of the M-20iA/35M, same arm geometry).
- Link COMs and inertias: ESTIMATES (solid tubes and boxes fitted to the link shapes), given
  in the link frames, principal axes along the link frame axes.
- AFP head: ESTIMATES. Mass and COM on the tool axis; the compaction-roller frame F_r has the
  orientation of F_es (thesis ch. 4) and sits `roller_offset` from its origin (0.25 m along the
  tool axis, an estimate of the head's length).
- Friction: ESTIMATES of the order of industrial gearboxes; tau_f = Fv qd + Fc tanh(qd / eps)
  (the tanh smooths the Coulomb step so the plant stays an ODE and the nominal model of the
  controller can use the same law, eq. 6.1/6.8).

`scaled(factor)` multiplies every mass, inertia and friction coefficient: M, C, G and tau_f are
linear in these, so it gives the thesis' nominal model M0 = 0.8 M, C0 = 0.8 C, G0 = 0.8 G,
tau_f0 = 0.8 tau_f (section 6.6.1) exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from afp_cell.poses import rot_x, rot_y, rot_z

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class M20iAParameters:
    """Geometry, inertia, friction and AFP head of the M-20iA (see module docstring)."""

    # --- kinematics, public (ROS-Industrial m20ia_macro.xacro) ---
    joint_offsets: tuple[Vec3, ...] = (
        (0.0, 0.0, 0.525),
        (0.150, 0.0, 0.0),
        (0.0, 0.0, 0.790),
        (0.0, 0.0, 0.250),
        (0.835, 0.0, 0.0),
        (0.100, 0.0, 0.0),
    )
    joint_axes: tuple[Vec3, ...] = (
        (0.0, 0.0, 1.0),
        (0.0, 1.0, 0.0),
        (0.0, -1.0, 0.0),
        (-1.0, 0.0, 0.0),
        (0.0, -1.0, 0.0),
        (-1.0, 0.0, 0.0),
    )
    q_min: Vec6 = (-2.967060, -1.745329, -3.228859, -3.490658, -2.443461, -4.712389)
    q_max: Vec6 = (2.967060, 2.792527, 4.766843, 3.490658, 2.443461, 4.712389)
    qd_max: Vec6 = (3.403392, 3.054326, 3.141593, 6.283185, 6.283185, 9.599311)
    flange_rpy: Vec3 = (np.pi, -np.pi / 2.0, 0.0)  # tool0 in link 6, URDF roll-pitch-yaw
    # --- base placement in the world (cell) frame: position and Z-Y-X Euler angles ---
    base_pose: Vec6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    gravity: Vec3 = (0.0, 0.0, -9.81)
    # --- inertia: masses public estimates, COMs and inertias ESTIMATES (link frames) ---
    link_masses: Vec6 = (59.5, 43.7, 47.4, 26.2, 3.9, 0.35)
    link_coms: tuple[Vec3, ...] = (
        (0.05, 0.0, -0.10),
        (0.0, 0.0, 0.33),
        (-0.03, 0.0, 0.12),
        (0.45, 0.0, 0.0),
        (0.05, 0.0, 0.0),
        (0.005, 0.0, 0.0),
    )
    link_inertias: tuple[Vec3, ...] = (  # principal moments about the COM (kg m^2)
        (1.2, 1.4, 1.0),
        (3.1, 3.1, 0.31),
        (0.6, 0.7, 0.5),
        (0.084, 1.11, 1.11),
        (0.010, 0.012, 0.010),
        (0.00063, 0.00033, 0.00033),
    )
    # --- AFP head on the flange, ESTIMATES (flange frame F_es: z = tool axis) ---
    head_mass: float = 8.0
    head_com: Vec3 = (0.0, 0.0, 0.12)
    head_inertia: Vec3 = (0.055, 0.045, 0.030)
    roller_offset: Vec3 = (0.0, 0.0, 0.25)
    # --- friction, ESTIMATES: tau_f = Fv qd + Fc tanh(qd / eps) ---
    viscous: Vec6 = (12.0, 12.0, 8.0, 1.0, 0.5, 0.2)
    coulomb: Vec6 = (10.0, 10.0, 8.0, 1.0, 0.5, 0.2)
    coulomb_eps: float = 0.01  # rad/s: width of the smoothed Coulomb step

    def scaled(self, factor: float) -> M20iAParameters:
        """All masses, inertias and friction coefficients times `factor` (geometry kept)."""
        f = float(factor)
        return replace(
            self,
            link_masses=_scale6(f, self.link_masses),
            link_inertias=tuple(_scale3(f, inr) for inr in self.link_inertias),
            head_mass=f * self.head_mass,
            head_inertia=_scale3(f, self.head_inertia),
            viscous=_scale6(f, self.viscous),
            coulomb=_scale6(f, self.coulomb),
        )

    def without_friction(self) -> M20iAParameters:
        return replace(self, viscous=(0.0,) * 6, coulomb=(0.0,) * 6)

    def flange_rotation(self) -> np.ndarray:
        """Rotation of F_es in link 6 (URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll))."""
        r, p, y = self.flange_rpy
        return rot_z(y) @ rot_y(p) @ rot_x(r)

    def link_inertia_data(self) -> list[tuple[float, np.ndarray, np.ndarray]]:
        """(mass, COM, 3x3 inertia about COM) per link in its link frame; head merged into 6."""
        out = [
            (m, np.array(c, float), np.diag(np.array(i, float)))
            for m, c, i in zip(self.link_masses, self.link_coms, self.link_inertias, strict=True)
        ]
        if self.head_mass > 0.0:
            r = self.flange_rotation()
            head = (
                self.head_mass,
                r @ np.array(self.head_com),
                r @ np.diag(self.head_inertia) @ r.T,
            )
            out[5] = combine_rigid_bodies(out[5], head)
        return out


def _scale3(f: float, v: Vec3) -> Vec3:
    return (f * v[0], f * v[1], f * v[2])


def _scale6(f: float, v: Vec6) -> Vec6:
    return (f * v[0], f * v[1], f * v[2], f * v[3], f * v[4], f * v[5])


def combine_rigid_bodies(
    a: tuple[float, np.ndarray, np.ndarray], b: tuple[float, np.ndarray, np.ndarray]
) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about the COM of two rigidly joined bodies (parallel-axis theorem)."""
    (ma, ca, ia), (mb, cb, ib) = a, b
    m = ma + mb
    c = (ma * ca + mb * cb) / m

    def shift(mass: float, d: np.ndarray) -> np.ndarray:
        return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))

    return m, c, ia + shift(ma, ca - c) + ib + shift(mb, cb - c)
