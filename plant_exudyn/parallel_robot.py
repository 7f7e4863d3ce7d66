"""Exudyn model of the 6-RSS parallel robot with rotary stage and Y mandrel.

One multi-root `ObjectKinematicTree` (minimal coordinates) carries all moving bodies:
- links 0..5: the cranks, each a root on a revolute joint at its base pivot B_k;
- links 6..11: the platform as a chain Px, Py, Pz, Rz, Ry, Rx (massless except the last), so
  its six coordinates ARE the pose vector [x, y, z, alpha, beta, gamma] with
  R = Rz(alpha) Ry(beta) Rx(gamma) (eq. 3.3); the platform body (with the stage housing) is
  link 11;
- link 12: the stage table (AGR75 class) on a revolute joint about the platform z axis at
  `stage_height`, carrying the Y mandrel rigidly.
The six massless rods are `ObjectConnectorDistance` constraints between crank tips and platform
anchors (they close the loops without six idle rod-spin DOFs). 13 coordinates - 6 constraints
= 7 DOF. Crank and stage viscous friction act through the tree's joint D-control (velocity
offset 0), so they are integrated implicitly. The initial state comes from the closed-form IK.
"""

from __future__ import annotations

from dataclasses import dataclass

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from plant_exudyn.mandrel import YMandrel, check_fit, combine_inertias
from plant_exudyn.rss_geometry import GRAVITY, RigidInertia, RSSGeometry
from plant_exudyn.rss_kinematics import check_crank_range, inverse_jacobian, inverse_kinematics

N_COORDS = 13
CRANKS = slice(0, 6)
POSE = slice(6, 12)
STAGE = 12
PLATFORM_LINK = 11


@dataclass
class ParallelRobotModel:
    """An assembled Exudyn system of the robot and the indices needed to drive and read it."""

    system_container: exu.SystemContainer
    mbs: exu.MainSystem
    tree: int
    node: int
    geometry: RSSGeometry
    mandrel: YMandrel

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q_dot), 13 each: cranks[6], pose[6], stage[1]."""
        data = self.mbs.systemData
        return np.asarray(data.GetODE2Coordinates()), np.asarray(data.GetODE2Coordinates_t())

    def accelerations(self) -> np.ndarray:
        return np.asarray(self.mbs.systemData.GetODE2Coordinates_tt())

    def set_joint_forces(self, forces: np.ndarray) -> None:
        """Generalized forces on the 13 tree coordinates (crank torques, 0 x 6, stage torque)."""
        self.mbs.SetObjectParameter(self.tree, "jointForceVector", forces)

    def set_state(self, q: np.ndarray, q_dot: np.ndarray) -> None:
        data = self.mbs.systemData
        for cfg in (exu.ConfigurationType.Current, exu.ConfigurationType.Initial):
            data.SetODE2Coordinates(q, cfg)
            data.SetODE2Coordinates_t(q_dot, cfg)

    def rod_lengths(self) -> np.ndarray:
        from plant_exudyn.rss_kinematics import crank_tips, platform_points

        q, _ = self.coordinates()
        diff = platform_points(self.geometry, q[POSE]) - crank_tips(self.geometry, q[CRANKS])
        return np.linalg.norm(diff, axis=1)


def stage_payload(geom: RSSGeometry, mandrel: YMandrel) -> RigidInertia:
    """Stage table + chuck + mandrel as one rigid body in the stage table frame."""
    return combine_inertias([geom.stage_rotor, mandrel.inertia()])


def initial_coordinates(
    geom: RSSGeometry, pose: np.ndarray, stage: float = 0.0, pose_dot: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Consistent (q, q_dot) from the IK: ReachError if the pose is out of the workspace."""
    pose = np.asarray(pose, dtype=float)
    theta = inverse_kinematics(geom, pose)
    q = np.concatenate([theta, pose, [stage]])
    q_dot = np.zeros(N_COORDS)
    if pose_dot is not None:
        q_dot[POSE] = pose_dot
        q_dot[CRANKS] = inverse_jacobian(geom, pose, theta) @ pose_dot
    return q, q_dot


