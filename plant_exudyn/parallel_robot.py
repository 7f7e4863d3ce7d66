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

from collections.abc import Mapping
from dataclasses import dataclass

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np

from cosim.time import to_s
from cosim.unit import Port, Unit, UnitDescription
from plant_exudyn.lockstep import LockstepConfig, LockstepSolver
from plant_exudyn.mandrel import YMandrel, check_fit, combine_inertias
from plant_exudyn.poses import transform_to_pose
from plant_exudyn.rss_geometry import GRAVITY, RigidInertia, RSSGeometry
from plant_exudyn.rss_kinematics import (
    check_crank_range,
    crank_tips,
    inverse_jacobian,
    inverse_kinematics,
    platform_points,
    stage_transform,
)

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
    trees: list[tuple[int, slice]]  # (object index, its slice of the 13 coordinates)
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
        for tree, part in self.trees:
            self.mbs.SetObjectParameter(tree, "jointForceVector", forces[part])

    def set_state(self, q: np.ndarray, q_dot: np.ndarray) -> None:
        data = self.mbs.systemData
        for cfg in (exu.ConfigurationType.Current, exu.ConfigurationType.Initial):
            data.SetODE2Coordinates(q, cfg)
            data.SetODE2Coordinates_t(q_dot, cfg)

    def rod_lengths(self) -> np.ndarray:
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


LAYOUTS = {
    "single": ((0, 13),),
    "two": ((0, 6), (6, 13)),
    "split": ((0, 1), (1, 2), (2, 3), (3, 4), (4, 5), (5, 6), (6, 13)),
}
"""Tree layouts over the 13 links [cranks 0..5, platform chain 6..11, stage 12], as ranges:
one multi-root tree, cranks + platform, or every crank its own tree. Same physics; they differ
in cost because a tree marker evaluates its whole tree (see bench/bench_parallel_plant.py)."""


def build_model(
    geom: RSSGeometry | None = None,
    mandrel: YMandrel | None = None,
    pose0: np.ndarray | None = None,
    stage0: float = 0.0,
    layout: str = "split",
) -> ParallelRobotModel:
    """Create and assemble the Exudyn system at pose0 (default home) at rest."""
    geom = geom or RSSGeometry()
    mandrel = mandrel or YMandrel()
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}")
    check_fit(mandrel)
    q0, qd0 = initial_coordinates(geom, geom.home_pose() if pose0 is None else pose0, stage0)
    check_crank_range(q0[CRANKS])
    sc = exu.SystemContainer()
    mbs = sc.AddSystem()
    links = _links(geom, mandrel)
    trees, where = [], {}
    for lo, hi in LAYOUTS[layout]:
        node = mbs.AddNode(
            eii.NodeGenericODE2(
                referenceCoordinates=[0.0] * (hi - lo),
                initialCoordinates=list(q0[lo:hi]),
                initialCoordinates_t=list(qd0[lo:hi]),
                numberOfODE2Coordinates=hi - lo,
            )
        )
        tree = mbs.AddObject(_tree_object(links[lo:hi], lo, node))
        trees.append((int(tree), slice(lo, hi)))
        where.update({k: (int(tree), k - lo) for k in range(lo, hi)})
    for k, p_k in enumerate(geom.platform_anchors()):
        tip = _marker(mbs, where[k], [geom.crank_length, 0.0, 0.0])
        anchor = _marker(mbs, where[PLATFORM_LINK], p_k)
        mbs.AddObject(
            eii.ObjectConnectorDistance(
                markerNumbers=[tip, anchor],
                distance=geom.rod_length,
                visualization=eii.VObjectConnectorDistance(show=False),
            )
        )
    mbs.Assemble()
    return ParallelRobotModel(sc, mbs, trees, geom, mandrel)


