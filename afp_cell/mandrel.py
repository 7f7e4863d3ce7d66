"""The Y-shaped mandrel: three cylindrical branches, parametric, with surface queries.

Used by the plant (mass and inertia on the rotary stage) and by the planning code (0-degree fiber
paths run along each branch axis, the roller stays normal to the surface at stand-off d).
Frame M of the mandrel = the rotary stage table frame: origin on the stage axis at the table
top, z along the stage axis. Branch 1 (the trunk) starts at `base_offset` on the z axis and runs
up to the junction; branches 2 and 3 leave the junction in the x-z plane at +/- `branch_angle`
from z. The real mandrel's dimensions are not published: the defaults are estimates sized to
the stage and robot (state so wherever they are used).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from afp_cell.rss_geometry import RigidInertia
from cosim.errors import CosimError


class MandrelFitError(CosimError, ValueError):
    """The mandrel does not fit: it collides with the stage/platform or leaves the envelope."""


@dataclass(frozen=True)
class Branch:
    """A solid cylinder: axis from `origin` along unit `direction` over `length`, `radius`."""

    origin: tuple[float, float, float]
    direction: tuple[float, float, float]
    radius: float
    length: float

    def frame(self) -> np.ndarray:
        """3x3 with columns (u, v, w): w the axis, u/v a fixed basis of the cross-section."""
        w = np.asarray(self.direction, dtype=float)
        w = w / np.linalg.norm(w)
        ref = np.array([0.0, 1.0, 0.0]) if abs(w[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
        u = np.cross(ref, w)
        u /= np.linalg.norm(u)
        return np.column_stack([u, np.cross(w, u), w])

    def axis_point(self, s: float) -> np.ndarray:
        return np.asarray(self.origin, float) + s * self.frame()[:, 2]

    def surface_point(self, s: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
        """Point at axial coordinate s (0..length) and azimuth phi, and the outward normal."""
        f = self.frame()
        normal = np.cos(phi) * f[:, 0] + np.sin(phi) * f[:, 1]
        return self.axis_point(s) + self.radius * normal, normal

    def closest(self, point: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Nearest point on the lateral surface, its normal and the signed distance (+ outside)."""
        f = self.frame()
        rel = np.asarray(point, float) - np.asarray(self.origin, float)
        s = float(np.clip(rel @ f[:, 2], 0.0, self.length))
        radial = rel - s * f[:, 2]
        rho = np.linalg.norm(radial)
        normal = radial / rho if rho > 1e-15 else f[:, 0]
        surface = self.axis_point(s) + self.radius * normal
        return surface, normal, float(rho - self.radius)

    def z_extent(self) -> tuple[float, float]:
        """Lowest and highest z of the cylinder (end disks included)."""
        w = self.frame()[:, 2]
        ends = [self.origin[2], self.origin[2] + self.length * w[2]]
        spread = self.radius * np.sqrt(max(0.0, 1.0 - w[2] ** 2))
        return min(ends) - spread, max(ends) + spread

    def max_axis_distance(self) -> float:
        """Upper bound of the distance from the stage axis (z) swept when the stage turns."""
        ends = [self.axis_point(0.0), self.axis_point(self.length)]
        return max(float(np.hypot(p[0], p[1])) for p in ends) + self.radius

    def inertia(self, density: float) -> RigidInertia:
        """Solid cylinder: mass, COM and inertia about the COM in the mandrel frame."""
        m = density * np.pi * self.radius**2 * self.length
        i_axis = 0.5 * m * self.radius**2
        i_perp = m * (3.0 * self.radius**2 + self.length**2) / 12.0
        f = self.frame()
        tensor = f @ np.diag([i_perp, i_perp, i_axis]) @ f.T
        return RigidInertia(m, tuple(self.axis_point(0.5 * self.length)), _tuple33(tensor))