def build_model(
    geom: RSSGeometry | None = None,
    mandrel: YMandrel | None = None,
    pose0: np.ndarray | None = None,
    stage0: float = 0.0,
) -> ParallelRobotModel:
    """Create and assemble the Exudyn system at pose0 (default home) at rest."""
    geom = geom or RSSGeometry()
    mandrel = mandrel or YMandrel()
    check_fit(mandrel)
    q0, qd0 = initial_coordinates(geom, geom.home_pose() if pose0 is None else pose0, stage0)
    check_crank_range(q0[CRANKS])
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    node = mbs.AddNode(
        eii.NodeGenericODE2(
            referenceCoordinates=[0.0] * N_COORDS,
            initialCoordinates=list(q0),
            initialCoordinates_t=list(qd0),
            numberOfODE2Coordinates=N_COORDS,
        )
    )
    tree = mbs.AddObject(_tree_object(geom, mandrel, node))
    e1, _, _ = geom.crank_frames()
    for k, p_k in enumerate(geom.platform_anchors()):
        tip = mbs.AddMarker(
            eii.MarkerKinematicTreeRigid(
                objectNumber=tree, linkNumber=k, localPosition=[geom.crank_length, 0.0, 0.0]
            )
        )
        anchor = mbs.AddMarker(
            eii.MarkerKinematicTreeRigid(
                objectNumber=tree, linkNumber=PLATFORM_LINK, localPosition=list(p_k)
            )
        )
        mbs.AddObject(
            eii.ObjectConnectorDistance(
                markerNumbers=[tip, anchor],
                distance=geom.rod_length,
                visualization=eii.VObjectConnectorDistance(show=False),
            )
        )
    mbs.Assemble()
    return ParallelRobotModel(sc, mbs, int(tree), int(node), geom, mandrel)


def _tree_object(geom: RSSGeometry, mandrel: YMandrel, node: int) -> eii.ObjectKinematicTree:
    jt = exu.JointType
    e1, e2, axis = geom.crank_frames()
    zero33 = np.zeros((3, 3))
    types, parents, rots, offsets, masses, coms, inertias = [], [], [], [], [], [], []

    def link(jtype, parent, rot, offset, body: RigidInertia | None) -> None:
        types.append(jtype)
        parents.append(parent)
        rots.append(np.asarray(rot, dtype=float))
        offsets.append(np.asarray(offset, dtype=float))
        masses.append(0.0 if body is None else body.mass)
        coms.append(np.zeros(3) if body is None else body.com_array())
        inertias.append(zero33 if body is None else body.inertia_array())

    for k, b_k in enumerate(geom.base_pivots()):
        link(jt.RevoluteZ, -1, np.column_stack([e1[k], e2[k], axis[k]]), b_k, _crank_body(geom))
    eye = np.eye(3)
    for i, jtype in enumerate((jt.PrismaticX, jt.PrismaticY, jt.PrismaticZ, jt.RevoluteZ)):
        link(jtype, -1 if i == 0 else 5 + i, eye, np.zeros(3), None)
    link(jt.RevoluteY, 9, eye, np.zeros(3), None)
    link(jt.RevoluteX, 10, eye, np.zeros(3), geom.platform)
    link(jt.RevoluteZ, 11, eye, [0.0, 0.0, geom.stage_height], stage_payload(geom, mandrel))
    damping = [geom.crank_damping] * 6 + [0.0] * 6 + [geom.stage_damping]
    return eii.ObjectKinematicTree(
        nodeNumber=node,
        gravity=list(GRAVITY),
        jointTypes=types,
        linkParents=parents,
        jointTransformations=_matrix_list(rots),
        jointOffsets=_vector_list(offsets),
        linkInertiasCOM=_matrix_list(inertias),
        linkCOMs=_vector_list(coms),
        linkMasses=masses,
        jointForceVector=[0.0] * N_COORDS,
        jointPositionOffsetVector=[0.0] * N_COORDS,
        jointVelocityOffsetVector=[0.0] * N_COORDS,
        jointPControlVector=[0.0] * N_COORDS,
        jointDControlVector=damping,
        visualization=eii.VObjectKinematicTree(show=False),
    )


def _matrix_list(items: list[np.ndarray]) -> exu.Matrix3DList:
    out = exu.Matrix3DList()
    for m in items:
        out.Append(m)
    return out


def _vector_list(items: list[np.ndarray]) -> exu.Vector3DList:
    out = exu.Vector3DList()
    for v in items:
        out.Append(v)
    return out


def _crank_body(geom: RSSGeometry) -> RigidInertia:
    """Uniform bar along local x from the pivot to the tip, plus the hub about local z."""
    m, a = geom.crank_mass, geom.crank_length
    i_bar = m * a * a / 12.0
    ixx = geom.crank_hub_inertia * 0.5
    tensor = ((ixx, 0.0, 0.0), (0.0, i_bar, 0.0), (0.0, 0.0, i_bar + geom.crank_hub_inertia))
    return RigidInertia(m, (0.5 * a, 0.0, 0.0), tensor)