def _marker(mbs: exu.MainSystem, tree_link: tuple[int, int], position) -> int:
    tree, link = tree_link
    return mbs.AddMarker(
        eii.MarkerKinematicTreeRigid(
            objectNumber=tree, linkNumber=link, localPosition=list(position)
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
    e1, e2, axis = geom.crank_frames()
    eye, zero = np.eye(3), np.zeros(3)
    out = [
        _Link(
            jt.RevoluteZ,
            -1,
            np.column_stack([e1[k], e2[k], axis[k]]),
            b_k,
            _crank_body(geom),
            geom.crank_damping,
        )
        for k, b_k in enumerate(geom.base_pivots())
    ]
    chain = (jt.PrismaticX, jt.PrismaticY, jt.PrismaticZ, jt.RevoluteZ, jt.RevoluteY)
    for i, jtype in enumerate(chain):
        out.append(_Link(jtype, -1 if i == 0 else 5 + i, eye, zero, None, 0.0))
    out.append(_Link(jt.RevoluteX, 10, eye, zero, geom.platform, 0.0))
    stage_offset = np.array([0.0, 0.0, geom.stage_height])
    payload = stage_payload(geom, mandrel)
    out.append(_Link(jt.RevoluteZ, 11, eye, stage_offset, payload, geom.stage_damping))
    return out


def _tree_object(links: list[_Link], first: int, node: int) -> eii.ObjectKinematicTree:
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


@dataclass
class JointPid:
    """The robot's built-in joint PID (eq. 5.48), discrete at the plant step dt:
    e_k = theta_d - theta(t_k), I_k = I_(k-1) + e_k dt, D_k = (e_k - e_(k-1)) / dt (0 at k = 0),
    tau_k = kp e_k + ki I_k + kd D_k, held over [t_k, t_k + dt). Gains are estimates."""

    kp: np.ndarray
    ki: np.ndarray
    kd: np.ndarray
    integral: np.ndarray
    previous: np.ndarray | None = None

    def torque(self, error: np.ndarray, dt: float, commit: bool = True) -> np.ndarray:
        integral = self.integral + error * dt
        rate = np.zeros_like(error) if self.previous is None else (error - self.previous) / dt
        if commit:
            self.integral, self.previous = integral, error.copy()
        return self.kp * error + self.ki * integral + self.kd * rate

    def state(self) -> tuple[np.ndarray, np.ndarray | None]:
        prev = None if self.previous is None else self.previous.copy()
        return self.integral.copy(), prev

    def set_state(self, state: tuple[np.ndarray, np.ndarray | None]) -> None:
        self.integral = state[0].copy()
        self.previous = None if state[1] is None else state[1].copy()


def static_crank_torques(
    geom: RSSGeometry, mandrel: YMandrel, pose: np.ndarray, stage: float = 0.0
) -> np.ndarray:
    """Crank torques holding the robot at rest at `pose` (J_inv^-T G, via the task-space model)."""
    from controllers.parallel_dynamics import ParallelDynamics, numeric

    dyn = ParallelDynamics(geom, stage_payload(geom, mandrel))
    _, _, grav, _, _ = dyn.task_terms(pose, np.zeros(6), stage, 0.0)
    return numeric(dyn.crank_torques, pose, grav)


def use_newmark_index3(settings: exu.SimulationSettings) -> None:
    """Trapezoidal Newmark (beta 1/4, gamma 1/2) with position-level (index-3) constraints: the
    rods keep their length to the Newton tolerance, and the state is coordinates, velocities and
    accelerations only, so Get/SetSystemState rollback is bit exact (generalized-alpha keeps
    unsaved algorithmic accelerations; index-2 lets the rod lengths drift ~1e-6 m per second)."""
    ga = settings.timeIntegration.generalizedAlpha
    ga.useNewmark = True
    ga.useIndex2Constraints = False
    ga.newmarkBeta = 0.25
    ga.newmarkGamma = 0.5


# Estimates (the gains identified in the thesis' ref. [119] are not public), chosen for the
# crank-space inertia of this model (eigenvalues 0.027..0.54 kg m^2 at home): damped, with
# kd dt / J_min < 1 at dt = 1 ms. (400 / 4000 / 4 was unstable on the slow mode.)
DEFAULT_KP = (2000.0,) * 6  # N m/rad
DEFAULT_KI = (10000.0,) * 6  # N m/(rad s)
DEFAULT_KD = (20.0,) * 6  # N m s/rad
DEFAULT_STAGE_GAINS = (20.0, 100.0, 0.4)  # kp, ki, kd of the stage servo (estimates)


class ParallelRobotUnit(Unit):
    """The 6-RSS robot with rotary stage and Y mandrel as a co-simulation plant (feedthrough False).

    input_mode "position": inputs theta_d[6] (desired crank angles) go through the built-in joint
    PID (eq. 5.48, `JointPid`); "torque": inputs tau[6] are the crank torques. In both modes
    stage_d[1] is the stage angle command for the stage's own PID. Desired crank angles outside
    (-0.9948, 0.9948) rad, or actual ones leaving it, raise ReachError naming the leg. Outputs
    after do_step(t, dt) are the state at t + dt. Lifecycle: see cosim.unit; the Exudyn system is
    built in setup() and the solver initialised in start() with the first inputs applied.
    In position mode the PID integrator starts preloaded with the static holding torque at pose0
    (a robot resting on its servos), so the plant starts at rest, not sagging.
    """

    supports_state = True

    def __init__(
        self,
        name: str,
        input_mode: str = "position",
        substeps: int = 1,
        solver: str = "Newmark",
        geometry: RSSGeometry | None = None,
        mandrel: YMandrel | None = None,
        layout: str = "split",
        newton_tolerance: float = 1e-10,
    ):
        super().__init__(name)
        if layout not in LAYOUTS:
            raise ValueError(f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}")
        self.layout = layout
        if input_mode not in ("position", "torque"):
            raise ValueError(f"input_mode must be 'position' or 'torque', not {input_mode!r}")
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, not {substeps}")
        self.input_mode = input_mode
        self._command_name = "theta_d" if input_mode == "position" else "tau"
        self.substeps = int(substeps)
        self.solver = solver
        self.lockstep = LockstepConfig(
            solver="GeneralizedAlpha" if solver == "Newmark" else solver,
            newton_relative_tolerance=newton_tolerance,
        )
        self.geometry = geometry or RSSGeometry()
        self.mandrel = mandrel or YMandrel()
        check_fit(self.mandrel)
        self.model: ParallelRobotModel | None = None

    def describe(self) -> UnitDescription:
        cmd = (
            Port("theta_d", 6, "rad", "desired crank angles (built-in PID, eq. 5.48)")
            if self.input_mode == "position"
            else Port("tau", 6, "N.m", "crank torques")
        )
        home = tuple(self.geometry.home_pose())
        return UnitDescription(
            inputs=(cmd, Port("stage_d", 1, "rad", "stage angle command")),
            outputs=(
                Port("theta", 6, "rad", "crank angles"),
                Port("theta_dot", 6, "rad/s", "crank rates"),
                Port("pose", 6, "", "platform pose [m, rad] in the base frame (eq. 3.3)"),
                Port("pose_dot", 6, "", "time derivative of the pose vector [m/s, rad/s]"),
                Port("stage", 1, "rad", "stage angle, unwrapped (multi-turn)"),
                Port("mandrel_pose", 6, "", "mandrel (stage table) frame pose in the base frame"),
            ),
            parameters=(
                Port("pose0", 6, "", "initial platform pose [m, rad]", home),
                Port("stage0", 1, "rad", "initial stage angle"),
                Port("kp", 6, "N.m/rad", "joint PID proportional gains", DEFAULT_KP),
                Port("ki", 6, "N.m/(rad.s)", "joint PID integral gains", DEFAULT_KI),
                Port("kd", 6, "N.m.s/rad", "joint PID derivative gains", DEFAULT_KD),
                Port("stage_gains", 3, "", "stage PID kp, ki, kd", DEFAULT_STAGE_GAINS),
            ),
            feedthrough=False,
            kind="parallel_robot",
            info={"input_mode": self.input_mode, "substeps": self.substeps},
        )

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        desc = self.describe()
        par = {
            p.name: np.asarray(parameters.get(p.name, p.start_value()), float)
            for p in desc.parameters
        }
        self.pose0, stage0 = par["pose0"], float(par["stage0"][0])
        self.model = build_model(self.geometry, self.mandrel, self.pose0, stage0, self.layout)
        theta0 = self.model.coordinates()[0][CRANKS]
        preload = np.zeros(6)
        if self.input_mode == "position":
            preload = static_crank_torques(self.geometry, self.mandrel, self.pose0, stage0)
        ki = par["ki"]
        integral = np.divide(preload, ki, out=np.zeros(6), where=ki != 0.0)
        self.pid = JointPid(par["kp"], ki, par["kd"], integral)
        sg = par["stage_gains"]
        self.stage_pid = JointPid(sg[:1], sg[1:2], sg[2:3], np.zeros(1))
        self.command = theta0.copy() if self.input_mode == "position" else np.zeros(6)
        self.stage_command = np.array([stage0])
        self.time_s = to_s(start_ns)
        self.stepper = LockstepSolver(self.model.mbs, self.lockstep)
        if self.solver == "Newmark":
            use_newmark_index3(self.stepper.settings)
        self._forces = np.zeros(N_COORDS)

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        for name, value in values.items():
            v = np.asarray(value, dtype=float)
            if name == self._command_name:
                if name == "theta_d":
                    check_crank_range(v)
                self.command = v.copy()
            elif name == "stage_d":
                self.stage_command = v.copy()
            else:
                raise KeyError(f"{self.name}: no input named {name!r}")

    def start(self) -> None:
        self._apply_forces(dt=None)
        self.stepper.initialize(self.time_s)

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        dt = to_s(dt_ns)
        self._apply_forces(dt)
        self.stepper.advance(to_s(t_ns + dt_ns), self.substeps, dt / self.substeps)
        self.time_s = self.stepper.time_s
        check_crank_range(self.model.coordinates()[0][CRANKS])

    def _apply_forces(self, dt: float | None) -> None:
        """Joint torques for the coming step; dt None = preview at start (PID state kept)."""
        q, _ = self.model.coordinates()
        f = self._forces
        step = 1e-3 if dt is None else dt
        commit = dt is not None
        if self.input_mode == "position":
            f[CRANKS] = self.pid.torque(self.command - q[CRANKS], step, commit)
        else:
            f[CRANKS] = self.command
        f[STAGE] = self.stage_pid.torque(self.stage_command - q[STAGE : STAGE + 1], step, commit)[0]
        self.model.set_joint_forces(f)

    def get_outputs(self) -> dict[str, np.ndarray]:
        q, qd = self.model.coordinates()
        pose = q[POSE].copy()
        mandrel = transform_to_pose(stage_transform(self.geometry, pose, q[STAGE]))
        return {
            "theta": q[CRANKS].copy(),
            "theta_dot": qd[CRANKS].copy(),
            "pose": pose,
            "pose_dot": qd[POSE].copy(),
            "stage": q[STAGE : STAGE + 1].copy(),
            "mandrel_pose": mandrel,
        }

    def save_state(self):
        return (
            self.stepper.save_state(),
            self.pid.state(),
            self.stage_pid.state(),
            self.command.copy(),
            self.stage_command.copy(),
            self.time_s,
        )

    def restore_state(self, state) -> None:
        solver, pid, stage_pid, command, stage_command, time_s = state
        self.stepper.restore_state(solver)
        self.pid.set_state(pid)
        self.stage_pid.set_state(stage_pid)
        self.command, self.stage_command = command.copy(), stage_command.copy()
        self.time_s = time_s

    def end(self) -> None:
        stepper = getattr(self, "stepper", None)
        if stepper is not None:
            stepper.finalize()
