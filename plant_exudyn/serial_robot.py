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
Fc tanh(qd / eps) through the tree's force user function, only if some Fc != 0, given as an
Exudyn symbolic function: an expression tree evaluated in C++ at every RK stage, with no
Python call (a Python function there cost ~18 us per 1 ms step). The law is the same; the
tanh is the C library's instead of NumPy's vectorised one, which differ in the last bit for
some arguments, so runs differ from the Python-callback version by rounding only (~1e-16 rad
on serial_smc's joint angles over 10 s).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Annotated, Any

import exudyn as exu
import exudyn.itemInterface as eii
import numpy as np
from exudyn import symbolic as _symbolic
from exudyn.robotics import Robot, RobotBase, RobotLink, RobotTool

from afp_cell.m20ia import M20iAParameters
from afp_cell.poses import matrix_to_euler_zyx, pose_to_transform, rot_x, rot_z
from cosim.kind import Bound, OneOf, UnitKind, option
from cosim.time import to_s
from cosim.unit import Port, Unit, UnitDescription
from plant_exudyn.lockstep import SOLVERS, LockstepConfig, LockstepSolver
from plant_exudyn.outputs import StepOutputs

_AXIS_NAMES = ("x", "y", "z")
esym: Any = _symbolic  # Exudyn's stub of the symbolic module is narrower than the module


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
    roller_local: tuple[float, float, float]  # F_r's origin in link 6's Exudyn frame
    com_sensors: tuple[int, ...]
    flange_in_link6: np.ndarray  # rotation of F_es in the Exudyn frame of link 6
    friction: Any = None  # the symbolic friction function: must live as long as the system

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
        return self.flange_rotation()

    def flange_rotation(self) -> np.ndarray:
        """Rotation of F_es in the world frame."""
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
    handles = robot.CreateKinematicTree(mbs)
    node, tree = handles["nodeGeneric"], handles["objectKinematicTree"]
    fc = np.asarray(params.coulomb, float)
    friction = None
    if np.any(fc != 0.0):
        friction = coulomb_friction(mbs, tree, fc, float(params.coulomb_eps))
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
        roller_local=tuple(roller_local.tolist()),
        com_sensors=tuple(
            sensor(i, np.asarray(robot.GetLink(i).COM, float), pos) for i in range(6)
        ),
        flange_in_link6=flange_in_link6,
        friction=friction,
    )


def coulomb_friction(mbs: exu.MainSystem, tree: int, fc: np.ndarray, eps: float) -> Any:
    """Joint torques -Fc tanh(qd / eps) as the tree's symbolic force user function (set on
    the tree). Returns what must stay alive with the system: the function and its expression.

    Exudyn's own converter (CreateSymbolicUserFunction) records vector arguments of length 0,
    so q and q_t are made here with the tree's six coordinates."""
    recording = esym.GetRecording()
    esym.SetRecording(True)
    try:
        args: list[Any] = [
            mbs,
            esym.Real("t", 0.0),
            esym.Real("itemNumber", 0),
            esym.Vector("q", [0.0] * 6),
            esym.Vector("q_t", [0.0] * 6),
        ]
        q_t = args[4]
        torque = esym.Vector([float(-fc[i]) * esym.tanh(q_t[i] / eps) for i in range(6)])
    finally:
        esym.SetRecording(recording)
    recorded = {
        "functionName": "coulomb_friction",
        "argList": args,
        "argTypeList": ["MainSystem", "Real", "Index", "StdVector", "StdVector"],
        "returnValue": torque,
        "returnType": "StdVector",
    }
    function = esym.UserFunction()
    index = exu.ObjectIndex(tree)  # type: ignore[attr-defined]  # not in Exudyn's stub exports
    function.SetUserFunctionFromDict(mbs, recorded, "forceUserFunction", index, "None")
    mbs.SetObjectParameter(tree, "forceUserFunction", function)
    return function, args, torque


def _vec6(v: np.ndarray | None) -> np.ndarray:
    return np.zeros(6) if v is None else np.asarray(v, float).reshape(6)


_OUTPUT_ORDER = ("q", "qd", "ee_pose", "roller_pose", "limit_violation", "dU_true")


def _truth(nominal_scale: float, tau: np.ndarray, tau_d: np.ndarray) -> np.ndarray:
    """dU = dM qdd + dC qd + dG + d tau_f + tau_d (eq. 6.9) along the plant's own motion,
    for a nominal model k x the true one (dM = (1 - k) M, ...). Along the motion eq. 6.1
    holds, M qdd + C qd + G + tau_f = tau - tau_d, with the torques held over the step that
    led here, so dU = (1 - k) (tau - tau_d) + tau_d exactly. On the sliding surface
    (s = s_dot = 0: qd_r = qd, qdd_r = qdd) this is eq. 6.9's dU, which the neural SMCs
    estimate (eq. 6.18)."""
    return (1.0 - nominal_scale) * (tau - tau_d) + tau_d


