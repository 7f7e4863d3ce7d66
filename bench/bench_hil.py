"""HIL link benchmark (not a test): codec costs, round trip and a sustained pose stream.

    python bench/bench_hil.py                 # full run: 60 s pose stream
    python bench/bench_hil.py --duration 10   # a shorter stream

1. Codec cost per pose: struct fast path against cantools (DBC), encode and decode.
2. Round trip Zenoh -> CAN -> ECU -> CAN -> Zenoh, three processes on loopback (bridge, ECU,
   python-can-remote hub; this process is the simulation side). The ECU runs in lockstep mode,
   so it answers each command at once: the number is the link's latency, not the 1 ms step.
3. A 500 Hz 6D pose stream through the bridge for --duration seconds, both directions at once:
   simulation -> Zenoh -> bridge -> CAN FD (pose_fd, read back on the hub) and
   CAN (classical, 4 frames a pose) -> bridge -> Zenoh. Lost = sent - received, by sequence.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import threading
import time
import timeit
from pathlib import Path

import can
import yaml

from cosim.hil import codecs as c
from cosim.hil.client import DriveClient
from cosim.hil.codecs import Sample
from cosim.hil.dbc import DbcCodec
from cosim.hil.launch import HilProcesses
from cosim.hil.zenoh_io import from_wire, open_session, stream_publisher, to_wire
from cosim.links import wire

ROOT = Path(__file__).resolve().parent.parent
POSE = (0.1, -0.2, 0.3, 0.01, -0.02, 0.03)


def codec_costs() -> None:
    dbc = DbcCodec()
    fd = c.pack_pose_fd(1, 2, POSE)
    parts = c.pack_pose_classic(1, POSE)

    def classic_fast():
        asm = c.PoseAssembler()
        for i, f in enumerate(parts):
            asm.feed(i, f)

    def classic_dbc():
        for i in range(3):
            dbc.unpack_pose_part(i, parts[i])

    rows = [
        (
            "pose_fd encode",
            lambda: c.pack_pose_fd(1, 2, POSE),
            lambda: dbc.pack_pose_fd(1, 2, POSE),
        ),
        ("pose_fd decode", lambda: c.unpack_pose_fd(fd), lambda: dbc.unpack_pose_fd(fd)),
        (
            "pose_classic encode",
            lambda: c.pack_pose_classic(1, POSE),
            lambda: dbc.pack_pose_classic(1, POSE),
        ),
        ("pose_classic decode", classic_fast, classic_dbc),
    ]
    print("codec cost per pose (best of 5 x 2000):")
    print(f"  {'':22s} {'struct':>10s} {'cantools':>10s}")
    for name, fast, slow in rows:
        a = min(timeit.repeat(fast, number=2000, repeat=5)) / 2000 * 1e6
        b = min(timeit.repeat(slow, number=2000, repeat=5)) / 2000 * 1e6
        print(f"  {name:22s} {a:8.2f} us {b:8.2f} us")


def cell(folder: Path, pose_routes: bool) -> HilProcesses:
    """Hub, bridge and ECU (lockstep: it answers each command at once), not yet started."""
    bridge = yaml.safe_load((ROOT / "scenarios/hil/bridge_remote.yaml").read_text())
    if pose_routes:
        bridge["routes"]["pose_out"] = {
            "key": "bench/pose_out",
            "can_id": 0x100,
            "direction": "to_can",
            "codec": "pose_fd",
            "period": "2 ms",
            "timeout": "1 s",
        }
        bridge["routes"]["pose_in"] = {
            "key": "bench/pose_in",
            "can_id": 0x110,
            "direction": "from_can",
            "codec": "pose_classic",
            "period": "2 ms",
            "timeout": "1 s",
        }
    ecu = yaml.safe_load((ROOT / "scenarios/hil/ecu_stage.yaml").read_text())
    return HilProcesses(folder, bridge, {**ecu, "mode": "lockstep"})


def round_trip(cell: HilProcesses, n: int) -> None:
    session = open_session([], [cell.endpoint])
    client = DriveClient(
        session,
        "afp-cosim/hil/stage/command",
        "afp-cosim/hil/stage/position",
        "afp-cosim/hil/stage/status",
    )
    try:
        client.wait_status("ok", 30)
        rtt = []
        for k in range(n):
            t = time.perf_counter_ns()
            client.send(0.1 * math.sin(k * 1e-3))
            client.wait_feedback(k + 1, timeout=5)
            rtt.append((time.perf_counter_ns() - t) / 1e3)
            time.sleep(0.001)
        rtt.sort()
        p50, p99 = rtt[len(rtt) // 2], rtt[int(len(rtt) * 0.99)]
        print(f"round trip Zenoh -> CAN -> ECU -> CAN -> Zenoh, {n} commands, 3 processes:")
        print(
            f"  p50 {p50:.0f} us  p99 {p99:.0f} us  max {rtt[-1]:.0f} us  "
            f"(target p50 <= 1000 us: {'met' if p50 <= 1000 else 'NOT met'})"
        )
    finally:
        client.close()
        session.close()


def pose_stream(cell: HilProcesses, seconds: float, rate: float = 500.0) -> None:
    session = open_session([], [cell.endpoint])
    out_pub = stream_publisher(session, "bench/pose_out")
    got_in: list[int] = []
    dec = wire.Decoder()

    def on_in(s):
        sample = from_wire(dec, s.payload.to_bytes(), "bench/pose_in", 6)
        if sample is not None:
            got_in.append(sample.seq)

    sub = session.declare_subscriber("bench/pose_in", on_in)
    can_rx = can.Bus(**cell.bus)
    can_tx = can.Bus(**cell.bus)
    got_out: list[int] = []
    bad_out = 0
    stop = threading.Event()

    def read_can():
        nonlocal bad_out
        while not stop.is_set():
            m = can_rx.recv(0.05)
            if m is not None and m.arbitration_id == 0x100:
                try:
                    got_out.append(c.unpack_pose_fd(bytes(m.data)).seq)
                except Exception:
                    bad_out += 1

    reader = threading.Thread(target=read_can)
    reader.start()
    try:
        deadline = time.monotonic() + 20
        while not out_pub.matching_status.matching:  # the bridge's subscriber is declared
            if time.monotonic() > deadline:
                raise RuntimeError("the bridge never subscribed to bench/pose_out")
            time.sleep(0.05)
        time.sleep(0.5)  # and the bridge's publisher has found this subscriber
        n = int(seconds * rate)
        t0 = time.monotonic_ns()
        late = 0
        for k in range(1, n + 1):
            out_pub.put(to_wire(Sample(k, k * 2_000_000, POSE)))
            for i, f in enumerate(c.pack_pose_classic(k, POSE)):
                can_tx.send(can.Message(arbitration_id=0x110 + i, data=f, is_extended_id=False))
            wait = (t0 + k * 1e9 / rate - time.monotonic_ns()) / 1e9
            if wait > 0:
                time.sleep(wait)
            elif wait < -0.01:
                late += 1
        elapsed = (time.monotonic_ns() - t0) / 1e9
        time.sleep(1.0)  # the tail of the stream arrives
    finally:
        stop.set()
        reader.join()
        sub.undeclare()
        out_pub.undeclare()
        session.close()
        can_rx.shutdown()
        can_tx.shutdown()
    st = json.loads(cell.stats_path.read_text()) if cell.stats_path.exists() else {}
    print(
        f"pose stream {rate:g} Hz for {seconds:g} s ({n} poses each way, sent in "
        f"{elapsed:.1f} s, {late} sends > 10 ms late):"
    )
    seq = sorted(set(got_out))
    print(
        f"  Zenoh -> bridge -> CAN FD 64 B:      received {len(got_out)}, lost "
        f"{n - len(seq)}, duplicates {len(got_out) - len(seq)}, bad {bad_out}"
    )
    seq_in = sorted(set(got_in))
    print(
        f"  CAN classic 4 frames -> bridge -> Zenoh: received {len(got_in)}, lost "
        f"{n - len(seq_in)}, duplicates {len(got_in) - len(seq_in)}"
    )
    if st:
        print("  bridge statistics: pose_out", json.dumps(st["routes"]["pose_out"]))
        print("                     pose_in ", json.dumps(st["routes"]["pose_in"]))
        print("                     bus     ", json.dumps(st["bus"]))
        hb = st["heartbeat"]
        print(
            f"  ECU heartbeat: lost {hb['lost_events']} times (a loaded machine), "
            f"recovered {hb['recovered_events']}"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0, help="pose stream seconds (60)")
    ap.add_argument("--round-trips", type=int, default=2000)
    args = ap.parse_args()
    codec_costs()
    with tempfile.TemporaryDirectory() as tmp:
        with cell(Path(tmp), pose_routes=True) as procs:
            round_trip(procs, args.round_trips)
            pose_stream(procs, args.duration)
    return 0


if __name__ == "__main__":
    sys.exit(main())
