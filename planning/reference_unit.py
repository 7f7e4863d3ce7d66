"""Unit kind `layup_reference`: the planned references of one robot of the cooperative layup.

The trajectories are computed when the scenario is built (`planning.cooperative.references`:
the IPOPT joint plan, inverse kinematics, the follower; deterministic, so every partition of a
split run computes the same numbers) and played on the unit's period:

    robot: serial    y = q_d, y_dot, y_ddot (rad), roller_d (desired roller pose, world)
    robot: parallel  y = X_d (platform pose in F_bp), y_dot, y_ddot
    robot: target    E_at, the flange pose with the roller at A (world): the trigger's target

The `start` input takes the trigger event's `raised`: before it the serial unit plays the
lead-in (home, branch 1, the pivot at A) and the parallel unit holds the home pose; from the
instant it is raised both play the branch-2 motion (`plan`: the leader-follower plan of Test 1
or the baseline of Test 2), time 0 at that instant. If the trigger comes while the lead-in is
still settling on A, its remainder is added (q = lead_in(t) + branch2(t - t_s) - q_A), so the
reference stays continuous.
A `table` unit could play the same samples (`cosim plan layup` writes them as CSV), but it
would give y_ddot = 0 and could not switch at the event.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Annotated, Literal

import numpy as np

from cosim.kind import Bound, Length, UnitKind, UnitRequest, option
from cosim.unit import Port, Unit, UnitDescription
from planning.cooperative import CELL_BASE, HOME_DEG, RobotReferences, Sampled, references


@dataclass(frozen=True)
class LayupReferenceOptions:
    robot: Literal["serial", "parallel", "target"] = option(
        "serial", "which robot's reference, or `target`: only E_at (for the trigger)"
    )
    plan: Literal["leader_follower", "baseline"] = option(
        "leader_follower", "branch 2: Test 1 (leader-follower, eqs. 4.21-4.24) or Test 2 ([14])"
    )
    parallel_base: Annotated[list[float], Length(6)] = option(
        factory=lambda: list(CELL_BASE), doc="parallel robot base in the world (m, rad, Z-Y-X)"
    )
    home: Annotated[list[float], Length(6)] = option(
        factory=lambda: np.radians(HOME_DEG).tolist(),
        doc="serial joints at the start (rad): the serial robot's q0",
    )
    approach_lambda: Annotated[float, Bound(gt=0.0, lt=1.0)] = option(
        0.3, "lambda of the joint plan from home to the trunk's path start (eq. 4.2)"
    )
    branch1_time: Annotated[float, Bound(gt=0.0)] = option(4.0, "s along branch 1")
    pivot_time: Annotated[float, Bound(gt=0.0)] = option(1.5, "s of the pivot at A")
    end_turn: Annotated[float, Bound(ge=0.0, le=30.0)] = option(
        8.0, "deg: the mandrel's turn about B (Test 1), its offset turn (Test 2)"
    )


def _part(refs: RobotReferences, robot: str) -> tuple[Sampled, Sampled]:
    return (refs.parallel, refs.parallel) if robot == "parallel" else (refs.serial, refs.roller)


class LayupReference(Unit):
    """Plays the sampled references (module docstring). Feedthrough; no parameters."""

    def __init__(
        self, name: str, robot: str, plan: str, base, home=None, timing=(0.3, 4.0, 1.5), turn=8.0
    ):
        super().__init__(name)
        self.robot, self.plan = robot, plan
        home = tuple(float(v) for v in (home if home is not None else np.radians(HOME_DEG)))
        base = tuple(float(v) for v in base)
        pre, main = references(plan, base, home, tuple(timing), float(np.radians(turn)))
        self.pre, self.main = _part(pre, robot), _part(main, robot)
        self.e_at = main.flange_at_a
        self.t_f = main.t_f
        self.started_ns: int | None = None
        self._start = np.zeros(1)
        self._out: dict[str, np.ndarray] = {}

    def describe(self) -> UnitDescription:
        if self.robot == "target":  # a constant: read by the trigger, which starts the others
            e_at = Port("E_at", 6, "", "flange pose with the roller at A (world): E_at")
            return UnitDescription((), (e_at,), (), True, "layup_reference", {"plan": self.plan})
        inputs = (Port("start", 1, "", "the branch-2 motion starts when this becomes > 0.5"),)
        unit = "rad" if self.robot == "serial" else ""
        outs = [
            Port("y", 6, unit, "reference"),
            Port("y_dot", 6, unit + "/s" if unit else "", "its time derivative"),
            Port("y_ddot", 6, unit + "/s2" if unit else "", "its second derivative"),
        ]
        if self.robot == "serial":
            outs.append(Port("roller_d", 6, "", "desired roller pose F_r in the world"))
        info = {"plan": self.plan, "robot": self.robot, "branch2_s": self.t_f}
        return UnitDescription(inputs, tuple(outs), (), True, "layup_reference", info)

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        self.started_ns = None
        self._start = np.zeros(1)
        self._out = self._compute(start_ns)

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        if "start" in values:
            self._start = np.asarray(values["start"], float)

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        if self.started_ns is None and self._start[0] > 0.5:
            self.started_ns = t_ns
        self._out = self._compute(t_ns)

    def get_outputs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._out.items()}

    def _compute(self, t_ns: int) -> dict[str, np.ndarray]:
        if self.robot == "target":
            return {"E_at": self.e_at.copy()}
        y, roller = pre = self._sample(self.pre, 0, t_ns)
        if self.started_ns is not None:  # + the lead-in's remainder (0 once it rests at A)
            y, roller = self._sample(self.main, self.started_ns, t_ns)
            y = tuple(a + b - c for a, b, c in zip(y, pre[0], _first(self.pre[0]), strict=True))
            roller = tuple(
                a + b - c for a, b, c in zip(roller, pre[1], _first(self.pre[1]), strict=True)
            )
        out = {"y": y[0], "y_dot": y[1], "y_ddot": y[2]}
        if self.robot == "serial":
            out["roller_d"] = roller[0]
        return out

    @staticmethod
    def _sample(part: tuple[Sampled, Sampled], t0_ns: int, t_ns: int):
        t = (t_ns - t0_ns) / 1e9  # integers: the same instant in every process
        return part[0].at(t), part[1].at(t)


def _first(s: Sampled) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The lead-in's end values: what the branch-2 motion starts from (rest at A)."""
    return s.y[-1], np.zeros_like(s.y[-1]), np.zeros_like(s.y[-1])


def _build(req: UnitRequest) -> Unit:
    o = req.options
    timing = (o.approach_lambda, o.branch1_time, o.pivot_time)
    return LayupReference(req.name, o.robot, o.plan, o.parallel_base, o.home, timing, o.end_turn)


KIND = UnitKind(
    "planned references of the cooperative layup (planning)", LayupReferenceOptions, _build
)
