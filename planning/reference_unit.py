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

Per step the unit evaluates `Sampled.at` (the definition) through `_Stacked`: the serial
robot's joints and roller pose side by side in one table, differences of the derivatives
precomputed, written into one fresh array per step (the outputs are views of it). Every value
goes through the same floating-point operations in the same order, so the outputs are the same
bytes as `Sampled.at`'s (tests/test_planning_reference_unit.py).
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


def _part(refs: RobotReferences, robot: str) -> tuple[Sampled, ...]:
    return (refs.parallel,) if robot == "parallel" else (refs.serial, refs.roller)


class _Stacked:
    """`Sampled.at` of signals on one grid, evaluated side by side into given rows (the same
    operations, in the same order, element by element: the same bytes)."""

    def __init__(self, parts: tuple[Sampled, ...]):
        self.dt, n = parts[0].dt, len(parts[0].y)
        if any(p.dt != self.dt or len(p.y) != n for p in parts):
            raise ValueError("stacked signals must share their grid")
        self.n, self.duration = n, parts[0].duration
        self.y = np.hstack([p.y for p in parts])
        self.v = np.hstack([p.y_dot for p in parts])
        self.a = np.hstack([p.y_ddot for p in parts])
        m = self.y.shape[1]
        # per interval k: the rows y0, v0, y1, v1 of the Hermite sum, and [v | a] with its
        # difference to the next point (v1 - v0 | a1 - a0)
        self.hermite = np.stack([self.y[:-1], self.v[:-1], self.y[1:], self.v[1:]], axis=1)
        self.va = np.hstack([self.v, self.a])
        self.dva = self.va[1:] - self.va[:-1]
        self.coef, self.terms = np.zeros((4, 1)), np.zeros((4, m))

    def into(self, t: float, out: np.ndarray) -> None:
        """out[0], out[1], out[2] = y, y_dot, y_ddot at time t (as Sampled.at); out is a
        C-contiguous (3, m) array."""
        if t < 0.0 or t > self.duration:  # held: at rest
            out[0] = self.y[0] if t < 0.0 else self.y[-1]
            out[1:] = 0.0
            return
        if t == self.duration:
            out[0], out[1], out[2] = self.y[-1], self.v[-1], self.a[-1]
            return
        x = t / self.dt
        k = min(int(x), self.n - 2)
        u = x - k
        if u == 0.0:
            out[0], out[1], out[2] = self.y[k], self.v[k], self.a[k]
            return
        h00, h10 = 2 * u**3 - 3 * u**2 + 1, u**3 - 2 * u**2 + u
        h01, h11 = -2 * u**3 + 3 * u**2, u**3 - u**2
        c, terms, y = self.coef, self.terms, out[0]
        c[0, 0], c[1, 0], c[2, 0], c[3, 0] = h00, h10 * self.dt, h01, h11 * self.dt
        np.multiply(c, self.hermite[k], out=terms)  # h00 y0, h10 dt v0, h01 y1, h11 dt v1
        np.add(terms[0], terms[1], out=y)  # summed in that order
        y += terms[2]
        y += terms[3]
        rates = out[1:].reshape(-1)  # [y_dot | y_ddot] = [v0 | a0] + u [v1 - v0 | a1 - a0]
        np.multiply(u, self.dva[k], out=rates)
        np.add(self.va[k], rates, out=rates)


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
        self._pre, self._main = _Stacked(self.pre), _Stacked(self.main)
        # what the branch-2 motion starts from (the lead-in at rest at A): y, 0, 0
        self._first = np.zeros((3, self._pre.y.shape[1]))
        self._first[0] = self._pre.y[-1]
        self._held = np.zeros_like(self._first)  # the lead-in's sample after the start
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
        return dict(self._out)  # views of this step's fresh array: never written again

    def _compute(self, t_ns: int) -> dict[str, np.ndarray]:
        if self.robot == "target":
            return {"E_at": self.e_at.copy()}
        out = np.empty_like(self._first)
        t = t_ns / 1e9  # integers: the same instant in every process
        if self.started_ns is None:
            self._pre.into(t, out)
        else:  # branch 2 + the lead-in's remainder (0 once it rests at A), in that order
            self._main.into((t_ns - self.started_ns) / 1e9, out)
            self._pre.into(t, self._held)
            out += self._held
            out -= self._first
        ports = {"y": out[0, :6], "y_dot": out[1, :6], "y_ddot": out[2, :6]}
        if self.robot == "serial":
            ports["roller_d"] = out[0, 6:]
        return ports


def _build(req: UnitRequest) -> Unit:
    o = req.options
    timing = (o.approach_lambda, o.branch1_time, o.pivot_time)
    return LayupReference(req.name, o.robot, o.plan, o.parallel_base, o.home, timing, o.end_turn)


KIND = UnitKind(
    "planned references of the cooperative layup (planning)", LayupReferenceOptions, _build
)
