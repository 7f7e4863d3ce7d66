"""Advance an Exudyn system in lockstep with a co-simulation master.

A master owns time; an Exudyn plant must follow it step by step: set inputs, integrate exactly
from t to t + dt, read outputs, repeat. `LockstepSolver` owns one assembled `MainSystem`, its
`SimulationSettings` and one solver object, and provides that loop plus rollback.

Usage (one plant)::

    mbs.Assemble()
    stepper = LockstepSolver(mbs, LockstepConfig(solver="RK44"))
    ...set the first inputs (loads, joint torques)...
    stepper.initialize(t0_s)          # implicit solvers compute initial accelerations here
    for each macro step:
        ...set inputs...
        stepper.advance(t_end_s, substeps, step_s)
        ...read mbs.systemData.GetODE2Coordinates()...
    snapshot = stepper.save_state(); stepper.restore_state(snapshot)

Facts this class encodes (Exudyn 1.13):
- `SolveSteps` integrates from `solver.it.startTime` to `solver.it.endTime` in steps of
  `solver.it.maxStepSize` (the last one clipped to endTime); BOTH times must be set before every
  call, otherwise the time restarts at one step per call.
- Implicit solvers compute initial accelerations from the loads present at `InitializeSolver`,
  so the first inputs must be set before `initialize()` or the plant gets a spurious kick.
- `SolveSteps` continues from `solver.it.currentTime`, so a restore must reset it as well.
- `GetSystemState` / `SetSystemState` cover coordinates and velocities only; accelerations
  (the implicit solvers' state) and time are saved and restored separately here. Continuation
  after a restore is bit exact for explicit RK44 and NewmarkIndex3; for generalized-alpha with
  spectral radius < 1 the solver's extra algorithmic state is not saved.
- File output and solver console output are switched off, and so is the solver's own sensor
  evaluation (sensors are polled with GetSensorValues; nothing may store or write them).
- Explicit solvers compute the accelerations at the end of every step only for output; with
  `LockstepConfig.end_of_step_accelerations = False` that extra evaluation of the equations
  of motion (one of five per RK44 step) is skipped, for a plant that never reads them. The
  state, and so every result, stays bit for bit the same.
- `SolveSteps` sets `conv.jacobianUpdateRequested` at the start of every call, so each macro step
  pays a fresh Newton matrix and its factorisation, although modified Newton keeps one within a
  call. It calls `FinishStep` right after that request and before the first step; with
  `LockstepConfig.reuse_jacobian` a user FinishStep withdraws the request, so the factorised
  matrix carries over from the last macro step (see `LockstepConfig`).

The class raises `LockstepError` when the solver reports failure or when it is used out of
order; plants wrap it with their own context.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import exudyn as exu
import numpy as np

from cosim.errors import CosimError

EXPLICIT_SOLVERS = {
    "RK44": exu.DynamicSolverType.RK44,
    "RK67": exu.DynamicSolverType.RK67,
    "ExplicitEuler": exu.DynamicSolverType.ExplicitEuler,
    "ExplicitMidpoint": exu.DynamicSolverType.ExplicitMidpoint,
}
IMPLICIT_SOLVERS = {
    "TrapezoidalIndex2": exu.DynamicSolverType.TrapezoidalIndex2,
    "GeneralizedAlpha": exu.DynamicSolverType.GeneralizedAlpha,
    "NewmarkIndex3": exu.DynamicSolverType.GeneralizedAlpha,
}
SOLVERS = (*EXPLICIT_SOLVERS, *IMPLICIT_SOLVERS)
"""NewmarkIndex3: trapezoidal Newmark (beta 1/4, gamma 1/2) with position-level (index-3)
constraints. Constraints hold to the Newton tolerance at every step (no drift), and the state
is coordinates, velocities and accelerations only, so rollback is bit exact (generalized-alpha
with rho < 1 keeps unsaved algorithmic accelerations; index-2 lets positions drift)."""


class LockstepError(CosimError, RuntimeError):
    """The Exudyn solver failed, or the stepper was used out of order."""


@dataclass(frozen=True)
class LockstepConfig:
    """Structural solver options (fixed for the life of the stepper).

    With `reuse_jacobian` (implicit solvers), Newton's factorised matrix is kept from one macro
    step to the next (modified Newton across steps) instead of being rebuilt at every
    `advance`. Convergence is judged by the same residual test as before, so each step still
    meets the Newton tolerance; only the iterations to get there change. A step that needed
    more than `jacobian_refresh_iterations` Newton iterations gets a fresh matrix at the next
    advance (when every step struggles, as with the stage spinning at tens of rad/s, this is
    the fresh-matrix behaviour); within a step Exudyn's modified Newton refreshes it as before
    (residual ratio > 0.5 from the third iteration, or more than
    `newton.maxModifiedNewtonIterations`). A fresh matrix is also computed at the first advance
    after `initialize`, `save_state` and `restore_state`, so the continuation after a restore
    repeats the continuation after the save bit for bit.
    Exudyn's own FinishStep (solution and sensor files, renderer updates, console output) is
    replaced, so the system must record nothing through Exudyn (checked by LockstepSolver).
    """

    solver: str = "RK44"  # a key of EXPLICIT_SOLVERS or IMPLICIT_SOLVERS
    spectral_radius: float = 1.0  # generalized-alpha only; 1.0 = no numerical damping
    newton_relative_tolerance: float = 1e-10  # implicit solvers only
    verbose: int = 0
    reuse_jacobian: bool = False  # implicit solvers only: keep the Newton matrix across calls
    jacobian_refresh_iterations: int = 3  # reuse_jacobian: more iterations -> fresh next step
    end_of_step_accelerations: bool = True  # explicit solvers: False skips their evaluation

    def __post_init__(self) -> None:
        if self.solver not in EXPLICIT_SOLVERS and self.solver not in IMPLICIT_SOLVERS:
            known = ", ".join([*EXPLICIT_SOLVERS, *IMPLICIT_SOLVERS])
            raise ValueError(f"unknown Exudyn solver {self.solver!r}; known: {known}")
        if self.reuse_jacobian and self.explicit:
            raise ValueError(f"reuse_jacobian needs an implicit solver, not {self.solver!r}")
        if self.jacobian_refresh_iterations < 1:
            raise ValueError(
                f"jacobian_refresh_iterations must be >= 1, not {self.jacobian_refresh_iterations}"
            )

    @property
    def explicit(self) -> bool:
        return self.solver in EXPLICIT_SOLVERS


class LockstepSolver:
    """Owns an assembled MainSystem's solver and advances it to master-given end times.

    Lifecycle: construct (after `mbs.Assemble()`) -> set first inputs -> `initialize(t0)` ->
    repeated `advance(t_end, substeps)` -> optional `save_state`/`restore_state` at any time
    after `initialize`. The MainSystem stays owned by the caller (it sets inputs and reads
    outputs directly); this class owns only the solver and the settings.
    """

    def __init__(self, mbs: exu.MainSystem, config: LockstepConfig | None = None):
        self.mbs = mbs
        self.config = config or LockstepConfig()
        self.settings = _make_settings(self.config)
        if self.config.explicit:
            self.solver: Any = exu.MainSolverExplicit()
        else:
            self.solver = exu.MainSolverImplicitSecondOrder()
        self._initialized = False
        self._time_s = 0.0
        self._it: Any = self.solver.it  # the solver's iteration settings (one object for life)
        self._steps_set: tuple[float, int] | None = None  # (maxStepSize, numberOfSteps) set
        self._jacobian = _JacobianPolicy(self.config.jacobian_refresh_iterations)
        if self.config.reuse_jacobian:
            _check_nothing_recorded(mbs)
            self.solver.SetUserFunctionFinishStep(mbs, self._jacobian.finish_step)

    @property
    def time_s(self) -> float:
        """The time the system state belongs to (end of the last advance)."""
        return self._time_s

    def initialize(self, t0_s: float = 0.0) -> None:
        """Initialise the solver at t0 with the inputs currently set (see module docstring)."""
        self.settings.timeIntegration.startTime = t0_s
        self.settings.timeIntegration.endTime = t0_s + 1.0
        self.settings.timeIntegration.numberOfSteps = 1
        self.mbs.systemData.SetTime(t0_s, exu.ConfigurationType.Initial)
        if not self.solver.InitializeSolver(self.mbs, self.settings):
            raise LockstepError("Exudyn InitializeSolver failed (inconsistent system?)")
        self._initialized = True
        self._time_s = t0_s
        self._steps_set = None
        self._jacobian.fresh = True  # not the initial-acceleration matrix InitializeSolver left

    def advance(self, t_end_s: float, substeps: int = 1, step_s: float | None = None) -> None:
        """Integrate from the current time to t_end_s with `substeps` constant steps.

        `step_s` is the exact substep size (default (t_end_s - t) / substeps). Pass it when the
        master's step is known exactly (to_s(dt_ns) / substeps): then every step has exactly
        that size, as in one long solve with the same step, so lockstep stepping and a long
        solve agree bit for bit (explicit solvers; implicit ones restart Newton with a fresh
        Jacobian at every call, or keep it with `reuse_jacobian`, and agree to the Newton
        tolerance). Exudyn's internal clock accumulates t += h; the stepper re-synchronises it
        to the master's t_end_s at every call.
        """
        if not self._initialized:
            raise LockstepError("advance() called before initialize()")
        if substeps < 1:
            raise LockstepError(f"substeps must be >= 1, got {substeps}")
        if not t_end_s > self._time_s:
            raise LockstepError(f"end time {t_end_s!r} is not after the current {self._time_s!r}")
        h = (t_end_s - self._time_s) / substeps if step_s is None else step_s
        end = self._time_s
        for _ in range(substeps):  # the same float sums Exudyn's step loop makes
            end += h
        it = self._it
        it.startTime = self._time_s
        it.currentTime = self._time_s  # SolveSteps continues from currentTime
        # Exudyn clips a step that would pass endTime to the remainder, which is h plus the
        # rounding of the sums above; a margin far below its end tolerance (~1e-10 s) keeps
        # every step exactly h and adds no extra step. (copysign(ulp) is np.spacing, cheaper.)
        it.endTime = end + 4.0 * math.copysign(math.ulp(end), end) + 1e-14
        if (h, substeps) != self._steps_set:  # Exudyn leaves both as set (each set ~0.5 us)
            it.maxStepSize = h  # SolveSteps takes its step size from maxStepSize
            it.numberOfSteps = substeps
            self._steps_set = (h, substeps)
        try:
            ok = self.solver.SolveSteps(self.mbs, self.settings)
        except Exception as exc:  # Exudyn raises for some failures, returns False for others
            self._jacobian.fresh = True
            raise LockstepError(f"Exudyn solver {self.config.solver} raised: {exc}") from exc
        if not ok:
            self._jacobian.fresh = True
            raise LockstepError(
                f"Exudyn solver {self.config.solver} failed between t = {self._time_s:.9g} s "
                f"and {t_end_s:.9g} s (no convergence or invalid state)"
            )
        self._time_s = t_end_s

    def save_state(self) -> tuple[Any, ...]:
        """An opaque snapshot: coordinates, velocities, accelerations and both clocks."""
        sd = self.mbs.systemData
        state = [np.array(v, dtype=float, copy=True) for v in sd.GetSystemState()]
        acc = np.array(sd.GetODE2Coordinates_tt(), dtype=float, copy=True)
        self._jacobian.fresh = True  # the Newton matrix is not saved: both continuations rebuild it
        return state, acc, sd.GetTime(), self._time_s

    def restore_state(self, snapshot: tuple[Any, ...]) -> None:
        """Return to a snapshot from save_state() (state vectors, accelerations and time)."""
        state, acc, exudyn_time, time_s = snapshot
        sd = self.mbs.systemData
        sd.SetSystemState(state)
        sd.SetODE2Coordinates_tt(acc)
        sd.SetTime(exudyn_time)
        self.solver.it.currentTime = exudyn_time
        self._time_s = time_s
        self._steps_set = None
        self._jacobian.fresh = True

    def finalize(self) -> None:
        """Release solver resources (safe to call more than once; never raises)."""
        if self._initialized:
            try:
                self.solver.FinalizeSolver(self.mbs, self.settings)
            except Exception:  # noqa: BLE001 - end-of-life cleanup must not raise
                pass
            self._initialized = False
        if self.config.reuse_jacobian:
            self.solver.SetUserFunctionFinishStep(self.mbs, None)


class _JacobianPolicy:
    """The user FinishStep of `reuse_jacobian`. Exudyn calls it at the start of SolveSteps
    (step index 0), just after SolveSteps requested a new Newton matrix: the request is withdrawn
    unless a fresh matrix is due. It is called again after every accepted step: a fresh matrix
    is due next time if that step needed more than `max_iterations` Newton iterations.
    It holds no reference to the solver, so solver and callback form no cycle."""

    def __init__(self, max_iterations: int) -> None:
        self.max_iterations = max_iterations
        self.fresh = True

    def finish_step(self, solver: Any, mbs: exu.MainSystem, settings: Any) -> bool:
        it = solver.it
        if it.currentStepIndex == 0:
            if not self.fresh:
                solver.conv.jacobianUpdateRequested = False
        else:
            self.fresh = it.newtonSteps > self.max_iterations
        return True


def _check_nothing_recorded(mbs: exu.MainSystem) -> None:
    """LockstepError if a sensor would record through Exudyn's FinishStep (replaced by reuse)."""
    for k in range(mbs.systemData.NumberOfSensors()):
        sensor = mbs.GetSensor(k)
        if sensor.get("writeToFile") or sensor.get("storeInternal"):
            raise LockstepError(
                f"reuse_jacobian replaces Exudyn's FinishStep, which records sensor {k} "
                f"({sensor.get('name')!r}): set writeToFile and storeInternal False"
            )


def _make_settings(config: LockstepConfig) -> exu.SimulationSettings:
    s = exu.SimulationSettings()
    s.solution.file.write = False
    s.timeIntegration.verboseMode = config.verbose
    s.show.computationTime = False
    s.show.statistics = False
    s.timeIntegration.automaticStepSize = False
    ti = s.timeIntegration
    s.solution.sensors.active = False  # sensors are polled, never stored (see module doc)
    if config.explicit:
        ti.solverType = EXPLICIT_SOLVERS[config.solver]
        ti.explicit.computeEndOfStepAccelerations = config.end_of_step_accelerations
    else:
        ti.solverType = IMPLICIT_SOLVERS[config.solver]
        ga = ti.generalizedAlpha
        index2 = config.solver == "TrapezoidalIndex2"
        ga.useNewmark = index2 or config.solver == "NewmarkIndex3"
        ga.useIndex2Constraints = index2
        ga.spectralRadius = config.spectral_radius
        if config.solver == "NewmarkIndex3":
            ga.newmarkBeta, ga.newmarkGamma = 0.25, 0.5
        ga.computeInitialAccelerations = True
        ti.newton.relativeTolerance = config.newton_relative_tolerance
    return s
