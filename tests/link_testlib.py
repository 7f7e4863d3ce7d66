"""Helpers for tests that run partitions as real processes linked by Zenoh on loopback."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]


def free_port() -> int:
    """A TCP port free right now on 127.0.0.1 (each test its own: parallel runs do not clash)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def on_port(tmp: Path, scenario: Path, port: int, **extra) -> Path:
    """A scenario extending `scenario` whose link uses `port` (listener: the last partition)."""
    data = yaml.safe_load(scenario.read_text())
    parts = list(data["partitions"]) if "partitions" in data else list(extra["partitions"])
    listen, *connect = parts[::-1]
    zenoh = {
        "listen": {listen: [f"tcp/127.0.0.1:{port}"]},
        "connect": {p: [f"tcp/127.0.0.1:{port}"] for p in connect},
        "lease": "1 s",
        "wait": "30 s",
    }
    over = {"extends": str(scenario), "link": {"zenoh": zenoh}, **extra}
    path = tmp / f"{scenario.stem}_{port}.yaml"
    path.write_text(yaml.safe_dump(over))
    return path


def cosim(*args: str, **kw) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen(
        [sys.executable, "-m", "cosim.cli", *args],
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        **kw,
    )


def finish(procs: list[subprocess.Popen], timeout: float) -> list[str]:
    """Wait for every process (bounded), then kill what is left; their outputs."""
    deadline = time.monotonic() + timeout
    outs = []
    try:
        for p in procs:
            try:
                out, _ = p.communicate(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                p.kill()
                out, _ = p.communicate()
            outs.append(out)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    return outs


def run_split(scenario: Path, folder: Path, parts: list[str], *args: str, timeout: float = 120):
    """Every partition as its own `cosim run --part` process; (return codes, outputs)."""
    procs = []
    try:
        for part in parts:
            procs.append(
                cosim(
                    "run",
                    str(scenario),
                    "--part",
                    part,
                    "-o",
                    str(folder),
                    "-q",
                    "--allow-path",
                    str(ROOT / "scenarios"),
                    *args,
                )  # on_port extends them
            )
        outs = finish(procs, timeout)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    return [p.returncode for p in procs], outs
