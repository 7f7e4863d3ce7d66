"""The simulation side of the HIL demo: command the stage through the bridge, report tracking.

    python -m cosim.hil.demo --connect tcp/127.0.0.1:7460 --seconds 5

Publishes a sinusoidal stage angle at 500 Hz on the bridge's command key, reads the measured
angle back, prints the tracking every half second and the RMS error at the end. Stops with the
bridge's cause (exit 1) when the bridge reports a safe state, as a simulation must.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from cosim.hil.client import DriveClient
from cosim.hil.errors import HilError
from cosim.hil.zenoh_io import open_session

KEYS = ("afp-cosim/hil/stage/command", "afp-cosim/hil/stage/position", "afp-cosim/hil/stage/status")


def reference(t: float, amplitude: float = 0.5, hz: float = 0.25) -> float:
    return amplitude * math.sin(2 * math.pi * hz * t)


def run_demo(client: DriveClient, seconds: float, rate: float = 500.0, out=print) -> float:
    """Track the sinusoid for `seconds`; the RMS error (rad) over the second half."""
    client.wait_ready(30)
    t0 = time.monotonic_ns()
    errors: list[float] = []
    next_print, k = 0.0, 0
    while (t := (time.monotonic_ns() - t0) / 1e9) < seconds:
        if t > 0.2:  # the first commands clear a stream the bridge found stale before
            client.check()
        client.send(reference(t), t_ns=int(t * 1e9))
        if client.feedback and t > seconds / 2:
            errors.append(client.feedback[-1][1].values[0] - reference(t))
        if t >= next_print:
            q = client.feedback[-1][1].values[0] if client.feedback else float("nan")
            out(f"t = {t:5.2f} s  command {reference(t):+.4f} rad  measured {q:+.4f} rad")
            next_print += 0.5
        k += 1
        time.sleep(max(0.0, (t0 + k * 1e9 / rate - time.monotonic_ns()) / 1e9))
    rms = math.sqrt(sum(e * e for e in errors) / max(1, len(errors)))
    out(
        f"{k} commands, {len(client.feedback)} measurements; RMS tracking error over the "
        f"second half {rms * 1e3:.2f} mrad"
    )
    return rms


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--connect", default="tcp/127.0.0.1:7460", help="the bridge's endpoint")
    ap.add_argument("--seconds", type=float, default=5.0)
    args = ap.parse_args(argv)
    session = open_session([], [args.connect])
    client = DriveClient(session, *KEYS)
    try:
        run_demo(client, args.seconds)
    except HilError as e:
        print(f"stopped: {e}", file=sys.stderr)
        return 1
    finally:
        client.close()
        session.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
