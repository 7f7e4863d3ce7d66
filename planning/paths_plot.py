"""PNGs: the Y mandrel with fiber paths and roller frames (matplotlib 3D, mandrel frame M), and
the two robots' trajectories of a layup."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from afp_cell.mandrel import YMandrel  # noqa: E402
from planning.fiber_paths import FiberPath  # noqa: E402


def plot_paths(path: Path, mandrel: YMandrel, paths: list[FiberPath], frames: int = 6) -> Path:
    """Mandrel surfaces, each path, and `frames` roller frames along the reference."""
    fig = plt.figure(figsize=(8, 8))
    ax = fig.add_subplot(projection="3d")
    phi = np.linspace(0.0, 2.0 * np.pi, 40)
    for b in mandrel.branches():
        f = b.frame()
        s = np.linspace(0.0, b.length, 12)
        ring = np.cos(phi)[:, None] * f[:, 0] + np.sin(phi)[:, None] * f[:, 1]
        pts = (
            np.asarray(b.origin)[None, None, :]
            + s[None, :, None] * f[:, 2][None, None, :]
            + b.radius * ring[:, None, :]
        )
        ax.plot_surface(pts[..., 0], pts[..., 1], pts[..., 2], color="0.8", alpha=0.35)
    for k, p in enumerate(paths):
        ax.plot(*p.point.T, lw=2, label=f"curve {k} ({p.offset * 1e3:.0f} mm)")
    ref = paths[0]
    scale = 0.02
    for i in np.linspace(0, len(ref.s) - 1, frames).astype(int):
        t = ref.roller_frames()[i]
        for axis, color in zip(range(3), ("r", "g", "b"), strict=True):
            ax.quiver(*t[:3, 3], *(scale * t[:3, axis]), color=color, linewidth=1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_box_aspect((1, 1, 1))
    lim = 0.2
    ax.set_xlim(-lim / 2, lim / 2)
    ax.set_ylim(-lim / 2, lim / 2)
    ax.set_zlim(0, lim * 1.6)
    ax.view_init(elev=15, azim=60)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("0-degree paths on the Y mandrel; roller frames (x r, y g, z b) at d = 15 mm")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_layup(path: Path, t, q, platform, cranks, title: str) -> Path:
    """Serial joints, platform pose change and crank angles of a layup against time."""
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    for j in range(6):
        axes[0].plot(t, np.degrees(q[:, j]), label=f"q{j + 1}")
        axes[2].plot(t, cranks[:, j], label=f"theta{j + 1}")
    axes[0].axhline(119.0, color="k", ls="--", lw=0.8)
    axes[0].set_ylabel("serial joints (deg)")
    axes[0].legend(fontsize=7, ncol=6)
    for j, name in enumerate(("x", "y", "z")):
        axes[1].plot(t, 1e3 * (platform[:, j] - platform[0, j]), label=f"{name} (mm)")
    for j, name in enumerate(("alpha", "beta", "gamma")):
        axes[1].plot(
            t, np.degrees(platform[:, 3 + j] - platform[0, 3 + j]), "--", label=f"{name} (deg)"
        )
    axes[1].set_ylabel("platform pose change")
    axes[1].legend(fontsize=7, ncol=6)
    for y in (-0.9948, 0.9948):
        axes[2].axhline(y, color="k", ls="--", lw=0.8)
    axes[2].set_ylabel("cranks (rad)")
    axes[2].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
