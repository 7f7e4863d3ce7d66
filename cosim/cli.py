"""The `cosim` command line: one table of verbs, one function per verb.

A verb is a `Verb` entry in VERBS: its name, help, a function adding its arguments and a
handler returning the exit code. Adding a verb is adding one entry; adding a run flag is one
line in `_run_arguments` (read by `_run` and the functions it calls).

Exit codes: 0 ok; 1 the scenario or the run failed (one line says why); 2 a usage mistake
(one line); 130 interrupted by SIGINT, 143 interrupted by SIGTERM or SIGHUP (a run a model
asked to end early, `terminated`, is a normal end: 0). The CLI catches only the
toolkit's own errors (CosimError); anything else is a bug and shows its traceback.
`--debug` shows the traceback of the toolkit's errors too.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NoReturn

from cosim.errors import CosimError, RunStopped, ScenarioError, UsageError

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

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
EXIT_SIGNAL = {"SIGINT": 130, "SIGTERM": 143, "SIGHUP": 143}


@dataclass(frozen=True)
class Verb:
    """One sub-command: `arguments(parser)` declares its flags, `handler(args)` runs it."""

    name: str
    help: str
    arguments: Callable[[argparse.ArgumentParser], None]
    handler: Callable[[argparse.Namespace], int]
    description: str = ""
    epilog: str = ""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line usage errors (exit code 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"error: {message} (see {self.prog} --help)\n")


def _allow_path_argument(p: argparse.ArgumentParser) -> None:
    """Files a scenario reads stay in its folder tree unless allowed (SECURITY.md)."""
    p.add_argument(
        "--allow-path",
        action="append",
        default=[],
        type=Path,
        metavar="DIR",
        help="also let the scenario read files (extends, FMUs, tables) in DIR",
    )


# -- run ------------------------------------------------------------------------------------
def _run_arguments(r: argparse.ArgumentParser) -> None:
    r.add_argument("scenario", type=Path, help="scenario YAML file")
    _allow_path_argument(r)
    r.add_argument("-o", "--output", type=Path, help="results folder (default results/<name>)")
    r.add_argument("--stop", help="override the stop time, e.g. '2 s'")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    r.add_argument("--variant", help="of a comparison scenario, run only this variant")
    r.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="of a comparison scenario, run N variants at once in processes of their own "
        "(default: the number of cores; the results are the same as one at a time)",
    )
    r.add_argument(
        "--format",
        choices=("csv", "npy"),
        help="results time series: timeseries.csv or timeseries.npy (default: the scenario's "
        "record.format, csv)",
    )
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


def _stop_ns(text: str | None, start_ns: int) -> int | None:
    """--stop as nanoseconds after the start; UsageError for anything else."""
    from cosim.time import format_ns, parse_duration

    if text is None:
        return None
    try:
        stop = parse_duration(text)
    except (ValueError, OverflowError) as e:
        raise UsageError(f"--stop: {e}") from None
    if stop <= start_ns:
        raise UsageError(
            f"--stop: must be after the start time ({format_ns(start_ns)}), got {text!r}"
        )
    return stop


def _run(args: argparse.Namespace) -> int:
    from cosim.compare import slug
    from cosim.results_folder import child
    from cosim.run import run_plan
    from cosim.scenario.apply import plan_scenario

    if args.realtime is not None and not args.realtime > 0:
        raise UsageError(f"--realtime: FACTOR must be > 0, got {args.realtime:g}")
    if args.jobs is not None and args.jobs < 1:
        raise UsageError(f"--jobs: N must be >= 1, got {args.jobs}")
    plan = plan_scenario(args.scenario, args.allow_path)
    stop = _stop_ns(args.stop, plan.scenario.time.start)
    folder = args.output or child(Path("results"), plan.scenario.name)
    if args.part or args.spawn or args.merge:
        from cosim.links.runner import run_cli

        return run_cli(plan, folder, args)
    if plan.variants and args.variant is None:
        jobs = args.jobs if args.jobs is not None else (os.cpu_count() or 1)
        return _compare(plan, folder, not args.quiet, stop, args.format, jobs)
    if args.variant is not None:
        if args.variant not in plan.variants:
            known = ", ".join(plan.variants) or "none (no compare section)"
            raise UsageError(f"--variant: no variant {args.variant!r}; variants: {known}")
        plan, folder = plan.variants[args.variant], folder / slug(args.variant)
    result = run_plan(plan, folder, not args.quiet, stop, args.realtime, fmt=args.format)
    print(f"results: {result.folder}/")
    if result.terminated_by is not None:
        by = result.terminated_by
        print(f"terminated at t = {by['time_s']:g} s by {by['unit']}: {by['reason']}")
        for line in result.skipped:
            print(f"note: {line}")
    if result.overruns is not None:
        o = result.overruns
        print(
            f"real-time pacing x{args.realtime:g}: {o['overruns']} overruns of {o['instants']} "
            f"instants, worst {o['worst_lateness_s'] * 1e3:.2f} ms late"
        )
    print(
        f"simulated {result.sim_s:g} s in {result.wall_s:.2f} s "
        f"({result.real_time_factor:.1f}x real time); setup {result.setup_s:.2f} s "
        "(FMU builds, unit start)"
    )
    md = result.folder / "metrics.md"
    if md.exists():
        print(md.read_text().rstrip())
    for png in result.plots:
        print(f"plot: {png}")
    return EXIT_OK


def _compare(
    plan, folder: Path, progress: bool, stop: int | None, fmt: str | None, jobs: int
) -> int:
    from cosim.compare import run_comparison

    try:
        results = run_comparison(plan, folder, progress, stop, fmt=fmt, jobs=jobs)
    except CosimError:
        # a variant failed: the others' tables are written (the folder was swapped in fresh,
        # so comparison.md is this run's), shown before the error line
        if (folder / "comparison.md").exists():
            print((folder / "comparison.md").read_text().rstrip())
        raise
    for name, r in results.items():
        print(f"{name}: {r.folder}/ ({r.real_time_factor:.1f}x real time)")
    print((folder / "comparison.md").read_text().rstrip())
    return EXIT_OK


# -- validate -------------------------------------------------------------------------------
def _validate_arguments(v: argparse.ArgumentParser) -> None:
    v.add_argument("scenarios", type=Path, nargs="+", help="scenario YAML file(s)")
    _allow_path_argument(v)


def _validate(args: argparse.Namespace) -> int:
    """The run's own pre-flight (cosim.run.preflight) without running."""
    from cosim.run import preflight
    from cosim.scenario.apply import plan_scenario

    failed = 0
    for path in args.scenarios:
        try:
            plan = plan_scenario(path, args.allow_path)
            preflight(plan)
        except ScenarioError as e:
            failed += 1
            print(f"{path}: INVALID\n{e}", file=sys.stderr)
            continue
        n_units, n_conn = len(plan.system.units), len(plan.system.connections)
        extra = f", {len(plan.variants)} variants" if plan.variants else ""
        print(f"{path}: ok ({n_units} units, {n_conn} connections{extra})")
    return EXIT_FAILED if failed else EXIT_OK


