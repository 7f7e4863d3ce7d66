"""0-degree fiber paths on the Y mandrel and the roller frame along them (thesis 1.3, Fig. 1.5,
and the geometric constraints of section 4.6.2).

A 0-degree fiber runs parallel to the axis of each cylinder: on branch b it is the generator
line at azimuth phi about the branch axis. The reference curve uses, on every branch, the
generator whose outward normal is +y of the mandrel frame M: the branches' axes all lie in the
x-z plane, so these generators lie in the plane y = r, meet at the junction with the SAME
normal, and form one continuous path over branches 1 and 2 (or 1 and 3) whose tangent turns by
the branch angle at the junction (the roller, a cylinder, bridges the turn; the thesis keeps d
there and relaxes the normality).

Offset curves (thesis 1.3): after the reference, the rotary stage turns by a small angle and the
next curve is offset orthogonally to the reference by a constant geodesic distance delta. On a
cylinder of radius r the geodesic offset of a generator is the generator at azimuth phi +
delta / r; on the trunk (branch 1, whose axis is the stage axis) a stage turn of -delta / r
brings it back to where the reference was, so the serial robot repeats nearly the same motion.
Offset lines of two branches do not meet at the junction (their normals differ there): the
path joins them with a short straight bridge, whose length `FiberPath.bridge` reports.

Roller frame F_r along the path (in M): origin at the stand-off d along the outward normal, z
axis (the tool axis of F_es, which F_r shares, thesis 4.3) pointing into the surface, x axis
the fiber direction, y = z x x. Samples are equally spaced in arc length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from afp_cell.mandrel import Branch, YMandrel
from planning.errors import PlanningError

STAND_OFF = 0.015  # m, thesis 4.6.2


@dataclass(frozen=True)
class Line:
    """One straight piece of a path: from `start` along unit `direction` over `length`, on
    branch `branch` (0 for a bridge between branches) with outward normal `normal`."""

    branch: int
    start: np.ndarray
    direction: np.ndarray
    length: float
    normal: np.ndarray


@dataclass(frozen=True)
class FiberPath:
    """A sampled fiber path in the mandrel frame M (n samples)."""

    offset: float  # geodesic offset from the reference curve, m
    stage_angle: float  # rad: the stage turn that brings the trunk's offset back (-delta / r)
    s: np.ndarray  # (n,) arc length, m
    branch: np.ndarray  # (n,) branch of each sample (0 on a bridge)
    point: np.ndarray  # (n, 3) on the surface
    normal: np.ndarray  # (n, 3) outward unit normal
    tangent: np.ndarray  # (n, 3) unit fiber direction
    bridge: float  # m of straight bridge between branches (0 for the reference)
    stand_off: float

    @property
    def roller_origin(self) -> np.ndarray:
        return self.point + self.stand_off * self.normal

    def roller_frames(self) -> np.ndarray:
        """(n, 4, 4) homogeneous roller frames F_r in M (see module docstring)."""
        z = -self.normal
        x = self.tangent
        y = np.cross(z, x)
        t = np.zeros((len(self.s), 4, 4))
        t[:, :3, 0], t[:, :3, 1], t[:, :3, 2] = x, y, z
        t[:, :3, 3] = self.roller_origin
        t[:, 3, 3] = 1.0
        return t


def reference_azimuth(branch: Branch) -> float:
    """Azimuth (in the branch's own u, v basis) of the generator with outward normal +y of M."""
    f = branch.frame()
    return float(np.arctan2(f[1, 1], f[1, 0]))  # +y = cos(phi) u + sin(phi) v


def branch_line(branch: Branch, number: int, offset: float) -> Line:
    """The 0-degree generator of `branch` offset by the geodesic distance `offset`."""
    phi = reference_azimuth(branch) + offset / branch.radius
    start, normal = branch.surface_point(0.0, phi)
    return Line(number, start, branch.frame()[:, 2], branch.length, normal)


def path_lines(mandrel: YMandrel, branches: tuple[int, ...], offset: float) -> list[Line]:
    """The pieces of one path over `branches` in order, bridges included."""
    if not branches or branches[0] != 1 and len(branches) > 1:
        raise PlanningError(f"a path runs over branch 1 then one of 2, 3; got {branches}")
    if len(branches) > 2 or any(b not in (1, 2, 3) for b in branches):
        raise PlanningError(f"branches must be (1,), (2,), (3,), (1, 2) or (1, 3); got {branches}")
    if not abs(offset) < np.pi * mandrel.radius:
        raise PlanningError(f"offset {offset} m is more than half the circumference")
    lines = [branch_line(mandrel.branch(b), b, offset) for b in branches]
    out = [lines[0]]
    for nxt in lines[1:]:
        end = out[-1].start + out[-1].length * out[-1].direction
        gap = nxt.start - end
        if np.linalg.norm(gap) > 1e-12:
            normal = out[-1].normal + nxt.normal
            out.append(
                Line(
                    0,
                    end,
                    gap / np.linalg.norm(gap),
                    float(np.linalg.norm(gap)),
                    normal / np.linalg.norm(normal),
                )
            )
        out.append(nxt)
    return out


def fiber_path(
    mandrel: YMandrel | None = None,
    branches: tuple[int, ...] = (1, 2),
    offset: float = 0.0,
    spacing: float = 0.002,
    stand_off: float = STAND_OFF,
) -> FiberPath:
    """Sample the path over `branches` every `spacing` m of arc length (the last spacing is
    shortened to end exactly at the path's end: n = ceil(L / spacing) equal steps)."""
    m = mandrel or YMandrel()
    if not spacing > 0.0:
        raise PlanningError(f"spacing must be > 0, got {spacing}")
    lines = path_lines(m, branches, offset)
    ends = np.cumsum([0.0] + [ln.length for ln in lines])
    n = int(np.ceil(ends[-1] / spacing - 1e-9))
    s = np.linspace(0.0, ends[-1], n + 1)
    k = np.clip(np.searchsorted(ends, s, side="right") - 1, 0, len(lines) - 1)
    local = (s - ends[k])[:, None]
    point = np.array([lines[i].start for i in k]) + local * np.array(
        [lines[i].direction for i in k]
    )
    return FiberPath(
        offset=offset,
        stage_angle=-offset / m.radius,
        s=s,
        branch=np.array([lines[i].branch for i in k]),
        point=point,
        normal=np.array([lines[i].normal for i in k]),
        tangent=np.array([lines[i].direction for i in k]),
        bridge=float(sum(ln.length for ln in lines if ln.branch == 0)),
        stand_off=stand_off,
    )


def layup(
    mandrel: YMandrel | None = None,
    branches: tuple[int, ...] = (1, 2),
    curves: int = 3,
    delta: float = 0.005,
    spacing: float = 0.002,
) -> list[FiberPath]:
    """The reference curve and `curves - 1` offset curves, each delta further (geodesic)."""
    return [fiber_path(mandrel, branches, k * delta, spacing) for k in range(curves)]
