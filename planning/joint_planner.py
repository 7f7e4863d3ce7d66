"""Time-jerk optimal joint trajectories of the serial robot (eqs. 4.2-4.20), solved by IPOPT
with CasADi's AD (exact Hessian).

`JointPlanner(limits, knots, segments)` builds the NLP once (`transcription`) and solves it for
any start, goal, lambda and R; a re-plan can start from a previous solution, primal AND dual
(`plan(..., warm=previous)`), which is what makes it cheap.

`plan` always ends with the dense check (`check`). With `enforce_dense=True` (default) a plan
that overshoots a limit between knots is re-solved, warm, with that joint's limit at the knots
tightened by the overshoot ratio (a few rounds at most): what it returns holds every limit at
every dense sample, or raises. The initial guess of a cold solve is the rest-to-rest quintic at
the closed-form t_f (the exact optimum when no constraint is active), lengthened until it obeys
the velocity, acceleration and jerk limits.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from planning import quintic
from planning.chebyshev import lobatto_points
from planning.check import DenseCheck, dense_check
from planning.diagnose import check_static_torques, which_binds
from planning.dynamics import RobotModel, robot_model
from planning.errors import PlanningError
from planning.limits import QUANTITIES, JointLimits
from planning.trajectory import Segment, Trajectory
from planning.transcription import PER_KNOT, Transcription, transcribe

_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


@dataclass(frozen=True)
class PlanResult:
    """A solved plan: trajectory, t_f, IPOPT's iterations and time (all back-off rounds summed)
    and the dense check; `x`, `lam_x`, `lam_g` warm-start a re-plan."""

    trajectory: Trajectory
    t_f: float
    iterations: int
    solve_time: float  # s, wall time of the IPOPT calls, all rounds
    cpu_time: float  # s, CPU time of the same calls (what a loaded machine does not inflate)
    rounds: int
    check: DenseCheck
    status: str
    x: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False)
    lam_g: np.ndarray = field(repr=False)
    scales: dict[str, np.ndarray] = field(repr=False)  # fraction of each limit at the knots


class JointPlanner:
    """Builds the NLP for `knots` (N + 1) knots per segment and `segments` segments; solves it.

    Owns two IPOPT instances on the same NLP, cold and warm (warm_start_init_point), created
    on first use. Not thread-safe.
    """

    def __init__(
        self,
        limits: JointLimits | None = None,
        knots: int = 10,
        segments: int = 1,
        model: RobotModel | None = None,
        t_bounds: tuple[float, float] = (0.05, 60.0),
        tol: float = 1e-9,
    ):
        if knots < 6:
            raise PlanningError(f"knots must be >= 6 (a quintic needs N >= 5), got {knots}")
        if segments < 1:
            raise PlanningError(f"segments must be >= 1, got {segments}")
        self.limits = limits or JointLimits.from_robot()
        self.model = model or robot_model()
        self.knots, self.segments, self.t_bounds, self.tol = knots, segments, t_bounds, tol
        self.tr: Transcription = transcribe(self.model, self.limits, knots, segments)
        self._solvers: dict[bool, ca.Function] = {}  # cold / warm

    # --- solvers ---------------------------------------------------------------------------
    def _solver(self, warm: bool) -> ca.Function:
        if warm not in self._solvers:
            opts: dict = {
                "ipopt.print_level": 0,
                "ipopt.sb": "yes",
                "print_time": False,
                "ipopt.tol": self.tol,
                "ipopt.max_iter": 500,
                "ipopt.linear_solver": "mumps",
            }
            if warm:
                opts |= {
                    "ipopt.warm_start_init_point": "yes",
                    "ipopt.mu_init": 1e-6,
                    "ipopt.warm_start_bound_push": 1e-9,
                    "ipopt.warm_start_slack_bound_push": 1e-9,
                    "ipopt.warm_start_mult_bound_push": 1e-9,
                }
            nlp = {k: self.tr.nlp[k] for k in ("x", "p", "f", "g")}
            self._solvers[warm] = ca.nlpsol("time_jerk", "ipopt", nlp, opts)
        return self._solvers[warm]

    # --- bounds and guess ------------------------------------------------------------------
    def _bounds(self, q0, qf, scales: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        lim = self.limits
        hi_knot = np.concatenate(
            [
                lim.array("q_max"),
                scales["velocity"] * lim.array("qd_max"),
                scales["acceleration"] * lim.array("qdd_max"),
                scales["jerk"],
                scales["torque"],
                scales["torque rate"],
            ]
        )
        lo_knot = -hi_knot
        lo_knot[:6] = lim.array("q_min")
        n_knots = self.segments * self.knots
        lbx = np.concatenate([[self.t_bounds[0]], np.tile(lo_knot, n_knots)])
        ubx = np.concatenate([[self.t_bounds[1]], np.tile(hi_knot, n_knots)])
        for start, q in ((1, q0), (1 + (n_knots - 1) * PER_KNOT, qf)):
            rest = np.concatenate([q, np.zeros(12)])  # q, qd = 0, qdd = 0 (eq. 4.6)
            lbx[start : start + 18] = rest
            ubx[start : start + 18] = rest
        return lbx, ubx

    def initial_guess(self, q0: np.ndarray, qf: np.ndarray, lam: float, r: np.ndarray):
        """Quintic at max(closed-form t_f, kinematically feasible t_f), as an NLP vector."""
        t_f = max(quintic.optimal_time(q0, qf, lam, r), quintic.feasible_time(q0, qf, self.limits))
        t_f = float(np.clip(t_f, *self.t_bounds))
        h = t_f / self.segments
        local = 0.5 * h * (lobatto_points(self.knots - 1) + 1.0)
        times = np.concatenate([k * h + local for k in range(self.segments)])
        q, qd, qdd = quintic.profile(q0, qf, t_f, times)
        jerk = quintic.jerk(q0, qf, t_f, times)
        lim = self.limits
        u = self.model.torques(q, qd, qdd) / lim.array("tau_max")
        un = self.model.torque_rates(q, qd, qdd, jerk) / lim.array("tau_rate_max")
        values = np.concatenate([q, qd, qdd, jerk / lim.array("jerk_max"), u, un], axis=1)
        return self.tr.pack(t_f, values)

    # --- solve -----------------------------------------------------------------------------
    def _solve_once(self, q0, qf, lam, r, scales, start):
        """One IPOPT solve; (x, lam_x, lam_g, stats)."""
        lbx, ubx = self._bounds(q0, qf, scales)
        p = np.concatenate([[lam], r])
        args = {"p": p, "lbx": lbx, "ubx": ubx}
        args |= {"lbg": self.tr.nlp["lbg"], "ubg": self.tr.nlp["ubg"]}
        if start is None:
            args["x0"] = self.initial_guess(q0, qf, lam, r)
        else:
            args |= {"x0": start[0], "lam_x0": start[1], "lam_g0": start[2]}
        solver = self._solver(start is not None)
        t0, c0 = time.perf_counter(), time.process_time()
        sol = solver(**args)
        stats = dict(solver.stats(), wall=time.perf_counter() - t0, cpu=time.process_time() - c0)
        out = tuple(np.asarray(sol[k]).ravel() for k in ("x", "lam_x", "lam_g"))
        return (*out, stats)

    def plan(
        self,
        q0,
        qf,
        lam: float = 0.3,
        r=None,
        warm: PlanResult | None = None,
        enforce_dense: bool = True,
        max_rounds: int = 8,
    ) -> PlanResult:
        """Solve eq. 4.2 from q0 to qf (rest to rest); see the module docstring."""
        q0, qf, r = self._check_input(q0, qf, lam, r)
        check_static_torques(self.model, self.limits, q0, qf)
        start: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        scales = {k: np.ones(6) for k in QUANTITIES}
        if warm is not None:
            scales = {k: v.copy() for k, v in warm.scales.items()}
            start = (warm.x, warm.lam_x, warm.lam_g)
        iterations, wall, cpu = 0, 0.0, 0.0
        check: DenseCheck | None = None
        for rounds in range(1, max_rounds + 1):
            x, lam_x, lam_g, stats = self._solve_once(q0, qf, lam, r, scales, start)
            start = (x, lam_x, lam_g)
            wall, cpu = wall + stats["wall"], cpu + stats["cpu"]
            iterations += int(stats["iter_count"])
            status = stats["return_status"]
            if status not in _SUCCESS:
                raise PlanningError(self._infeasible(q0, qf, lam, r, status, check))
            t_f, values = self.tr.unpack(x)
            if t_f >= self.t_bounds[1] * (1 - 1e-6) or t_f <= self.t_bounds[0] * (1 + 1e-6):
                raise PlanningError(
                    f"t_f = {t_f:.4g} s sits on its bound {self.t_bounds}: widen t_bounds"
                )
            traj = Trajectory(_segments_from(values, t_f, self.segments))
            check = dense_check(traj, self.model, self.limits)
            if not enforce_dense or check.holds():
                return PlanResult(
                    traj, t_f, iterations, wall, cpu, rounds, check, status, x, lam_x, lam_g, scales
                )
            for name, ratio in check.ratios.items():  # tighten at the knots what overshot
                over = ratio > 1.0 + 1e-9
                scales[name][over] *= (1.0 - 2e-4) / ratio[over]
        assert check is not None
        what, joint, peak, when = check.worst()
        raise PlanningError(
            f"after {max_rounds} rounds the {what} of joint {joint} still reaches {peak:.4f} x "
            f"its limit at t = {when:.3f} s between knots: use more knots or segments"
        )

    def _infeasible(self, q0, qf, lam, r, status: str, check: DenseCheck | None) -> str:
        """Which limit binds: the one tightened after overshooting between knots, if any, else
        the one whose relaxation makes the problem solvable (`diagnose.which_binds`)."""
        if check is not None:
            name, j, ratio, t = check.worst()
            return (
                f"infeasible (IPOPT: {status}): the {name} limit of joint {j} binds: it held "
                f"only at the knots (reaching {ratio:.3g} x the limit at t = {t:.3f} s between "
                "them) and no plan holds it at the tightened knots"
            )

        def solves(relaxed: dict[str, np.ndarray]) -> bool:
            *_, stats = self._solve_once(q0, qf, lam, r, relaxed, None)
            return stats["return_status"] in _SUCCESS

        return f"infeasible (IPOPT: {status}): {which_binds(solves)}"

    def _check_input(self, q0, qf, lam, r):
        try:
            lam = float(lam)
        except (TypeError, ValueError):
            raise PlanningError(f"lambda must be a number in (0, 1), got {lam!r}") from None
        if not 0.0 < lam < 1.0:
            raise PlanningError(f"lambda must lie in (0, 1) (eq. 4.2), got {lam:g}")
        q0, qf = (np.asarray(v, dtype=float).ravel() for v in (q0, qf))
        for label, q in (("q0", q0), ("qf", qf)):
            if q.shape != (6,) or not np.all(np.isfinite(q)):
                raise PlanningError(f"{label} must be 6 finite joint angles (rad), got {q}")
            self.limits.check_position(label, q)
        r = np.ones(6) if r is None else np.asarray(r, dtype=float).ravel()
        if r.shape != (6,) or np.any(r <= 0.0):
            raise PlanningError(f"R must be 6 positive weights (a positive diagonal), got {r}")
        return q0, qf, r


def _segments_from(values: np.ndarray, t_f: float, segments: int) -> tuple[Segment, ...]:
    h = t_f / segments
    return tuple(
        Segment(k * h, h, v[:, 0:6].copy(), v[:, 6:12].copy(), v[:, 12:18].copy())
        for k, v in enumerate(values)
    )


def near_minimum_time(
    q0,
    qf,
    limits: JointLimits | None = None,
    segments: int = 8,
    knots: int = 6,
    lam: float = 0.99,
    model: RobotModel | None = None,
) -> PlanResult:
    """A near-minimum-time plan: eq. 4.2 with lambda -> 1 on `segments` polynomial pieces.

    One global polynomial cannot follow the bang-bang-like optimum: between knots it overshoots
    the limits (NOTES: velocity and torque rate). Pieces of `knots` knots joined with continuous
    q, qd, qdd can, and the dense back-off holds every limit between knots. R = diag(1 /
    jerk_max^2) makes the jerk term dimensionless, so with lambda = 0.99 it only regularises.
    """
    planner = JointPlanner(limits, knots=knots, segments=segments, model=model)
    r = 1.0 / planner.limits.array("jerk_max") ** 2
    return planner.plan(q0, qf, lam, r=r)
