"""`cosim plan paths`: the 0-degree reference and offset curves as CSV and a picture."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

from planning.errors import PlanningError

COLUMNS = ["curve", "offset", "stage_angle", "s", "branch"] + [
    f"{n}_{a}" for n in ("point", "normal", "tangent", "roller") for a in "xyz"
]


def add_paths_parser(what) -> None:
    p = what.add_parser(
        "paths",
        help="0-degree fiber paths on the Y mandrel (CSV + PNG)",
        description="Sample the 0-degree reference curve over the given branches of the Y "
        "mandrel and its offset curves (constant geodesic distance, each after a small stage "
        "turn), with the roller frame at the stand-off d = 0.015 m along the normal. Writes "
        "paths.csv (mandrel frame, m) and paths.png.",
        epilog="example:\n  cosim plan paths --branches 1 2 --curves 3 --delta 0.005 -o out/",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--branches", nargs="+", type=int, default=[1, 2], help="e.g. 1 2 (default)")
    p.add_argument("--curves", type=int, default=3, help="reference + offsets (3)")
    p.add_argument("--delta", type=float, default=0.005, help="geodesic offset, m (0.005)")
    p.add_argument("--spacing", type=float, default=0.002, help="arc-length step, m (0.002)")
    p.add_argument("-o", "--output", type=Path, default=Path("results/paths"), help="folder")
    p.set_defaults(plan_handler=run_paths)


def run_paths(args: argparse.Namespace) -> int:
    from afp_cell.mandrel import YMandrel
    from planning.fiber_paths import layup
    from planning.paths_plot import plot_paths

    if args.curves < 1:
        raise PlanningError(f"--curves must be >= 1, got {args.curves}")
    mandrel = YMandrel()
    paths = layup(mandrel, tuple(args.branches), args.curves, args.delta, args.spacing)
    args.output.mkdir(parents=True, exist_ok=True)
    csv_path = args.output / "paths.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        for k, p in enumerate(paths):
            data = np.column_stack([p.s, p.branch, p.point, p.normal, p.tangent, p.roller_origin])
            for row in data:
                head = [k, repr(p.offset), repr(p.stage_angle), repr(float(row[0])), int(row[1])]
                w.writerow(head + [repr(float(v)) for v in row[2:]])
    png = plot_paths(args.output / "paths.png", mandrel, paths)
    for k, p in enumerate(paths):
        print(
            f"curve {k}: offset {p.offset * 1e3:.1f} mm, stage {np.degrees(p.stage_angle):+.3f} "
            f"deg, {len(p.s)} samples over {p.s[-1]:.4f} m, bridge {p.bridge * 1e3:.2f} mm"
        )
    print(f"paths: {csv_path}\nplot: {png}")
    return 0
