"""The M-20iA with the AFP head as an Exudyn kinematic tree, and its co-simulation unit.

Model: `exudyn.robotics.Robot` + `CreateKinematicTree` (6 minimal coordinates, no constraints)
integrating eq. 6.1, M(q) qdd + C(q, qd) qd + G(q) + tau_f(qd) = tau - tau_d.

Frames: Exudyn's tree offers only positive joint axes ('Rx', 'Ry', 'Rz'); the M-20iA has axes
-y and -x. A joint about -e_k is a joint about +e_k in a frame turned by F (180 deg about an axis
normal to e_k), so each link's Exudyn frame is its ROS-I frame times F_i, the preHT becomes
F_parent^T Trans(offset) F_i, and COMs/inertias are expressed through F_i. The Exudyn joint
coordinates and torques are then exactly ROS-I's joint angles and torques. The base pose is
folded into the first link's preHT, since CreateKinematicTree ignores a base rotation.

Friction (inside the integration): viscous Fv qd through the tree's joint D-control (P = 0,
velocity offset 0: torque -D qd, evaluated in C++ at every stage); the smoothed Coulomb term
Fc tanh(qd / eps) through the tree's force user function (a Python call per RK stage), only if
some Fc != 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
from exudyn.robotics import Robot, RobotBase, RobotLink, RobotTool

from plant_exudyn.m20ia import M20iAParameters
from plant_exudyn.poses import pose_to_transform, rot_x, rot_z

_AXIS_NAMES = ("x", "y", "z")


@dataclass
class SerialRobotModel:
    """Handles of a built robot inside a MainSystem."""

    mbs: exu.MainSystem
    params: M20iAParameters
    node: int
    tree: int
    flange_sensor_pos: int
    flange_sensor_rot: int
    roller_sensor_pos: int
    com_sensors: tuple[int, ...]
    flange_in_link6: np.ndarray  # rotation of F_es in the Exudyn frame of link 6

    def q(self) -> np.ndarray:
        return np.array(self.mbs.systemData.GetODE2Coordinates())

    def qd(self) -> np.ndarray:
        return np.array(self.mbs.systemData.GetODE2Coordinates_t())

    def flange_transform(self) -> np.ndarray:
        """4x4 pose of F_es in the world frame."""
        t = np.eye(4)
        t[:3, :3] = self._rotation()
        t[:3, 3] = self.mbs.GetSensorValues(self.flange_sensor_pos)
        return t

    def roller_transform(self) -> np.ndarray:
        """4x4 pose of F_r (orientation of F_es, origin offset along the head)."""
        t = np.eye(4)
        t[:3, :3] = self._rotation()
        t[:3, 3] = self.mbs.GetSensorValues(self.roller_sensor_pos)
        return t

    def com_positions(self) -> np.ndarray:
        """World positions of the six link COMs (head merged into link 6)."""
        return np.array([self.mbs.GetSensorValues(s) for s in self.com_sensors])

    def _rotation(self) -> np.ndarray:
        r6 = np.asarray(self.mbs.GetSensorValues(self.flange_sensor_rot)).reshape(3, 3)
        return r6 @ self.flange_in_link6


def _flip(axis: np.ndarray) -> tuple[str, np.ndarray]:
    """Exudyn joint type and frame turn F for a signed unit axis (see module docstring)."""
    k = int(np.argmax(np.abs(axis)))
    if abs(abs(axis[k]) - 1.0) > 1e-12 or np.count_nonzero(axis) != 1:
        raise ValueError(f"joint axis {axis} is not a signed coordinate axis")
    if axis[k] > 0:
        return "R" + _AXIS_NAMES[k], np.eye(3)
    return "R" + _AXIS_NAMES[k], rot_x(np.pi) if k == 2 else rot_z(np.pi)


def _ht(r: np.ndarray, p: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    t[:3, :3] = r
    t[:3, 3] = p
    return t


def build_serial_robot(
    mbs: exu.MainSystem,
    params: M20iAParameters,
    q0: np.ndarray | None = None,
    qd0: np.ndarray | None = None,
) -> SerialRobotModel:
    """Add the robot to `mbs` (not assembled); initial joint state q0, qd0 (default 0)."""
    robot = Robot(gravity=list(params.gravity), base=RobotBase(), tool=RobotTool())
    parent_flip = np.eye(3)
    base = pose_to_transform(np.asarray(params.base_pose, float))
    inertia = params.link_inertia_data()
    for i in range(6):
        jtype, flip = _flip(np.asarray(params.joint_axes[i], float))
        pre = _ht(parent_flip.T, np.zeros(3)) @ _ht(np.eye(3), np.array(params.joint_offsets[i]))
        pre = pre @ _ht(flip, np.zeros(3))
        if i == 0:
            pre = base @ pre
        mass, com, inr = inertia[i]
        robot.AddLink(
            RobotLink(
                mass=mass,
                COM=flip.T @ com,
                inertia=flip.T @ inr @ flip,
                jointType=jtype,
                preHT=pre,
                PDcontrol=(0.0, float(params.viscous[i])),
            )
        )
        parent_flip = flip
    fc = np.asarray(params.coulomb, float)
    eps = float(params.coulomb_eps)
    user = 0
    if np.any(fc != 0.0):

        def user(mbs_, t, item, q, q_t):  # noqa: ARG001 - Exudyn's signature
            return -fc * np.tanh(np.asarray(q_t) / eps)

    handles = robot.CreateKinematicTree(mbs, forceUserFunction=user)
    node, tree = handles["nodeGeneric"], handles["objectKinematicTree"]
    mbs.SetNodeParameter(node, "initialCoordinates", list(_vec6(q0)))
    mbs.SetNodeParameter(node, "initialCoordinates_t", list(_vec6(qd0)))
    mbs.SetObjectParameter(tree, "jointForceVector", [0.0] * 6)
    mbs.SetObjectParameter(tree, "jointPositionOffsetVector", [0.0] * 6)
    mbs.SetObjectParameter(tree, "jointVelocityOffsetVector", [0.0] * 6)
    mbs.SetObjectParameter(tree, "jointPControlVector", [0.0] * 6)
    flange_in_link6 = parent_flip.T @ params.flange_rotation()

    def sensor(link: int, local: np.ndarray, kind: exu.OutputVariableType) -> int:
        return mbs.AddSensor(
            eii.SensorKinematicTree(
                objectNumber=tree,
                linkNumber=link,
                localPosition=list(local),
                outputVariableType=kind,
                writeToFile=False,
                storeInternal=False,
            )
        )

    pos = exu.OutputVariableType.Position
    roller_local = flange_in_link6 @ np.asarray(params.roller_offset, float)
    return SerialRobotModel(
        mbs=mbs,
        params=params,
        node=node,
        tree=tree,
        flange_sensor_pos=sensor(5, np.zeros(3), pos),
        flange_sensor_rot=sensor(5, np.zeros(3), exu.OutputVariableType.RotationMatrix),
        roller_sensor_pos=sensor(5, roller_local, pos),
        com_sensors=tuple(
            sensor(i, np.asarray(robot.GetLink(i).COM, float), pos) for i in range(6)
        ),
        flange_in_link6=flange_in_link6,
    )


def _vec6(v: np.ndarray | None) -> np.ndarray:
    return np.zeros(6) if v is None else np.asarray(v, float).reshape(6)
