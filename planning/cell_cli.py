"""`cosim plan cell RESULTS`: pictures of the cooperative cell from a run's results folder.

Writes cell.png (the cell at the trigger instant and at the end) and, with --gif, layup.gif
(the whole run) into the folder, with the geometric check measured from the two plants:
the roller's stand-off and normality along branch 1 and after the trigger, and the crank
torques' peak beside the holding torque of the plant's pose (no published limit: cell_check).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def add_cell_parser(what) -> None:
    p = what.add_parser(
        "cell",
        help="pictures of the cooperative cell from a run (PNG, GIF) and its geometric check",
        description="Draw both robots, the mandrel, the fiber path and the roller frame from a "
        "cooperative_layup run (its recorded plant outputs) at the trigger and at the end; "
        "with --gif also an animation. Prints the roller's stand-off and normality bands.",
        epilog="example:\n  cosim plan cell results/cooperative_layup --gif",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("results", type=Path, help="a cooperative_layup results folder")
    p.add_argument("--gif", action="store_true", help="also write layup.gif (slow: ~1 min)")
    p.add_argument("--svg", type=Path, default=None, help="also write the figure as this SVG")
    p.set_defaults(plan_handler=run_cell)


def run_cell(args: argparse.Namespace) -> int:
    from planning.cell_check import holding_torques, roller_contact, stand_off_error
    from planning.cell_plot import animate, plot_cell, read_run
    from planning.leader_follower import CellLayout

    run = read_run(args.results)
    layout = CellLayout(parallel_base=tuple(_base(args.results)))
    t_at = float(run["trigger.at"][-1, 0])
    k = int(np.searchsorted(run["time"], t_at)) if t_at > 0 else len(run["time"]) - 1
    rows, titles = [k, len(run["time"]) - 1], ["trigger", "end"]
    for target in (args.results / "cell.png", args.svg):
        if target is not None:
            print(f"plot: {plot_cell(target, run, rows, titles, layout)}")
    c = roller_contact(
        run["serial.roller_pose"], run["parallel.mandrel_pose"], layout.parallel_base
    )
    err = stand_off_error(c) * 1e3
    for label, mask in (
        ("before the trigger (last 1.4 s)", (run["time"] > t_at - 1.4) & (run["time"] < t_at)),
        ("after the trigger", run["time"] >= t_at),
    ):
        if mask.any():
            print(
                f"{label}: stand-off error {err[mask].min():+.3f} .. {err[mask].max():+.3f} mm, "
                f"normal within {np.degrees(c.max_tilt(mask)):.3f} deg"
            )
    if "transformer.tau" in run:
        tau = run["transformer.tau"]
        rest = np.abs(tau - holding_torques(run["parallel.pose"])).max()
        print(
            f"crank torques: peak {np.abs(tau).max():.2f} N m, within {rest:.3f} N m of the "
            "holding torque of the plant's pose (the thesis gives no limit)"
        )
    if args.gif:
        print(f"animation: {animate(args.results / 'layup.gif', run, layout)}")
    return 0


def _base(folder: Path) -> list[float]:
    """The parallel robot's base from the run's manifest (the scenario as it ran)."""
    import json

    from planning.errors import PlanningError

    try:
        manifest = json.loads((folder / "manifest.json").read_text())
        return manifest["resolved"]["units"]["follow"]["options"]["parallel_base"]
    except (OSError, KeyError, ValueError) as e:
        raise PlanningError(f"{folder}: no manifest naming the cell's base ({e})") from None
