"""The README's figures, as small SVG (text) files drawn from the results of real runs.

    .venv/bin/cosim run scenarios/serial_smc.yaml
    .venv/bin/cosim run scenarios/drnn_serial.yaml
    .venv/bin/cosim run scenarios/drnn_parallel.yaml
    .venv/bin/python docs/make_figures.py [RESULTS]          # default results/

Each figure decimates its time series (every `every`-th row) so the SVG stays small; the
numbers are the CSVs' own.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from cosim.recording import read_csv  # noqa: E402

OUT = Path(__file__).parent / "figures"
plt.rcParams.update({"svg.fonttype": "none", "svg.hashsalt": "afp-cosim", "font.size": 8})


def _save(fig, name: str) -> None:
    OUT.mkdir(exist_ok=True)
    fig.tight_layout()
    fig.savefig(OUT / f"{name}.svg", metadata={"Date": None, "Creator": None})
    plt.close(fig)


def torques(results: Path) -> None:
    """serial_smc's joint torques (issue: the boundary layer made them alternate per sample)."""
    rec = read_csv(results / "serial_smc" / "timeseries.csv")
    every = 20
    fig, axes = plt.subplots(2, 3, figsize=(9, 4.2), sharex=True)
    tau = rec.signal("smc.tau")
    for j, ax in enumerate(axes.flat):
        ax.plot(rec.time[::every], tau[::every, j], lw=0.8)
        ax.set_title(f"Joint {j + 1}")
        ax.set_ylabel("N m")
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    fig.suptitle("serial_smc: joint torques (phi = 0.5 rad/s), every 20th 1 ms sample")
    _save(fig, "serial_smc_torques")


def errors(results: Path, name: str, signal: str, minus: str, scales, units, start: float):
    """Tracking errors of every variant of comparison `name` after `start` s, per axis."""
    folder = results / name
    variants = ("drnn-asmc", "rnn-asmc", "rbf-asmc", "smc")
    labels = ("DRNN-ASMC", "RNN-ASMC", "RBF-ASMC", "SMC")
    fig, axes = plt.subplots(2, 3, figsize=(9, 4.6), sharex=True)
    for v, label in zip(variants, labels, strict=True):
        rec = read_csv(folder / v / "timeseries.csv").window(start)
        every = max(1, len(rec.time) // 600)
        err = rec.signal(signal) - rec.signal(minus)
        for j, ax in enumerate(axes.flat):
            ax.plot(rec.time[::every], scales[j] * err[::every, j], lw=0.7, label=label)
            ax.set_ylabel(units[j])
    for ax in axes[1]:
        ax.set_xlabel("t (s)")
    axes.flat[0].legend(fontsize=6)
    fig.suptitle(f"{name}: tracking errors after {start:g} s")
    _save(fig, f"{name}_errors")


def main() -> None:
    results = Path(sys.argv[1] if len(sys.argv) > 1 else "results")
    torques(results)
    errors(results, "drnn_serial", "reference.y", "robot.q", [1e3] * 6, ["1e-3 rad"] * 6, 1.0)


if __name__ == "__main__":
    main()
