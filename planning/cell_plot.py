"""Pictures of the cell from a run's recorded plant outputs (matplotlib 3D): both robots, the
mandrel, the fiber path over branches 1 and 2 and the roller frame F_r, at chosen instants, and
an animation of the layup (GIF, PillowWriter).

Everything is drawn from what the plants reported (`serial.q`, `serial.roller_pose`,
`parallel.pose`, `parallel.theta`, `parallel.mandrel_pose`): the serial chain by the M-20iA's
joint axes and offsets, the 6-RSS legs by their pivots, crank tips and platform anchors, the
mandrel and its path in the mandrel frame the parallel plant reports, placed by the layout.
"""

from __future__ import annotations

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

from afp_cell.m20ia import M20iAParameters  # noqa: E402
from afp_cell.poses import pose_to_transform  # noqa: E402
from afp_cell.rss_kinematics import crank_tips, platform_points  # noqa: E402
from planning.errors import PlanningError  # noqa: E402
from planning.fiber_paths import fiber_path  # noqa: E402
from planning.leader_follower import CellLayout, rotation_about  # noqa: E402

SIGNALS = ("serial.q", "serial.roller_pose", "parallel.pose", "parallel.theta")
MANDREL = "parallel.mandrel_pose"
OPTIONAL = ("transformer.tau",)  # read when recorded: the crank torques of the check


def read_run(folder: Path) -> dict[str, np.ndarray]:
    """time and the signals the pictures need, from a results folder's timeseries.csv."""
    path = Path(folder) / "timeseries.csv"
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as e:
        raise PlanningError(f"{path}: cannot read the run's time series ({e.strerror})") from None
    header, data = rows[0], np.array(rows[1:], dtype=float)
    out = {"time": data[:, 0]}
    for name in (*SIGNALS, MANDREL, "trigger.at"):
        cols = [i for i, h in enumerate(header) if h.startswith(name + "[") or h == name]
        if not cols:
            raise PlanningError(
                f"{path}: the run did not record {name} (record it to draw the cell)"
            )
        out[name] = data[:, cols]
    for name in OPTIONAL:
        cols = [i for i, h in enumerate(header) if h.startswith(name + "[")]
        if cols:
            out[name] = data[:, cols]
    return out


def serial_points(q: np.ndarray, params: M20iAParameters | None = None) -> np.ndarray:
    """Joint origins of the M-20iA's chain in the world (7 x 3), base first."""
    p = params or M20iAParameters()
    t = pose_to_transform(np.asarray(p.base_pose, float))
    pts = [t[:3, 3].copy()]
    for axis, offset, qi in zip(p.joint_axes, p.joint_offsets, q, strict=True):
        step = np.eye(4)
        step[:3, :3] = rotation_about(np.asarray(axis, float), float(qi))
        step[:3, 3] = offset
        t = t @ step
        pts.append(t[:3, 3].copy())
    return np.array(pts)


def _world(t: np.ndarray, pts: np.ndarray) -> np.ndarray:
    return pts @ t[:3, :3].T + t[:3, 3]


def draw_cell(ax, run: dict[str, np.ndarray], k: int, layout: CellLayout) -> None:
    """Both robots, mandrel, path and roller frame at row k of `run` on a 3D axes."""
    base = layout.base_transform()
    chain = serial_points(run["serial.q"][k])
    roller = pose_to_transform(run["serial.roller_pose"][k])
    ax.plot(*chain.T, "-o", color="tab:orange", lw=4, ms=4)
    ax.plot(*np.vstack([chain[-1], roller[:3, 3]]).T, color="tab:orange", lw=2)
    geom = layout.geometry
    pivots = _world(base, geom.base_pivots())
    tips = _world(base, crank_tips(geom, run["parallel.theta"][k]))
    anchors = _world(base, platform_points(geom, run["parallel.pose"][k]))
    for leg in range(6):
        ax.plot(*np.vstack([pivots[leg], tips[leg], anchors[leg]]).T, color="tab:blue", lw=1.5)
    ring = np.vstack([anchors, anchors[:1]])
    ax.plot(*ring.T, color="tab:blue", lw=2)
    ax.plot(*np.vstack([pivots, pivots[:1]]).T, color="0.4", lw=1)
    t_m = base @ pose_to_transform(run[MANDREL][k])
    phi = np.linspace(0.0, 2 * np.pi, 13)
    for b in layout.mandrel.branches():
        f = b.frame()
        s = np.linspace(0.0, b.length, 4)
        ring3 = np.cos(phi)[:, None] * f[:, 0] + np.sin(phi)[:, None] * f[:, 1]
        pts = np.asarray(b.origin) + s[None, :, None] * f[:, 2] + b.radius * ring3[:, None, :]
        w = _world(t_m, pts.reshape(-1, 3)).reshape(pts.shape)
        ax.plot_wireframe(w[..., 0], w[..., 1], w[..., 2], color="0.55", lw=0.6)
    path = fiber_path(layout.mandrel, (1, 2))
    ax.plot(*_world(t_m, path.point).T, color="tab:red", lw=2)
    for axis, color in enumerate(("r", "g", "b")):
        ax.quiver(*roller[:3, 3], *(0.08 * roller[:3, axis]), color=color, lw=1.5)
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)")
    ax.set(xlim=(-0.1, 1.1), ylim=(-1.0, 0.2), zlim=(0.0, 1.2))
    ax.set_box_aspect((1, 1, 1))
    ax.set_title(f"t = {run['time'][k]:.2f} s", fontsize=10)


def plot_cell(
    path: Path, run: dict[str, np.ndarray], rows: list[int], titles: list[str], layout: CellLayout
) -> Path:
    """The cell at each row of `rows` side by side (PNG or SVG, by the suffix)."""
    fig = plt.figure(figsize=(6 * len(rows), 6))
    for i, (k, title) in enumerate(zip(rows, titles, strict=True)):
        ax = fig.add_subplot(1, len(rows), i + 1, projection="3d")
        draw_cell(ax, run, k, layout)
        ax.set_title(f"{title}, t = {run['time'][k]:.2f} s", fontsize=10)
        ax.view_init(elev=25, azim=-150)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.96))
    fig.savefig(path)
    plt.close(fig)
    return path


def animate(
    path: Path, run: dict[str, np.ndarray], layout: CellLayout, step: float = 0.2, fps: int = 10
) -> Path:
    """A GIF of the layup, one frame every `step` s of simulated time."""
    t = run["time"]
    rows = np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, step))
    fig = plt.figure(figsize=(6, 6))
    ax = fig.add_subplot(projection="3d")

    def frame(k):
        ax.clear()
        draw_cell(ax, run, int(k), layout)
        ax.view_init(elev=25, azim=-150)

    FuncAnimation(fig, frame, frames=rows).save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path