# -- export, list, describe -----------------------------------------------------------------
def _export_arguments(e: argparse.ArgumentParser) -> None:
    e.add_argument("controller", help="registry name, e.g. smc")
    e.add_argument("--fmi", type=int, choices=(2, 3), default=2, help="FMI version (default 2)")
    e.add_argument("-o", "--output", type=Path, default=Path("."), help="output folder")


def _export(args: argparse.Namespace) -> int:
    from controllers import registry
    from fmus.build import build_fmu

    if args.controller not in registry.names():
        known = ", ".join(registry.names())
        raise UsageError(f"no controller named {args.controller!r}; controllers: {known}")
    step = registry.factory(args.controller)()
    args.output.mkdir(parents=True, exist_ok=True)
    path = build_fmu(step, args.fmi, out_dir=args.output)
    print(f"{path}  (FMI {args.fmi}.0 co-simulation, {step.n_u} inputs, {step.n_y} outputs)")
    return EXIT_OK


def _list(args: argparse.Namespace) -> int:
    from controllers import registry
    from cosim.units.kinds import KINDS, NO_KINDS

    print("controllers (cosim export NAME; scenario kind: controller):")
    available = registry.available()
    for name in registry.names():
        note = "" if name in available else "  (not available in this install)"
        print(f"  {name}{note}")
    print("unit kinds (scenario units.<name>.kind):")
    for name, kind in KINDS.items():
        print(f"  {name:15s} {kind.summary}")
    if not KINDS:
        print(f"  none: {NO_KINDS}")
    return EXIT_OK


def _describe_arguments(d: argparse.ArgumentParser) -> None:
    d.add_argument("name", help="unit kind, controller name (see cosim list) or an .fmu file")
    d.add_argument(
        "--option",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="constructor option of a kind (or build option of a controller); YAML value",
    )


def _describe(args: argparse.Namespace) -> int:
    import yaml

    from cosim.describe import describe_fmu, describe_name, format_description

    if args.name.endswith(".fmu"):
        path = Path(args.name)
        if not path.is_file():
            raise UsageError(f"describe: FMU file not found: {args.name}")
        print(describe_fmu(path))
        return EXIT_OK

    options = {}
    for item in args.option:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise UsageError(f"--option expects KEY=VALUE, got {item!r}")
        try:
            options[key] = yaml.safe_load(value)
        except yaml.YAMLError:
            raise UsageError(f"--option {key}: not a YAML value: {value!r}") from None
    try:
        described = describe_name(args.name, options)
    except ScenarioError as e:  # options a kind needs, or ones it refuses: a usage matter
        where = f"units.{args.name}."
        said = "; ".join(f"{p.path.removeprefix(where)}: {p.message}" for p in e.problems)
        raise UsageError(
            f"describe {args.name}: {said} (give options with --option KEY=VALUE)"
        ) from None
    except CosimError:
        raise
    except (ValueError, TypeError, OSError) as e:  # a kind that needs options to be built
        raise UsageError(
            f"{args.name} cannot be described with these options: {e} (give them with --option)"
        ) from None
    print(format_description(*described))
    return EXIT_OK


