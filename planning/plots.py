"""PNG of a joint plan: q, and qd, qdd, jerk, torque, torque rate scaled by their limits (the
layout of the thesis' Figs. 4.5 and 4.7: a scaled value within +/-1 holds its limit)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from planning.check import DenseCheck  # noqa: E402
from planning.limits import JointLimits  # noqa: E402


def plot_plan(path: Path, check: DenseCheck, limits: JointLimits, title: str) -> Path:
    """Write the figure of a dense-checked plan to `path`."""
    s = check.samples
    scaled = {
        "velocity": s.qd,
        "acceleration": s.qdd,
        "jerk": s.jerk,
        "torque": check.torques,
        "torque rate": check.torque_rates,
    }
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    ax = axes[0, 0]
    for j in range(6):
        ax.plot(s.t, s.q[:, j], label=f"joint {j + 1}")
    ax.set_ylabel("q (rad)")
    ax.legend(fontsize=7, ncol=2)
    for ax, (name, v) in zip(axes.ravel()[1:], scaled.items(), strict=True):
        for j in range(6):
            ax.plot(s.t, v[:, j] / limits.bound(name)[j])
        for y in (-1.0, 1.0):
            ax.axhline(y, color="k", linestyle="--", linewidth=0.8)
        ax.set_ylabel(f"{name} / limit")
        ax.set_ylim(-1.15, 1.15)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