def _on_link(origin: np.ndarray, r6: np.ndarray, local: tuple[float, float, float]) -> np.ndarray:
    """origin + R6 local for a read of link 6's origin and rotation (flat, row-major): the
    sums in the order of Exudyn's Position sensor (p + A v, each row from its first column),
    so the bytes of the roller sensor, without its call (tests/test_plant_outputs.py)."""
    o, r = origin.tolist(), r6.tolist()
    x, y, z = local
    return np.array([o[i] + (r[3 * i] * x + r[3 * i + 1] * y + r[3 * i + 2] * z) for i in range(3)])


class _FlangeAngles:
    """Z-Y-X angles of F_es from a read of link 6's rotation sensor, computed once on demand
    (ee_pose and roller_pose share them)."""

    __slots__ = ("_r6", "_flange_in_link6", "_angles")

    def __init__(self, r6: np.ndarray, flange_in_link6: np.ndarray):
        self._r6, self._flange_in_link6 = r6, flange_in_link6
        self._angles: np.ndarray | None = None

    def __call__(self) -> np.ndarray:
        if self._angles is None:
            rot = self._r6.reshape(3, 3) @ self._flange_in_link6
            self._angles = matrix_to_euler_zyx(rot)
        return self._angles


class SerialRobotUnit(Unit):
    """The M-20iA plant as a co-simulation unit (feedthrough=False: outputs belong to t + dt).

    Inputs: tau[6] control torque, tau_d[6] disturbance (eq. 6.1 integrates tau - tau_d).
    Outputs: q, qd, ee_pose (F_es) and roller_pose (F_r) as [x, y, z, alpha, beta, gamma]
    (afp_cell/poses.py), limit_violation[1] = 1 while a joint is outside its position limits or
    speed.
    Parameters: q0, qd0, mass_scale (all masses/inertias/friction), head_mass, viscous, coulomb.
    Structural options (constructor): solver, substeps, params (an M20iAParameters).
    Lifecycle as in cosim.unit: the Exudyn system is built in setup(), the solver initialised
    in start() with the inputs set by then. A non-finite input or state, or a solver failure,
    raises RuntimeError; the unit is broken afterwards.
    """

    supports_state = True

    def __init__(
        self,
        name: str,
        solver: str = "RK44",
        substeps: int = 1,
        params: M20iAParameters | None = None,
    ):
        super().__init__(name)
        # no output reads accelerations: RK44 skips their end-of-step evaluation (lockstep)
        self.config = LockstepConfig(solver=solver, end_of_step_accelerations=False)
        if substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {substeps}")
        self.substeps = substeps
        self.base_params = params or M20iAParameters()
        self.model: SerialRobotModel | None = None
        self._stepper: LockstepSolver | None = None
        self._inputs = {"tau": np.zeros(6), "tau_d": np.zeros(6)}
        self._outputs: dict[str, np.ndarray] | None = None

    def describe(self) -> UnitDescription:
        p = self.base_params
        return UnitDescription(
            inputs=(
                Port("tau", 6, "N.m", "control torque"),
                Port("tau_d", 6, "N.m", "disturbance torque (eq. 6.1: tau - tau_d)"),
            ),
            outputs=(
                Port("q", 6, "rad", "joint angles (ROS-I convention)"),
                Port("qd", 6, "rad/s", "joint speeds"),
                Port("ee_pose", 6, "", "flange F_es pose [m, rad], Z-Y-X Euler"),
                Port("roller_pose", 6, "", "roller F_r pose [m, rad], Z-Y-X Euler"),
                Port("limit_violation", 1, "", "1 if a joint is past its position/speed limit"),
                Port("dU_true", 6, "N.m", "true lumped uncertainty dU of eq. 6.9 (see _truth)"),
            ),
            parameters=(
                Port("q0", 6, "rad", "initial joint angles"),
                Port("qd0", 6, "rad/s", "initial joint speeds"),
                Port("mass_scale", 1, "", "factor on masses, inertias, friction", (1.0,)),
                Port("head_mass", 1, "kg", "AFP head mass", (p.head_mass,)),
                Port("viscous", 6, "N.m.s/rad", "viscous friction Fv", tuple(p.viscous)),
                Port("coulomb", 6, "N.m", "smoothed Coulomb friction Fc", tuple(p.coulomb)),
                Port("nominal_scale", 1, "", "dU_true relative to this x the true model", (0.8,)),
            ),
            feedthrough=False,
            kind="exudyn.serial_robot",
            info={"solver": self.config.solver, "substeps": self.substeps},
        )

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        desc = self.describe()
        values = {p.name: p.start_value() for p in desc.parameters}
        for key, v in parameters.items():
            values[desc.parameter(key).name] = np.asarray(v, float).reshape(-1)
        params = replace(
            self.base_params,
            head_mass=float(values["head_mass"][0]),
            viscous=tuple(values["viscous"]),
            coulomb=tuple(values["coulomb"]),
        ).scaled(float(values["mass_scale"][0]))
        self._sc = exu.SystemContainer()
        mbs = self._sc.AddSystem()
        self.model = build_serial_robot(mbs, params, values["q0"], values["qd0"])
        mbs.Assemble()
        self._stepper = LockstepSolver(mbs, self.config)
        self._start_s = to_s(start_ns)
        q_min, q_max = np.array(params.q_min), np.array(params.q_max)
        self._q_mid, self._q_half = 0.5 * (q_max + q_min), 0.5 * (q_max - q_min)
        self._qd_max = np.array(params.qd_max)
        self._nominal_scale = float(values["nominal_scale"][0])
        self._outputs = None

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        for key, v in values.items():
            self._inputs[key] = np.array(v, dtype=float).reshape(6)

    def start(self) -> None:
        self._apply_inputs()
        self._require().initialize(self._start_s)
        self._outputs = self._compute_outputs()

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        stepper = self._require()
        if abs(stepper.time_s - to_s(t_ns)) > 1e-12:
            raise RuntimeError(f"step from t = {to_s(t_ns)} s but the plant is at {stepper.time_s}")
        self._apply_inputs()
        stepper.advance(to_s(t_ns + dt_ns), self.substeps, to_s(dt_ns) / self.substeps)
        outputs = self._compute_outputs()
        q, qd = outputs["q"], outputs["qd"]
        if not math.isfinite(sum(q.tolist()) + sum(qd.tolist())):  # NaN or inf in either
            raise RuntimeError(f"non-finite robot state after the step: {np.concatenate([q, qd])}")
        self._outputs = outputs

    def get_outputs(self) -> dict[str, np.ndarray]:
        if self.model is None:
            raise RuntimeError("get_outputs() before setup()")
        if self._outputs is None:
            self._outputs = self._compute_outputs()
        return self._outputs

    def _compute_outputs(self) -> StepOutputs:
        """All outputs at the current state: q, qd and two sensors (link 6's origin and
        rotation) read from Exudyn now (fresh arrays); poses, limit flag and dU_true derived
        from them and from the inputs held over the step when first read
        (plant_exudyn.outputs)."""
        model = self.model
        assert model is not None
        mbs = model.mbs
        data = mbs.systemData
        q: np.ndarray = data.GetODE2Coordinates()  # type: ignore[assignment]  # fresh ndarray
        qd: np.ndarray = data.GetODE2Coordinates_t()  # type: ignore[assignment]  # (stub: list)
        r6 = np.asarray(mbs.GetSensorValues(model.flange_sensor_rot))
        flange = np.asarray(mbs.GetSensorValues(model.flange_sensor_pos), dtype=float)
        angles = _FlangeAngles(r6, model.flange_in_link6)
        tau, tau_d = self._inputs["tau"], self._inputs["tau_d"]  # replaced, never changed in place
        k = self._nominal_scale
        derived = {
            "ee_pose": lambda: np.concatenate([flange, angles()]),
            "roller_pose": lambda: np.concatenate(
                [_on_link(flange, r6, model.roller_local), angles()]
            ),
            "limit_violation": lambda: self._limit_violation(q, qd),
            "dU_true": lambda: _truth(k, tau, tau_d),
        }
        return StepOutputs({"q": q, "qd": qd}, derived, _OUTPUT_ORDER)

    def _limit_violation(self, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """[1.0] while a joint is outside its position limits or past its speed, else [0.0]
        (limits fixed at setup)."""
        over = bool((np.abs(q - self._q_mid) > self._q_half).any())
        over = over or bool((np.abs(qd) > self._qd_max).any())
        return np.array([1.0 if over else 0.0])

    def end(self) -> None:
        if self._stepper is not None:
            self._stepper.finalize()

    def save_state(self) -> Any:
        return self._require().save_state(), {k: v.copy() for k, v in self._inputs.items()}

    def restore_state(self, state: Any) -> None:
        solver_state, inputs = state
        self._require().restore_state(solver_state)
        self._inputs = {k: v.copy() for k, v in inputs.items()}
        self._apply_inputs()
        self._outputs = self._compute_outputs()

    def _apply_inputs(self) -> None:
        if self.model is not None:
            force = (self._inputs["tau"] - self._inputs["tau_d"]).tolist()
            if not math.isfinite(sum(force)):  # NaN or inf in either input
                bad = [k for k in ("tau", "tau_d") if not np.all(np.isfinite(self._inputs[k]))]
                raise RuntimeError(f"input {bad[0]} is not finite: {self._inputs[bad[0]]}")
            self.model.mbs.SetObjectParameter(self.model.tree, "jointForceVector", force)

    def _require(self) -> LockstepSolver:
        if self._stepper is None:
            raise RuntimeError(f"unit {self.name!r} used before setup()")
        return self._stepper


@dataclass(frozen=True)
class SerialRobotOptions:
    """Structural options of kind serial_robot (the physical ones are parameters)."""

    solver: Annotated[str, OneOf(SOLVERS)] = option("RK44", "Exudyn integrator")
    # at most 10 000: more would make one unit step run for minutes (a hang, not a setting)
    substeps: Annotated[int, Bound(ge=1, le=10_000)] = option(1, "integrator steps per unit step")


KIND = UnitKind(
    "Fanuc M-20iA + AFP head (Exudyn)",
    SerialRobotOptions,
    lambda req: SerialRobotUnit(req.name, req.options.solver, req.options.substeps),
)