@dataclass(frozen=True)
class YMandrel:
    """Parametric Y mandrel (estimates): trunk, two branches, one radius, uniform density."""

    radius: float = 0.03
    trunk_length: float = 0.14
    branch_length: float = 0.18
    branch_angle: float = np.radians(35.0)
    base_offset: float = 0.0
    density: float = 700.0  # tooling board / wood-like core, kg/m^3 (estimate)

    def branches(self) -> tuple[Branch, Branch, Branch]:
        junction = (0.0, 0.0, self.base_offset + self.trunk_length)
        s, c = np.sin(self.branch_angle), np.cos(self.branch_angle)
        return (
            Branch((0.0, 0.0, self.base_offset), (0.0, 0.0, 1.0), self.radius, self.trunk_length),
            Branch(junction, (s, 0.0, c), self.radius, self.branch_length),
            Branch(junction, (-s, 0.0, c), self.radius, self.branch_length),
        )

    def branch(self, number: int) -> Branch:
        """Branch 1, 2 or 3 (the thesis' numbering, Figure 1.5)."""
        if number not in (1, 2, 3):
            raise ValueError(f"branch number must be 1, 2 or 3, not {number}")
        return self.branches()[number - 1]

    def surface_point(self, number: int, s: float, phi: float):
        """(point, outward normal) on branch `number` at axial s and azimuth phi (frame M)."""
        return self.branch(number).surface_point(s, phi)

    def closest_surface_point(self, point: np.ndarray) -> tuple[int, np.ndarray, np.ndarray, float]:
        """(branch number, surface point, normal, signed distance) nearest to `point`."""
        best = min(
            ((n + 1, *b.closest(point)) for n, b in enumerate(self.branches())),
            key=lambda r: abs(r[3]),
        )
        return best

    def inertia(self) -> RigidInertia:
        """Mass properties in frame M: the three solid cylinders summed (their small overlap at
        the junction, about r^3, is counted twice; an estimate like the density)."""
        parts = [b.inertia(self.density) for b in self.branches()]
        return combine_inertias(parts)


@dataclass(frozen=True)
class FitEnvelope:
    """Space the mandrel may occupy in frame M: above the table (z >= min_z), inside a cylinder
    about the stage axis (swept by the stage), below max_z; mass within the stage's load."""

    min_z: float = 0.0
    max_radius: float = 0.35
    max_z: float = 0.5
    max_mass: float = 5.0


def check_fit(mandrel: YMandrel, envelope: FitEnvelope | None = None) -> None:
    """MandrelFitError naming the branch and the violated bound, if the mandrel does not fit."""
    env = envelope or FitEnvelope()
    for n, b in enumerate(mandrel.branches(), start=1):
        low, high = b.z_extent()
        if low < env.min_z - 1e-12:
            raise MandrelFitError(
                f"branch {n} reaches z = {low:.4f} m below the stage table ({env.min_z} m): "
                "it would collide with the stage or the platform"
            )
        if high > env.max_z:
            raise MandrelFitError(f"branch {n} top z = {high:.4f} m exceeds {env.max_z} m")
        reach = b.max_axis_distance()
        if reach > env.max_radius:
            raise MandrelFitError(
                f"branch {n} sweeps {reach:.4f} m from the stage axis, more than {env.max_radius} m"
            )
    mass = mandrel.inertia().mass
    if mass > env.max_mass:
        raise MandrelFitError(
            f"mandrel mass {mass:.3f} kg exceeds the stage load {env.max_mass} kg"
        )


def combine_inertias(parts: list[RigidInertia]) -> RigidInertia:
    """Sum of rigid bodies given in one frame: total mass, COM, inertia about the COM."""
    m = sum(p.mass for p in parts)
    com = np.sum([p.mass * p.com_array() for p in parts], axis=0) / m
    tensor = np.zeros((3, 3))
    for p in parts:
        r = p.com_array() - com
        tensor += p.inertia_array() + p.mass * (r @ r * np.eye(3) - np.outer(r, r))
    return RigidInertia(m, (float(com[0]), float(com[1]), float(com[2])), _tuple33(tensor))


def _tuple33(a: np.ndarray) -> tuple[tuple[float, float, float], ...]:
    return tuple((float(row[0]), float(row[1]), float(row[2])) for row in a)
