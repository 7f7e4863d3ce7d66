"""The hardware-in-the-loop verbs of `cosim`: `bridge` and `ecu-sim`.

`add_parsers(sub)` adds them to the main parser; each handler runs until SIGINT or SIGTERM,
then prints its statistics (and writes them as JSON with --stats).
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import threading
from pathlib import Path
from typing import Any

BRIDGE_EPILOG = """examples:
  cosim bridge scenarios/hil/bridge_remote.yaml                 run the gateway until Ctrl-C
  cosim bridge scenarios/hil/bridge_remote.yaml --check         only check the bridge file
  cosim bridge scenarios/hil/bridge_remote.yaml --stats s.json  statistics as JSON (each second)
"""
ECU_EPILOG = """examples:
  cosim ecu-sim scenarios/hil/ecu_stage.yaml                    the rotary stage's drive at 1 kHz
"""


def add_parsers(sub: Any) -> None:
    b = sub.add_parser(
        "bridge",
        help="gateway between Zenoh keys and a CAN bus (hardware in the loop)",
        description="Forward Zenoh samples to CAN frames and back, as a bridge file's routes "
        "say; heartbeats, stale and corrupt data counted, safe values on a lost link.",
        epilog=BRIDGE_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    b.add_argument("bridge", type=Path, help="bridge YAML file")
    b.add_argument("--check", action="store_true", help="check the file, open nothing")
    b.add_argument("--stats", type=Path, help="write statistics as JSON to this file")
    b.add_argument("-q", "--quiet", action="store_true", help="warnings only")
    e = sub.add_parser(
        "ecu-sim",
        help="simulated drive ECU on a CAN bus (dynamics + PID at 1 kHz)",
        description="A drive that speaks only CAN: commands in, measured position and "
        "heartbeats out.",
        epilog=ECU_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    e.add_argument("ecu", type=Path, help="ECU YAML file")
    e.add_argument("--stats", type=Path, help="write statistics as JSON to this file at exit")
    e.add_argument("-q", "--quiet", action="store_true", help="warnings only")


def _stop_event() -> threading.Event:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def _logging(quiet: bool) -> None:
    level = logging.WARNING if quiet else logging.INFO
    logging.basicConfig(level=level, format="%(asctime)s %(name)s %(levelname)s %(message)s")


def bridge(args: argparse.Namespace) -> int:
    from cosim.hil.bridge import Bridge
    from cosim.hil.config import load_bridge

    cfg = load_bridge(args.bridge)
    if args.check:
        print(f"{args.bridge}: ok ({len(cfg.routes)} routes, interface {cfg.can['interface']})")
        return 0
    _logging(args.quiet)
    stop = _stop_event()
    with Bridge(cfg, stats_path=args.stats) as br:
        print(f"bridge {cfg.name}: {len(cfg.routes)} routes; Ctrl-C to stop", flush=True)
        while not stop.wait(0.2):
            pass
    print(json.dumps(br.stats(), indent=1))
    return 0


def ecu_sim(args: argparse.Namespace) -> int:
    from cosim.hil.ecu import Ecu, load_ecu

    cfg = load_ecu(args.ecu)
    _logging(args.quiet)
    stop = _stop_event()
    print(
        f"ecu {cfg.name}: {cfg.mode}, step {int(cfg.period) / 1e6:g} ms; Ctrl-C to stop", flush=True
    )
    stats = Ecu(cfg).run(stop)
    text = json.dumps(stats, indent=1)
    if args.stats:
        args.stats.write_text(text)
    print(text)
    return 0


HANDLERS = {"bridge": bridge, "ecu-sim": ecu_sim}
