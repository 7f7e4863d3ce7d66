"""pbvs_split over Zenoh on loopback against one process (not a test; prints numbers).

    python bench/bench_split.py [--stop 5s] [--trigger-stop 10s]

1. The same run of scenarios/pbvs_split.yaml in one process and as two processes (`--spawn`):
   wall time of the run in each (the manifests' wall_time_s, start-up excluded) and their
   ratio (target <= 1.2), messages and bytes per simulated second, and that the two CSVs are
   byte-identical.
2. Trigger latency in --realtime: an event raised on the 29 Hz grid on one computer and read
   by a table on the other; the wall-clock time from the sample's production to its arrival
   on the reader's side, p50/p99 over every crossing of the trigger's key (target p99 < 2 ms).
"""

from __future__ import annotations

import argparse
import json
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
COSIM = [sys.executable, "-m", "cosim.cli"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def on_port(tmp: Path, base: Path, parts: list[str], port: int) -> Path:
    listen, *connect = parts[::-1]
    zenoh = {
        "listen": {listen: [f"tcp/127.0.0.1:{port}"]},
        "connect": {p: [f"tcp/127.0.0.1:{port}"] for p in connect},
    }
    path = tmp / f"{base.stem}_bench.yaml"
    path.write_text(yaml.safe_dump({"extends": str(base), "link": {"zenoh": zenoh}}))
    return path


def run(*args: str) -> float:
    t0 = time.perf_counter()
    subprocess.run([*COSIM, *args], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def split_vs_one(tmp: Path, stop: str) -> None:
    base = ROOT / "scenarios" / "pbvs_split.yaml"
    scenario = on_port(tmp, base, ["computer1", "computer2"], free_port())
    one, split = tmp / "one", tmp / "split"
    run("run", str(base), "--stop", stop, "-q", "-o", str(one))
    run("run", str(scenario), "--stop", stop, "-q", "--spawn", "-o", str(split))
    m1 = json.loads((one / "manifest.json").read_text())
    m2 = json.loads((split / "manifest.json").read_text())
    sim = m1["stop_s"] - m1["start_s"]
    parts = m2["partitions_run"]
    wall_split = max(p["wall_time_s"] for p in parts.values())
    same = (one / "timeseries.csv").read_bytes() == (split / "timeseries.csv").read_bytes()
    print(f"pbvs_split, {sim:g} s simulated")
    print(f"  one process       {m1['wall_time_s']:8.2f} s wall")
    for name, p in parts.items():
        print(
            f"  {name:17s} {p['wall_time_s']:8.2f} s wall  {p['messages_sent'] / sim:7.1f} msg/s "
            f"{p['bytes_sent'] / sim:9.0f} B/s (simulated)  link p50 {p['latency']['p50_ms']:.3f} "
            f"ms p99 {p['latency']['p99_ms']:.3f} ms"
        )
    print(f"  wall-time ratio split / one process: {wall_split / m1['wall_time_s']:.3f}")
    print(f"  timeseries.csv byte-identical: {same}")


TRIGGER = """
name: trigger_bench
time: {start: 0 s, stop: 10 s, step: 1 ms}
units:
  sine: {kind: sinusoid, period: 1 ms, parameters: {omega: 0.5}}
  tab: {kind: table, period: 1 ms, options: {file: ramp.csv, start_input: true}}
events:
  go: {when: "sine.y >= 0.9", period: 34.483 ms}
connections: [go.raised -> tab.start]
partitions: {computer1: [sine, go], computer2: [tab]}
record: {period: 34.483 ms}
"""


def trigger_latency(tmp: Path, stop: str) -> None:
    (tmp / "ramp.csv").write_text("t,a\n0,0\n1,1\n")
    (tmp / "trigger.yaml").write_text(TRIGGER)
    scenario = on_port(tmp, tmp / "trigger.yaml", ["computer1", "computer2"], free_port())
    folder = tmp / "trigger"
    run("run", str(scenario), "--stop", stop, "--realtime", "-q", "--spawn", "-o", str(folder))
    m = json.loads((folder / "computer2" / "manifest.json").read_text())
    lat = m["link"]["latency_by_unit"]["go"]
    events = json.loads((folder / "manifest.json").read_text()).get("events")
    print(f"trigger in --realtime, {stop} simulated: raised at {events}")
    print(
        f"  trigger key samples {lat['n']}: latency p50 {lat['p50_ms']:.3f} ms, "
        f"p99 {lat['p99_ms']:.3f} ms (target p99 < 2 ms)"
    )
    pace = m.get("realtime", {})
    print(f"  computer2 pacing: {pace.get('overruns')} overruns of {pace.get('instants')} instants")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--stop", default="5 s", help="simulated time of the pbvs_split runs")
    p.add_argument("--trigger-stop", default="10 s", help="simulated time of the trigger run")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        split_vs_one(Path(tmp), args.stop)
        trigger_latency(Path(tmp), args.trigger_stop)


if __name__ == "__main__":
    main()
