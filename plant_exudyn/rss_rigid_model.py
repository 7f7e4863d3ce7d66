"""Rigid-body layout of the 6-RSS plant: Euler-parameter platform and stage, one-link crank trees.

The same robot as the tree layouts of `rss_tree_model`, in redundant coordinates:
- each crank is a one-link `ObjectKinematicTree` on its revolute joint (1 coordinate, joint
  D-control = viscous crank friction, integrated implicitly);
- the platform (with the stage housing) and the stage table (with chuck and mandrel) are
  `ObjectRigidBody`s on Euler-parameter nodes placed at their centres of mass (no COM offset
  terms), 7 coordinates and one normalisation constraint each;
- an `ObjectJointRevoluteZ` puts the stage on the platform z axis at `stage_height`, and an
  `ObjectConnectorTorsionalSpringDamper` on the same frames carries the stage torque and the
  stage viscous friction;
- the six massless rods are `ObjectConnectorDistance` constraints, as in the tree layouts.
20 coordinates - 13 constraints = 7 DOF. Every quantity of the 13 minimal coordinates
[theta[6], pose[6], stage] is recovered exactly (no differencing) from the body coordinates:
R from the Euler parameters, omega = G(e) e_dot, the Z-Y-X pose rates phi_dot = J_omega^-1 omega
(eq. 3.3 convention), the stage angle from R_p^T R_s, unwrapped against the previous reading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from afp_cell.mandrel import YMandrel
from afp_cell.poses import euler_zyx_to_matrix, rot_z
from afp_cell.rss_geometry import GRAVITY, RSSGeometry
from afp_cell.rss_kinematics import angular_velocity_map, crank_tips, platform_points
from afp_cell.rss_statics import stage_payload
from plant_exudyn.rss_tree_model import (
    CRANKS,
    N_COORDS,
    POSE,
    STAGE,
    crank_links,
    initial_coordinates,
    tree_object,
)

# layout of the 20 ODE2 coordinates: 6 crank trees, platform node (COM + EP), stage node
_PLATFORM, _STAGE_NODE = 6, 13
_P_POS, _P_EP = slice(6, 9), slice(9, 13)
_S_POS, _S_EP = slice(13, 16), slice(16, 20)
_EP_REFERENCE = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]  # Exudyn needs unit reference parameters
_REFERENCE = np.concatenate([np.zeros(6), _EP_REFERENCE, _EP_REFERENCE])


def ep_rotation(e: np.ndarray) -> np.ndarray:
    """Rotation matrix of unit Euler parameters e = [e0, e1, e2, e3] (e0 the scalar part):
    R = (e0^2 - v.v) I + 2 v v^T + 2 e0 [v]x with v = [e1, e2, e3]."""
    e0, x, y, z = e
    xx, yy, zz, ww = x * x, y * y, z * z, e0 * e0
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = e0 * x, e0 * y, e0 * z
    return np.array(
        [
            [ww + xx - yy - zz, 2.0 * (xy - wz), 2.0 * (xz + wy)],
            [2.0 * (xy + wz), ww - xx + yy - zz, 2.0 * (yz - wx)],
            [2.0 * (xz - wy), 2.0 * (yz + wx), ww - xx - yy + zz],
        ]
    )


def ep_g(e: np.ndarray) -> np.ndarray:
    """G (3x4) with omega = G e_dot (base frame); G(e_dot) e_dot = 0, so omega_dot = G e_ddot."""
    e0, e1, e2, e3 = 2.0 * np.asarray(e)
    return np.array([[-e1, e0, -e3, e2], [-e2, e3, e0, -e1], [-e3, -e2, e1, e0]])


def matrix_to_ep(r: np.ndarray) -> np.ndarray:
    """Unit Euler parameters of a rotation matrix (Shepperd's branch choice), e0 >= 0."""
    tr = np.trace(r)
    diag = np.array([tr, r[0, 0], r[1, 1], r[2, 2]])
    k = int(np.argmax(diag))
    if k == 0:
        e0 = 0.5 * np.sqrt(1.0 + tr)
        e = [e0, (r[2, 1] - r[1, 2]) / (4 * e0), (r[0, 2] - r[2, 0]) / (4 * e0),
             (r[1, 0] - r[0, 1]) / (4 * e0)]  # fmt: skip
    else:
        i, j, m = k - 1, k % 3, (k + 1) % 3
        v = np.zeros(3)
        v[i] = 0.5 * np.sqrt(1.0 + 2.0 * r[i, i] - tr)
        v[j] = (r[j, i] + r[i, j]) / (4 * v[i])
        v[m] = (r[m, i] + r[i, m]) / (4 * v[i])
        e = [(r[m, j] - r[j, m]) / (4 * v[i]), *v]
    out = np.asarray(e)
    return out if out[0] >= 0.0 else -out


def euler_accelerations(pose: np.ndarray, rates: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """phi_ddot from the angular acceleration: J_omega phi_ddot = alpha - J_omega_dot phi_dot."""
    w = angular_velocity_map(pose)
    z, col2, col3 = w[:, 0], w[:, 1], w[:, 2]
    jdot = rates[0] * rates[1] * _vcross(z, col2)
    jdot = jdot + rates[2] * _vcross(rates[0] * z + rates[1] * col2, col3)
    return np.linalg.solve(w, alpha - jdot)


@dataclass
class RigidBodyModel:
    """An assembled rigid-body-layout system, read and driven in the 13 minimal coordinates.

    The stage angle is unwrapped against `stage_reference` (the last angle read); it belongs
    to the state (see `ParallelRobotUnit.save_state`)."""

    system_container: exu.SystemContainer
    mbs: exu.MainSystem
    trees: list[int]  # the six crank trees
    stage_spring: int  # torsional spring-damper carrying the stage torque
    rod_markers: list[tuple[int, int]]  # (crank tip, platform anchor) marker of each rod
    geometry: RSSGeometry
    mandrel: YMandrel
    platform_com: np.ndarray  # in the platform frame
    stage_com: np.ndarray  # in the stage table frame
    stage_reference: float = 0.0
    _written: list[float] = field(default_factory=lambda: [math.nan] * N_COORDS)

    def read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q_dot) in the 13 minimal coordinates and the mandrel (stage table) pose, from one
        read of the coordinates and velocities. Scalar arithmetic: on 3-vectors it is several
        times cheaper than numpy calls (np.cross alone costs ~25 us)."""
        data = self.mbs.systemData
        c = (data.GetODE2Coordinates() + _REFERENCE).tolist()
        v = data.GetODE2Coordinates_t().tolist()  # type: ignore[attr-defined]  # an ndarray
        rp = _ep_matrix(*c[9:13])
        rs = _ep_matrix(*c[16:20])
        wp = _ep_omega(c[9:13], v[9:13])
        ws = _ep_omega(c[16:20], v[16:20])
        cx, cy, cz = self.platform_com.tolist()
        lever = [rp[i][0] * cx + rp[i][1] * cy + rp[i][2] * cz for i in range(3)]
        pos = [c[6 + i] - lever[i] for i in range(3)]
        spin = _cross(wp, lever)
        vel = [v[6 + i] - spin[i] for i in range(3)]
        angles = _zyx(rp)
        rates = euler_rates(angles, wp)
        # stage angle: R_p^T R_s = Rz(stage); rate about the platform z axis
        cos_s = rp[0][0] * rs[0][0] + rp[1][0] * rs[1][0] + rp[2][0] * rs[2][0]
        sin_s = rp[0][1] * rs[0][0] + rp[1][1] * rs[1][0] + rp[2][1] * rs[2][0]
        ref = self.stage_reference
        stage = ref + (math.atan2(sin_s, cos_s) - ref + math.pi) % (2.0 * math.pi) - math.pi
        self.stage_reference = stage
        stage_rate = sum(rp[i][2] * (ws[i] - wp[i]) for i in range(3))
        h = self.geometry.stage_height
        table = [pos[i] + h * rp[i][2] for i in range(3)]
        q = np.array([*c[0:6], *pos, *angles, stage])
        qd = np.array([*v[0:6], *vel, *rates, stage_rate])
        return q, qd, np.array([*table, *_zyx(rs)])

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q_dot), 13 each: cranks[6], pose[6], stage[1] (as the tree layouts)."""
        q, qd, _ = self.read()
        return q, qd

    def accelerations(self) -> np.ndarray:
        """q_ddot in the 13 minimal coordinates (exact, from the body accelerations)."""
        data = self.mbs.systemData
        c = np.asarray(data.GetODE2Coordinates()) + _REFERENCE
        a = np.asarray(data.GetODE2Coordinates_tt())
        q, qd, _ = self.read()
        r_p = ep_rotation(c[_P_EP])
        g_p, g_s = ep_g(c[_P_EP]), ep_g(c[_S_EP])
        v = np.asarray(data.GetODE2Coordinates_t())
        omega_p = g_p @ v[_P_EP]
        alpha_p, alpha_s = g_p @ a[_P_EP], g_s @ a[_S_EP]
        lever = r_p @ self.platform_com
        out = np.empty(N_COORDS)
        out[CRANKS] = a[CRANKS]
        out[6:9] = a[_P_POS] - _vcross(alpha_p, lever) - _vcross(omega_p, _vcross(omega_p, lever))
        out[9:12] = euler_accelerations(q[POSE], qd[9:12], alpha_p)
        out[STAGE] = r_p[:, 2] @ (alpha_s - alpha_p)  # (omega_p x z_p) . z_p = 0
        return out

    def set_joint_forces(self, forces: np.ndarray) -> None:
        """Crank torques (forces[0:6]) and stage torque (forces[12]); the pose entries are 0.
        Only changed values are written (each write is a Python-to-C++ call)."""
        new, old = forces.tolist(), self._written
        set_parameter = self.mbs.SetObjectParameter
        for k, tree in enumerate(self.trees):
            if new[k] != old[k]:
                set_parameter(tree, "jointForceVector", [new[k]])
        if new[STAGE] != old[STAGE]:
            # the spring-damper torque acts against the relative rotation: -tau drives the stage
            set_parameter(self.stage_spring, "torque", -new[STAGE])
        self._written = new

    def set_state(self, q: np.ndarray, q_dot: np.ndarray) -> None:
        """Set every body from minimal coordinates (current and initial configuration)."""
        c, v = self._body_state(q, q_dot)
        data = self.mbs.systemData
        for cfg in (exu.ConfigurationType.Current, exu.ConfigurationType.Initial):
            data.SetODE2Coordinates(c - _REFERENCE, cfg)
            data.SetODE2Coordinates_t(np.asarray(v).tolist(), cfg)
        self.stage_reference = float(q[STAGE])

    def rod_lengths(self) -> np.ndarray:
        q, _ = self.coordinates()
        diff = platform_points(self.geometry, q[POSE]) - crank_tips(self.geometry, q[CRANKS])
        return np.linalg.norm(diff, axis=1)

    def _body_state(self, q: np.ndarray, q_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return body_coordinates(self.geometry, q, q_dot, self.platform_com, self.stage_com)


def _ep_matrix(e0: float, x: float, y: float, z: float) -> list[list[float]]:
    """ep_rotation in scalars (rows)."""
    xx, yy, zz, ww = x * x, y * y, z * z, e0 * e0
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = e0 * x, e0 * y, e0 * z
    return [
        [ww + xx - yy - zz, 2.0 * (xy - wz), 2.0 * (xz + wy)],
        [2.0 * (xy + wz), ww - xx + yy - zz, 2.0 * (yz - wx)],
        [2.0 * (xz - wy), 2.0 * (yz + wx), ww - xx - yy + zz],
    ]


def _ep_omega(e: list[float], ed: list[float]) -> list[float]:
    """omega = G(e) e_dot in scalars (G of ep_g)."""
    e0, e1, e2, e3 = e
    d0, d1, d2, d3 = ed
    return [
        2.0 * (-e1 * d0 + e0 * d1 - e3 * d2 + e2 * d3),
        2.0 * (-e2 * d0 + e3 * d1 + e0 * d2 - e1 * d3),
        2.0 * (-e3 * d0 - e2 * d1 + e1 * d2 + e0 * d3),
    ]


def _vcross(a, b) -> np.ndarray:
    """Cross product of two 3-vectors (np.cross is ~25 us per call on small vectors)."""
    return np.array(_cross(a, b))


def _cross(a, b) -> list[float]:
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _zyx(r: list[list[float]]) -> list[float]:
    """[alpha, beta, gamma] of R = Rz Ry Rx (poses.matrix_to_euler_zyx in scalars)."""
    return [
        math.atan2(r[1][0], r[0][0]),
        math.atan2(-r[2][0], math.hypot(r[0][0], r[1][0])),
        math.atan2(r[2][1], r[2][2]),
    ]


def euler_rates(angles, w) -> list[float]:
    """phi_dot = J_omega^-1 omega for R = Rz Ry Rx: the closed-form inverse of
    rss_kinematics.angular_velocity_map at angles [alpha, beta, gamma] (scalars)."""
    sa, ca = math.sin(angles[0]), math.cos(angles[0])
    sb, cb = math.sin(angles[1]), math.cos(angles[1])
    gamma_dot = (ca * w[0] + sa * w[1]) / cb
    return [w[2] + sb * gamma_dot, -sa * w[0] + ca * w[1], gamma_dot]


def body_coordinates(
    geom: RSSGeometry,
    q: np.ndarray,
    q_dot: np.ndarray,
    platform_com: np.ndarray,
    stage_com: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The 20 body coordinates and velocities of minimal (q, q_dot) (13 each)."""
    pose, rate = q[POSE], q_dot[POSE]
    r_p = euler_zyx_to_matrix(*pose[3:])
    omega_p = angular_velocity_map(pose) @ rate[3:]
    r_s = r_p @ rot_z(q[STAGE])
    omega_s = omega_p + q_dot[STAGE] * r_p[:, 2]
    table = pose[:3] + r_p @ np.array([0.0, 0.0, geom.stage_height])
    table_dot = rate[:3] + _vcross(omega_p, table - pose[:3])
    lever_p, lever_s = r_p @ platform_com, r_s @ stage_com
    e_p, e_s = matrix_to_ep(r_p), matrix_to_ep(r_s)
    c = np.concatenate([q[CRANKS], pose[:3] + lever_p, e_p, table + lever_s, e_s])
    v = np.concatenate(
        [
            q_dot[CRANKS],
            rate[:3] + _vcross(omega_p, lever_p),
            0.25 * ep_g(e_p).T @ omega_p,  # G G^T = 4 I and G e = 0 for unit e
            table_dot + _vcross(omega_s, lever_s),
            0.25 * ep_g(e_s).T @ omega_s,
        ]
    )
    return c, v


def build_rigid_model(
    geom: RSSGeometry, mandrel: YMandrel, pose0: np.ndarray, stage0: float = 0.0
) -> RigidBodyModel:
    """Create and assemble the rigid-body layout at pose0 at rest (ReachError if unreachable)."""
    q0, qd0 = initial_coordinates(geom, pose0, stage0)
    platform, payload = geom.platform, stage_payload(geom, mandrel)
    c0, v0 = body_coordinates(geom, q0, qd0, platform.com_array(), payload.com_array())
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    trees = []
    for k, link in enumerate(crank_links(geom)):
        node = mbs.AddNode(
            eii.NodeGenericODE2(
                referenceCoordinates=[0.0],
                initialCoordinates=[float(c0[k])],
                initialCoordinates_t=[0.0],
                numberOfODE2Coordinates=1,
            )
        )
        trees.append(int(mbs.AddObject(tree_object([link], 0, node))))
    bodies = []
    for pos, ep, inertia in (
        (_P_POS, _P_EP, platform),
        (_S_POS, _S_EP, payload),
    ):
        node = mbs.AddNode(
            eii.NodeRigidBodyEP(
                referenceCoordinates=_EP_REFERENCE,
                initialCoordinates=list(np.concatenate([c0[pos], c0[ep]]) - _EP_REFERENCE),
                initialVelocities=list(np.concatenate([v0[pos], v0[ep]])),
                visualization=eii.VNodeRigidBodyEP(show=False),
            )
        )
        body = mbs.AddObject(
            eii.ObjectRigidBody(
                mass=inertia.mass,
                inertia=_inertia6(inertia.inertia_array()),
                nodeNumber=node,
                visualization=eii.VObjectRigidBody(show=False),
            )
        )
        mass_marker = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=body))
        mbs.AddLoad(eii.LoadMassProportional(markerNumber=mass_marker, loadVector=list(GRAVITY)))
        bodies.append(int(body))
    body_p, body_s = bodies
    com_p, com_s = platform.com_array(), payload.com_array()
    rod_markers = []
    for k, p_k in enumerate(geom.platform_anchors()):
        tip = mbs.AddMarker(
            eii.MarkerKinematicTreeRigid(
                objectNumber=trees[k], linkNumber=0, localPosition=[geom.crank_length, 0.0, 0.0]
            )
        )
        anchor = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body_p, localPosition=p_k - com_p))
        rod_markers.append((int(tip), int(anchor)))
        mbs.AddObject(
            eii.ObjectConnectorDistance(
                markerNumbers=[tip, anchor],
                distance=geom.rod_length,
                visualization=eii.VObjectConnectorDistance(show=False),
            )
        )
    table_p = np.array([0.0, 0.0, geom.stage_height]) - com_p
    m_p = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=body_p, localPosition=list(table_p)))
    m_s = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=body_s, localPosition=list(-com_s)))
    mbs.AddObject(
        eii.ObjectJointRevoluteZ(
            markerNumbers=[m_p, m_s], visualization=eii.VObjectJointRevoluteZ(show=False)
        )
    )
    spring = mbs.AddObject(
        eii.ObjectConnectorTorsionalSpringDamper(
            markerNumbers=[m_p, m_s],
            damping=geom.stage_damping,
            visualization=eii.VObjectConnectorTorsionalSpringDamper(show=False),
        )
    )
    mbs.Assemble()
    return RigidBodyModel(
        sc, mbs, trees, int(spring), rod_markers, geom, mandrel, com_p, com_s, stage0
    )


def _inertia6(tensor: np.ndarray) -> list[float]:
    """Exudyn's [Jxx, Jyy, Jzz, Jyz, Jxz, Jxy] of a tensor about the body's reference point."""
    return [tensor[0, 0], tensor[1, 1], tensor[2, 2], tensor[1, 2], tensor[0, 2], tensor[0, 1]]
