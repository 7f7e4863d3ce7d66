"""Kinematic-tree layouts of the 6-RSS plant, and the pieces every layout shares.

Tree layouts: `ObjectKinematicTree`s (minimal coordinates) carry all moving bodies:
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
The 13 coordinates [cranks[6], pose[6], stage] are the minimal coordinates every layout reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from afp_cell.mandrel import YMandrel
from afp_cell.poses import euler_zyx_to_matrix, matrix_to_euler_zyx, rot_z
from afp_cell.rss_geometry import GRAVITY, RigidInertia, RSSGeometry
from afp_cell.rss_kinematics import (
    crank_tips,
    inverse_jacobian,
    inverse_kinematics,
    platform_points,
)
from afp_cell.rss_statics import stage_payload

N_COORDS = 13
CRANKS = slice(0, 6)
POSE = slice(6, 12)
STAGE = 12
PLATFORM_LINK = 11


@dataclass
class TreeModel:
    """An assembled Exudyn system of the robot and the indices needed to drive and read it."""

    system_container: exu.SystemContainer
    mbs: exu.MainSystem
    trees: list[tuple[int, slice]]  # (object index, its slice of the 13 coordinates)
    rod_markers: list[tuple[int, int]]  # (crank tip, platform anchor) marker of each rod
    geometry: RSSGeometry
    mandrel: YMandrel

    stage_reference: float = 0.0  # unused: the stage tree coordinate is multi-turn already
    _forces: np.ndarray = field(default_factory=lambda: np.full(N_COORDS, np.nan))

    def coordinates(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q_dot), 13 each: cranks[6], pose[6], stage[1]."""
        data = self.mbs.systemData
        return np.asarray(data.GetODE2Coordinates()), np.asarray(data.GetODE2Coordinates_t())

    def read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q_dot) and the mandrel (stage table) pose in the base frame."""
        q, qd = self.coordinates()
        r_p = euler_zyx_to_matrix(q[9], q[10], q[11])
        table = q[6:9] + self.geometry.stage_height * r_p[:, 2]
        return q, qd, np.concatenate([table, matrix_to_euler_zyx(r_p @ rot_z(q[STAGE]))])

    def accelerations(self) -> np.ndarray:
        return np.asarray(self.mbs.systemData.GetODE2Coordinates_tt())

    def set_joint_forces(self, forces: np.ndarray) -> None:
        """Generalized forces on the 13 tree coordinates (crank torques, 0 x 6, stage torque);
        only trees whose forces changed are written (each write is a Python-to-C++ call)."""
        for tree, part in self.trees:
            if not np.array_equal(forces[part], self._forces[part]):
                self.mbs.SetObjectParameter(tree, "jointForceVector", forces[part])
        self._forces = np.array(forces, dtype=float)

    def set_state(self, q: np.ndarray, q_dot: np.ndarray) -> None:
        data = self.mbs.systemData
        for cfg in (exu.ConfigurationType.Current, exu.ConfigurationType.Initial):
            data.SetODE2Coordinates(np.asarray(q).tolist(), cfg)
            data.SetODE2Coordinates_t(np.asarray(q_dot).tolist(), cfg)

    def rod_lengths(self) -> np.ndarray:
        q, _ = self.coordinates()
        diff = platform_points(self.geometry, q[POSE]) - crank_tips(self.geometry, q[CRANKS])
        return np.linalg.norm(diff, axis=1)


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


TREE_LAYOUTS = {
    "single": ((0, 13),),
    "two": ((0, 6), (6, 13)),
    "split": ((0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 13)),
}
"""Tree layouts over the 13 links [cranks 0..5, platform chain 6..11, stage 12], as ranges:
one multi-root tree, cranks + platform, or every crank its own tree. Same physics; they differ
in cost because a tree marker evaluates its whole tree (see bench/bench_parallel_plant.py)."""


def build_tree_model(
    geom: RSSGeometry, mandrel: YMandrel, pose0: np.ndarray, stage0: float, layout: str
) -> TreeModel:
    """Create and assemble a tree layout (a key of TREE_LAYOUTS) at pose0 at rest."""
    q0, qd0 = initial_coordinates(geom, pose0, stage0)
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    links = _links(geom, mandrel)
    trees, where = [], {}
    for lo, hi in TREE_LAYOUTS[layout]:
        node = mbs.AddNode(
            eii.NodeGenericODE2(
                referenceCoordinates=[0.0] * (hi - lo),
                initialCoordinates=list(q0[lo:hi]),
                initialCoordinates_t=list(qd0[lo:hi]),
                numberOfODE2Coordinates=hi - lo,
            )
        )
        tree = mbs.AddObject(tree_object(links[lo:hi], lo, node))
        trees.append((int(tree), slice(lo, hi)))
        where.update({k: (int(tree), k - lo) for k in range(lo, hi)})
    rod_markers = []
    for k, p_k in enumerate(geom.platform_anchors()):
        tip = _marker(mbs, where[k], [geom.crank_length, 0.0, 0.0])
        anchor = _marker(mbs, where[PLATFORM_LINK], p_k)
        rod_markers.append((tip, anchor))
        mbs.AddObject(
            eii.ObjectConnectorDistance(
                markerNumbers=[tip, anchor],
                distance=geom.rod_length,
                visualization=eii.VObjectConnectorDistance(show=False),
            )
        )
    mbs.Assemble()
    return TreeModel(sc, mbs, trees, rod_markers, geom, mandrel)


def _marker(mbs: exu.MainSystem, tree_link: tuple[int, int], position) -> int:
    tree, link = tree_link
    return int(
        mbs.AddMarker(
            eii.MarkerKinematicTreeRigid(
                objectNumber=tree, linkNumber=link, localPosition=list(position)
            )
        )
    )


@dataclass(frozen=True)
class _Link:
    jtype: object
    parent: int  # global link index, -1 = base
    rot: np.ndarray
    offset: np.ndarray
    body: RigidInertia | None
    damping: float


def _links(geom: RSSGeometry, mandrel: YMandrel) -> list[_Link]:
    """The 13 links: cranks, platform chain Px Py Pz Rz Ry Rx (platform body last), stage."""
    jt = exu.JointType
    eye, zero = np.eye(3), np.zeros(3)
    out = crank_links(geom)
    chain = (jt.PrismaticX, jt.PrismaticY, jt.PrismaticZ, jt.RevoluteZ, jt.RevoluteY)
    for i, jtype in enumerate(chain):
        out.append(_Link(jtype, -1 if i == 0 else 5 + i, eye, zero, None, 0.0))
    out.append(_Link(jt.RevoluteX, 10, eye, zero, geom.platform, 0.0))
    stage_offset = np.array([0.0, 0.0, geom.stage_height])
    payload = stage_payload(geom, mandrel)
    out.append(_Link(jt.RevoluteZ, 11, eye, stage_offset, payload, geom.stage_damping))
    return out


def crank_links(geom: RSSGeometry) -> list[_Link]:
    """The six crank links: revolute about the crank axis at B_k, local x towards the tip."""
    e1, e2, axis = geom.crank_frames()
    return [
        _Link(
            exu.JointType.RevoluteZ,
            -1,
            np.column_stack([e1[k], e2[k], axis[k]]),
            b_k,
            _crank_body(geom),
            geom.crank_damping,
        )
        for k, b_k in enumerate(geom.base_pivots())
    ]


def tree_object(links: list[_Link], first: int, node: int) -> eii.ObjectKinematicTree:
    """One ObjectKinematicTree of consecutive links; global link `first` becomes local 0."""
    n = len(links)
    bodies = [ln.body or RigidInertia(0.0) for ln in links]
    return eii.ObjectKinematicTree(
        nodeNumber=node,
        gravity=list(GRAVITY),
        jointTypes=[ln.jtype for ln in links],
        linkParents=[-1 if ln.parent < first else ln.parent - first for ln in links],
        jointTransformations=_matrix_list([ln.rot for ln in links]),
        jointOffsets=_vector_list([ln.offset for ln in links]),
        linkInertiasCOM=_matrix_list([b.inertia_array() for b in bodies]),
        linkCOMs=_vector_list([b.com_array() for b in bodies]),
        linkMasses=[b.mass for b in bodies],
        jointForceVector=[0.0] * n,
        jointPositionOffsetVector=[0.0] * n,
        jointVelocityOffsetVector=[0.0] * n,
        jointPControlVector=[0.0] * n,
        jointDControlVector=[ln.damping for ln in links],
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
