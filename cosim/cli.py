"""The `cosim` command line: run, validate, export, list."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cosim.errors import CosimError, ScenarioError
from cosim.hil import cli as hil_cli
from planning import cli as plan_cli

EXAMPLES = """examples:
  cosim run scenarios/serial_smc.yaml             run a scenario, results in results/serial_smc/
  cosim run scenarios/serial_smc.yaml --stop 2s   a shorter run of the same scenario
  cosim run scenarios/serial_smc.yaml --realtime  paced to the wall clock, overruns reported
  cosim validate scenarios/*.yaml                 check scenarios without running them
  cosim run scenarios/pbvs_case1.yaml             a comparison: every variant, then the tables
  cosim run scenarios/pbvs_split.yaml --spawn     every partition as its own process (Zenoh)
  cosim export smc --fmi 2 -o out/                standalone FMI 2.0 co-simulation FMU
  cosim export smc --fmi 3 -o out/                the same controller as FMI 3.0
  cosim list                                      controllers and unit kinds
  cosim describe serial_robot                     ports and parameters of a kind or controller
"""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="cosim",
        description="Co-simulation of the cooperative AFP robot cell: run scenario YAML files, "
        "export controllers as FMI co-simulation FMUs.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = p.add_subparsers(dest="verb", metavar="VERB")
    sub.required = True
    r = sub.add_parser(
        "run",
        help="run a scenario and write its results folder",
        description="Run a scenario: time series (CSV), manifest, metrics and plots.",
        epilog="example:\n  cosim run scenarios/serial_smc.yaml -o results/serial_smc",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    r.add_argument("scenario", type=Path, help="scenario YAML file")
    r.add_argument("-o", "--output", type=Path, help="results folder (default results/<name>)")
    r.add_argument("--stop", help="override the stop time, e.g. '2 s'")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    r.add_argument("--variant", help="of a comparison scenario, run only this variant")
    r.add_argument(
        "--realtime",
        nargs="?",
        const=1.0,
        type=float,
        metavar="FACTOR",
        help="pace to the wall clock (hardware in the loop); FACTOR 2 = twice real time",
    )
    split = r.add_mutually_exclusive_group()
    split.add_argument("--part", metavar="NAME", help="run one partition; peers over Zenoh")
    split.add_argument("--spawn", action="store_true", help="one local process per partition")
    split.add_argument("--merge", action="store_true", help="merge partition folders gathered")
    v = sub.add_parser(
        "validate",
        help="check scenarios without running them",
        description="Check scenarios: schema, units, ports, sizes, loops. Exit 1 on problems.",
        epilog="example:\n  cosim validate scenarios/serial_smc.yaml",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    v.add_argument("scenarios", type=Path, nargs="+", help="scenario YAML file(s)")
    e = sub.add_parser(
        "export",
        help="export a controller as a standalone co-simulation FMU",
        description="Build a controller (see `cosim list`) as an FMI co-simulation FMU "
        "that other tools load without Python.",
        epilog="examples:\n  cosim export smc --fmi 2 -o out/\n  cosim export akf --fmi 3 -o out/",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    e.add_argument("controller", help="registry name, e.g. smc")
    e.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    e.add_argument("-o", "--output", type=Path, default=Path("."), help="output folder")
    sub.add_parser("list", help="list controllers and unit kinds")
    d = sub.add_parser(
        "describe",
        help="ports and parameters of a unit kind or a controller",
        description="Show the inputs, outputs and parameters (sizes, units, defaults) of a unit "
        "kind or a registry controller, as a scenario names them.",
        epilog="examples:\n  cosim describe serial_robot\n  cosim describe smc\n"
        "  cosim describe sinusoid --option size=6",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    d.add_argument("name", help="unit kind or controller name (see cosim list)")
    plan_cli.add_parser(sub)
    d.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="constructor option of a kind (or build option of a controller); YAML value",
    )
    hil_cli.add_parsers(sub)  # bridge, ecu-sim: hardware in the loop
    return p


def _run(args: argparse.Namespace) -> int:
    from cosim.run import run_plan
    from cosim.scenario.apply import plan_scenario
    from cosim.time import parse_duration

    plan = plan_scenario(args.scenario)
    stop = parse_duration(args.stop) if args.stop else None
    folder = args.output or Path("results") / plan.scenario.name
    if args.part or args.spawn or args.merge:
        from cosim.links.runner import run_cli

        return run_cli(plan, folder, args)
    if plan.variants and args.variant is None:
        return _compare(plan, folder, not args.quiet, stop)
    if args.variant is not None:
        if args.variant not in plan.variants:
            known = ", ".join(plan.variants) or "none (no compare section)"
            raise KeyError(f"no variant {args.variant!r}; variants: {known}")
        from cosim.compare import slug

        plan, folder = plan.variants[args.variant], folder / slug(args.variant)
    result = run_plan(plan, folder, progress=not args.quiet, stop_ns=stop, realtime=args.realtime)
    print(f"results: {result.folder}/")
    if result.overruns is not None:
        o = result.overruns
        print(
            f"real-time pacing x{args.realtime:g}: {o['overruns']} overruns of {o['instants']} "
            f"instants, worst {o['worst_lateness_s'] * 1e3:.2f} ms late"
        )
    print(
        f"simulated {result.sim_s:g} s in {result.wall_s:.2f} s "
        f"({result.real_time_factor:.1f}x real time)"
    )
    md = result.folder / "metrics.md"
    if md.exists():
        print(md.read_text().rstrip())
    for png in result.plots:
        print(f"plot: {png}")
    return 0


def _compare(plan, folder: Path, progress: bool, stop: int | None) -> int:
    from cosim.compare import run_comparison

    results = run_comparison(plan, folder, progress=progress, stop_ns=stop)
    for name, r in results.items():
        print(f"{name}: {r.folder}/ ({r.real_time_factor:.1f}x real time)")
    print((folder / "comparison.md").read_text().rstrip())
    return 0


def _validate(args: argparse.Namespace) -> int:
    from cosim.scenario.apply import plan_scenario

    failed = 0
    for path in args.scenarios:
        try:
            plan = plan_scenario(path)
        except ScenarioError as e:
            failed += 1
            print(f"{path}: INVALID\n{e}", file=sys.stderr)
            continue
        n_units, n_conn = len(plan.system.units), len(plan.system.connections)
        extra = f", {len(plan.variants)} variants" if plan.variants else ""
        print(f"{path}: ok ({n_units} units, {n_conn} connections{extra})")
    return 1 if failed else 0


def _export(args: argparse.Namespace) -> int:
    from controllers import registry
    from fmus.build import build_fmu

    step = registry.factory(args.controller)()
    args.output.mkdir(parents=True, exist_ok=True)
    path = build_fmu(step, args.fmi, out_dir=args.output)
    print(f"{path}  (FMI {args.fmi}.0 co-simulation, {step.n_u} inputs, {step.n_y} outputs)")
    return 0


def _list(args: argparse.Namespace) -> int:
    from controllers import registry
    from cosim.units.kinds import KINDS

    print("controllers (cosim export NAME; scenario kind: controller):")
    available = registry.available()
    for name in registry.names():
        note = "" if name in available else "  (not available in this install)"
        print(f"  {name}{note}")
    print("unit kinds (scenario units.<name>.kind):")
    for name, kind in KINDS.items():
        print(f"  {name:15s} {kind.summary}")
    return 0


def _describe(args: argparse.Namespace) -> int:
    import yaml

    from cosim.describe import describe_name, format_description

    options = {}
    for item in args.option:
        key, eq, value = item.partition("=")
        if not eq:
            raise KeyError(f"--option expects KEY=VALUE, got {item!r}")
        options[key] = yaml.safe_load(value)
    print(format_description(*describe_name(args.name, options)))
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    verbs = {
        "run": _run,
        "validate": _validate,
        "export": _export,
        "list": _list,
        "describe": _describe,
        "plan": plan_cli.run,
        **hil_cli.HANDLERS,
    }
    try:
        return verbs[args.verb](args)
    except CosimError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except KeyError as e:
        print(f"error: {e.args[0]}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted: what was recorded so far stays in the results folder", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
