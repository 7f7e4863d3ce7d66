"""Exudyn model of the 6-RSS parallel robot with rotary stage and Y mandrel, as a plant unit.

Two families of layouts carry the same physics (see bench/bench_parallel_plant.py for costs):
- "rigid" (default): cranks as one-link kinematic trees, platform and stage table as
  Euler-parameter rigid bodies, a revolute joint for the stage (`rss_rigid_model`);
- "split", "two", "single": kinematic trees in minimal coordinates, the platform as a chain
  Px Py Pz Rz Ry Rx whose coordinates are the pose (`rss_tree_model`).
The six massless rods are distance constraints in both; 7 DOF. Every layout is read and driven
in the 13 minimal coordinates [theta[6], pose[6], stage] (pose of eq. 3.3, Z-Y-X angles).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Any, Literal

import exudyn as exu
import numpy as np

from afp_cell import builtin_pid as pid_gains
from afp_cell.mandrel import YMandrel, check_fit
from afp_cell.rss_geometry import RSSGeometry
from afp_cell.rss_kinematics import check_crank_range, inverse_jacobian
from afp_cell.rss_statics import static_crank_torques
from cosim.kind import Bound, OneOf, UnitKind, UnitRequest, option
from cosim.time import to_s
from cosim.unit import Port, Unit, UnitDescription
from plant_exudyn.lockstep import EXPLICIT_SOLVERS, SOLVERS, LockstepConfig, LockstepSolver
from plant_exudyn.outputs import StepOutputs
from plant_exudyn.rss_rigid_model import RigidBodyModel, build_rigid_model
from plant_exudyn.rss_tree_model import (
    CRANKS,
    N_COORDS,
    POSE,
    STAGE,
    TREE_LAYOUTS,
    TreeModel,
    build_tree_model,
    initial_coordinates,
)

__all__ = [
    "CRANKS",
    "LAYOUTS",
    "N_COORDS",
    "POSE",
    "STAGE",
    "JointPid",
    "ParallelRobotModel",
    "ParallelRobotUnit",
    "build_model",
    "initial_coordinates",
]

ParallelRobotModel = TreeModel | RigidBodyModel

LAYOUTS = ("rigid", *TREE_LAYOUTS)
"""Model layouts: "rigid" (rigid bodies, the default: ~2x cheaper per step than "split"), and
the tree layouts "split" (one tree per crank + one for the platform and stage), "two", "single"."""

DEFAULT_LAYOUT = "rigid"
DEFAULT_NEWTON_TOLERANCE = 1e-8
"""Relative Newton tolerance: 2.0 instead of 2.75 iterations per step against 1e-10, with the
same pose error against a fine reference and rods within 1e-12 m (bench_parallel_plant.py)."""
DEFAULT_REUSE_JACOBIAN = True
"""Keep Newton's matrix across 1 ms steps (LockstepConfig.reuse_jacobian) with the implicit
solvers: ~3.0 Newton iterations per step instead of ~2.1, but ~0.14 matrices instead of 1, so
the solver costs ~60 instead of ~69 us per step; poses agree to ~3e-11 (bench_parallel_plant.py).
"""


def build_model(
    geom: RSSGeometry | None = None,
    mandrel: YMandrel | None = None,
    pose0: np.ndarray | None = None,
    stage0: float = 0.0,
    layout: str = DEFAULT_LAYOUT,
) -> ParallelRobotModel:
    """Create and assemble the Exudyn system at pose0 (default home) at rest; ReachError if
    pose0 is out of the workspace, MandrelFitError if the mandrel does not fit."""
    geom = geom or RSSGeometry()
    mandrel = mandrel or YMandrel()
    if layout not in LAYOUTS:
        raise ValueError(f"unknown layout {layout!r}; known: {', '.join(LAYOUTS)}")
    check_fit(mandrel)
    pose0 = geom.home_pose() if pose0 is None else np.asarray(pose0, dtype=float)
    q0, _ = initial_coordinates(geom, pose0, stage0)
    check_crank_range(q0[CRANKS])
    if layout == "rigid":
        return build_rigid_model(geom, mandrel, pose0, stage0)
    return build_tree_model(geom, mandrel, pose0, stage0, layout)


_ORDER = ("theta", "theta_dot", "pose", "pose_dot", "stage", "mandrel_pose", "dU_true")


def task_uncertainty(
    geom: RSSGeometry, q: np.ndarray, torques: np.ndarray, nominal_scale: float
) -> np.ndarray:
    """The task-space lumped uncertainty (1 - k) (M' X_dd + C' X_d + G' + tau_f') of eq. 6.3
    for a nominal model k x the true one, along the plant's own motion (no external
    disturbance on this robot). By eq. 6.3 the bracket is the generalized force the cranks
    put on the pose coordinates, F = J_inv(X)^T tau (virtual work, J_inv = dtheta/dX),
    with the crank torques held over the step that led to the state q (13 minimal coords)."""
    j_inv = inverse_jacobian(geom, q[POSE], q[CRANKS])
    return (1.0 - nominal_scale) * (j_inv.T @ torques)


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


@dataclass
class AxisPid:
    """JointPid's law (eq. 5.48) for one axis (the stage) in float arithmetic: the same IEEE
    operations in the same order as JointPid on one-element arrays, so the same torques to
    the bit, at a fraction of the cost of NumPy calls on one-element arrays."""

    kp: float
    ki: float
    kd: float
    integral: float = 0.0
    previous: float | None = None

    def torque(self, error: float, dt: float, commit: bool = True) -> float:
        integral = self.integral + error * dt
        rate = 0.0 if self.previous is None else (error - self.previous) / dt
        if commit:
            self.integral, self.previous = integral, error
        return self.kp * error + self.ki * integral + self.kd * rate

    def state(self) -> tuple[float, float | None]:
        return self.integral, self.previous

    def set_state(self, state: tuple[float, float | None]) -> None:
        self.integral, self.previous = state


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
    Options: `layout` (LAYOUTS; "rigid" by default, the cheapest), `solver` ("Newmark" =
    lockstep's NewmarkIndex3, or any LockstepConfig solver), `substeps`, `newton_tolerance`,
    `reuse_jacobian` (implicit solvers: keep Newton's matrix across steps; on by default).
    The state is read from Exudyn once per step (`_compute_outputs`); get_outputs returns it.
    """

    supports_state = True

    def __init__(
        self,
        name: str,
        input_mode: str = "position",
        substeps: int = 1,
        solver: str = "Newmark",
        geometry: RSSGeometry | Mapping[str, Any] | None = None,
        mandrel: YMandrel | Mapping[str, Any] | None = None,
        layout: str = DEFAULT_LAYOUT,
        newton_tolerance: float = DEFAULT_NEWTON_TOLERANCE,
        reuse_jacobian: bool = DEFAULT_REUSE_JACOBIAN,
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
        solver_name = "NewmarkIndex3" if solver == "Newmark" else solver
        self.lockstep = LockstepConfig(
            solver=solver_name,
            newton_relative_tolerance=newton_tolerance,
            reuse_jacobian=reuse_jacobian and solver_name not in EXPLICIT_SOLVERS,
        )
        # scenarios give geometry and mandrel as mappings of their dataclass fields (SI, rad)
        if isinstance(geometry, Mapping):
            geometry = RSSGeometry(**geometry)
        if isinstance(mandrel, Mapping):
            mandrel = YMandrel(**mandrel)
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
                Port("dU_true", 6, "", "true task-space lumped uncertainty [N, N m], eq. 6.3"),
            ),
            parameters=(
                Port("pose0", 6, "", "initial platform pose [m, rad]", home),
                Port("stage0", 1, "rad", "initial stage angle"),
                Port("kp", 6, "N.m/rad", "joint PID proportional gains", pid_gains.KP),
                Port("ki", 6, "N.m/(rad.s)", "joint PID integral gains", pid_gains.KI),
                Port("kd", 6, "N.m.s/rad", "joint PID derivative gains", pid_gains.KD),
                Port("stage_gains", 3, "", "stage PID kp, ki, kd", pid_gains.STAGE_GAINS),
                Port("nominal_scale", 1, "", "dU_true relative to this x the true model", (0.8,)),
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
        self._nominal_scale = float(par["nominal_scale"][0])
        self._forces = np.zeros(N_COORDS)
        self.model = build_model(self.geometry, self.mandrel, self.pose0, stage0, self.layout)
        preload = np.zeros(6)
        if self.input_mode == "position":
            preload = static_crank_torques(self.geometry, self.mandrel, self.pose0, stage0)
        ki = par["ki"]
        integral = np.divide(preload, ki, out=np.zeros(6), where=ki != 0.0)
        self.pid = JointPid(par["kp"], ki, par["kd"], integral)
        sg = par["stage_gains"]
        self.stage_pid = AxisPid(*sg.tolist()[:3])
        self._outputs = self._compute_outputs()
        # inputs not set before start() keep their declared start values (cosim.unit); the
        # master sets connected ones to their values at the start time before start()
        self.command = desc.input(self._command_name).start_value()
        self.stage_command = np.array([stage0])
        self.time_s = to_s(start_ns)
        self.stepper = LockstepSolver(self.model.mbs, self.lockstep)
        # Eigen's dense LU factorises the ~33 x 33 Newton matrix ~3x faster than EXUdense
        # (~5 of ~20 us per fresh Jacobian; bench/bench_parallel_plant.py)
        self.stepper.settings.linearSolver.solverType = exu.LinearSolverType.EigenDense
        self._forces = np.zeros(N_COORDS)

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        for name, value in values.items():
            if name == self._command_name:
                v = np.array(value, dtype=float)  # a copy: the caller may reuse its array
                if name == "theta_d":
                    check_crank_range(v)
                self.command = v
            elif name == "stage_d":
                self.stage_command = np.array(value, dtype=float)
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
        self._outputs = self._compute_outputs()

    def _apply_forces(self, dt: float | None) -> None:
        """Joint torques for the coming step from the state read after the last step;
        dt None = preview at start (PID state kept)."""
        q, f = self._q, self._forces
        step = 1e-3 if dt is None else dt
        commit = dt is not None
        if self.input_mode == "position":
            f[CRANKS] = self.pid.torque(self.command - q[CRANKS], step, commit)
        else:
            f[CRANKS] = self.command
        error = self.stage_command.item() - q.item(STAGE)
        f[STAGE] = self.stage_pid.torque(error, step, commit)
        assert self.model is not None, "set up before stepping"
        self.model.set_joint_forces(f)

    def _compute_outputs(self) -> StepOutputs:
        """All outputs at the current state, read from Exudyn once per step; ReachError if a
        crank left its range. Only theta is copied out now: every other port is a fresh copy
        made when first read, and dU_true (the task Jacobian, ~35 us) is computed only then,
        from this step's state and torques (plant_exudyn.outputs)."""
        assert self.model is not None, "set up before reading"
        q, qd, mandrel = self.model.read()  # fresh arrays, never changed afterwards
        check_crank_range(q[CRANKS])
        self._q = q
        torques = self._forces[CRANKS].copy()  # _forces is rewritten in place by the next step
        k, geom = self._nominal_scale, self.geometry
        derived = {  # copies: a consumer may keep or change its arrays
            "theta_dot": lambda: qd[CRANKS].copy(),
            "pose": lambda: q[POSE].copy(),
            "pose_dot": lambda: qd[POSE].copy(),
            "stage": lambda: q[STAGE : STAGE + 1].copy(),
            "dU_true": lambda: task_uncertainty(geom, q, torques, k),
        }
        return StepOutputs({"theta": q[CRANKS].copy(), "mandrel_pose": mandrel}, derived, _ORDER)

    def get_outputs(self) -> dict[str, np.ndarray]:
        return self._outputs

    def save_state(self):
        return (
            self.stepper.save_state(),
            self.pid.state(),
            self.stage_pid.state(),
            self.command.copy(),
            self.stage_command.copy(),
            self.time_s,
            self._q[STAGE],
        )

    def restore_state(self, state) -> None:
        solver, pid, stage_pid, command, stage_command, time_s, stage = state
        self.stepper.restore_state(solver)
        self.pid.set_state(pid)
        self.stage_pid.set_state(stage_pid)
        self.command, self.stage_command = command.copy(), stage_command.copy()
        self.time_s = time_s
        assert self.model is not None, "set up before restoring"
        self.model.stage_reference = stage  # the unwrap reference of the rigid layout
        self._outputs = self._compute_outputs()

    def end(self) -> None:
        stepper = getattr(self, "stepper", None)
        if stepper is not None:
            stepper.finalize()


@dataclass(frozen=True)
class ParallelRobotOptions:
    """Structural options of kind parallel_robot (PID gains and the start pose are parameters)."""

    input_mode: Literal["position", "torque"] = option(
        "position", "position: theta_d through the built-in PID (eq. 5.48); torque: tau"
    )
    # at most 10 000: more would make one unit step run for minutes (a hang, not a setting)
    substeps: Annotated[int, Bound(ge=1, le=10_000)] = option(1, "integrator steps per unit step")
    solver: Annotated[str, OneOf(("Newmark", *SOLVERS))] = option("Newmark", "Exudyn integrator")
    layout: Annotated[str, OneOf(LAYOUTS)] = option(DEFAULT_LAYOUT, "Exudyn model layout")
    newton_tolerance: Annotated[float, Bound(gt=0.0)] = option(
        DEFAULT_NEWTON_TOLERANCE, "relative Newton tolerance (implicit solvers)"
    )
    reuse_jacobian: bool = option(DEFAULT_REUSE_JACOBIAN, "keep Newton's matrix across steps")
    geometry: RSSGeometry | None = option(None, "6-RSS geometry and inertia (afp_cell)")
    mandrel: YMandrel | None = option(None, "Y mandrel dimensions (afp_cell)")


def _build_unit(req: UnitRequest) -> ParallelRobotUnit:
    o = req.options
    return ParallelRobotUnit(
        req.name,
        o.input_mode,
        o.substeps,
        o.solver,
        o.geometry,
        o.mandrel,
        o.layout,
        o.newton_tolerance,
        o.reuse_jacobian,
    )


KIND = UnitKind(
    "6-RSS parallel robot + rotary stage + Y mandrel (Exudyn)", ParallelRobotOptions, _build_unit
)