def _no_arguments(p: argparse.ArgumentParser) -> None:
    pass


VERBS: list[Verb] = [
    Verb(
        "run",
        "run a scenario and write its results folder",
        _run_arguments,
        _run,
        "Run a scenario: time series (CSV), manifest, metrics and plots. The results folder is "
        "fresh per run; the one it replaces is kept as <folder>.prev.",
        "example:\n  cosim run scenarios/serial_smc.yaml -o results/serial_smc",
    ),
    Verb(
        "validate",
        "check scenarios without running them",
        _validate_arguments,
        _validate,
        "Check scenarios as `cosim run` does before running: schema, units, ports, sizes, loops, "
        "stop time, metrics and plots. Exit 1 on problems.",
        "example:\n  cosim validate scenarios/serial_smc.yaml",
    ),
    Verb(
        "export",
        "export a controller as a standalone co-simulation FMU",
        _export_arguments,
        _export,
        "Build a controller (see `cosim list`) as an FMI co-simulation FMU "
        "that other tools load without Python.",
        "examples:\n  cosim export smc --fmi 2 -o out/\n  cosim export akf --fmi 3 -o out/",
    ),
    Verb("list", "list controllers and unit kinds", _no_arguments, _list),
    Verb(
        "describe",
        "ports and parameters of a unit kind, a controller or an FMU file",
        _describe_arguments,
        _describe,
        "Show the inputs, outputs and parameters (sizes, units, defaults) of a unit "
        "kind or a registry controller, as a scenario names them.",
        "examples:\n  cosim describe serial_robot\n  cosim describe smc\n"
        "  cosim describe sinusoid --option size=6\n  cosim describe path/to/model.fmu",
    ),
]


# Modules declaring verbs of their own: `add_parser(subparsers)` (or `add_parsers`) adds them,
# `HANDLERS` {verb: handler} (or `run` for a single verb) runs them; handlers return the exit
# code and raise CosimError subclasses for user mistakes.
PACKAGE_VERBS: list[str] = ["planning.cli", "cosim.hil.cli"]


def _parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="cosim",
        description="Co-simulation of the cooperative AFP robot cell: run scenario YAML files, "
        "export controllers as FMI co-simulation FMUs.",
        epilog=EXAMPLES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = p.add_subparsers(dest="verb", metavar="VERB", parser_class=_Parser)
    sub.required = True
    for verb in VERBS:
        v = sub.add_parser(
            verb.name,
            help=verb.help,
            description=verb.description or None,
            epilog=verb.epilog or None,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
        verb.arguments(v)
        v.add_argument(
            "--debug",
            action="store_true",
            default=argparse.SUPPRESS,
            help="show tracebacks of errors",
        )
        v.set_defaults(handler=verb.handler)
    for module in PACKAGE_VERBS:  # verbs another package declares itself
        known = set(sub.choices)
        handlers = _package_verbs(module, sub)
        for name, v in sub.choices.items():
            if name not in known:
                v.set_defaults(handler=handlers[name])
                v.add_argument("--debug", action="store_true", default=argparse.SUPPRESS)
    return p


def _package_verbs(module: str, sub: Any) -> dict[str, Callable[[argparse.Namespace], int]]:
    """Let `module` add its verbs to `sub`; its handlers by verb name."""
    import importlib

    mod = importlib.import_module(module)
    before = set(sub.choices)
    (getattr(mod, "add_parsers", None) or mod.add_parser)(sub)
    added = set(sub.choices) - before
    handlers = getattr(mod, "HANDLERS", None)
    return dict(handlers) if handlers is not None else dict.fromkeys(added, mod.run)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return args.handler(args)
    except RunStopped as e:
        if args.debug:
            raise
        print(f"{e}: the results written so far are in the results folder", file=sys.stderr)
        return EXIT_SIGNAL.get(e.signal_name, EXIT_FAILED)
    except UsageError as e:
        if args.debug:
            raise
        print(f"error: {e}", file=sys.stderr)
        return EXIT_USAGE
    except CosimError as e:
        if args.debug:
            raise
        print(f"error: {e}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        if args.debug:
            raise
        print("interrupted", file=sys.stderr)
        return EXIT_SIGNAL["SIGINT"]


if __name__ == "__main__":
    sys.exit(main())
