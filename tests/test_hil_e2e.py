"""End to end on one machine, as separate processes on loopback:

    this test (simulation side) --zenoh tcp/127.0.0.1--> cosim bridge --CAN--> cosim ecu-sim
                                                              |                     |
                                 python -m can_remote (hub on 127.0.0.1, virtual bus)

The stage tracks its command; corrupt frames injected on the bus are counted and never reach
the simulation; killing the ECU is detected within 3 heartbeat periods, the bridge sends the
hold command and reports the cause; a restarted ECU is picked up again. Every wait is bounded
and every child is killed in `finally`.
"""

from __future__ import annotations

import json
import math
import threading
import time

import can
import pytest
from hil_testlib import COMMAND, HANG_S, POSITION, STATUS, example, wait_until

from cosim.hil import codecs as c
from cosim.hil.client import DriveClient
from cosim.hil.drive import Drive, DriveParams
from cosim.hil.errors import HilError
from cosim.hil.launch import HilProcesses
from cosim.hil.zenoh_io import open_session

HB_PERIOD = 0.25  # lost after 625 ms: a loaded machine (load 8 on 2 cores) stalls a process
# for a good part of 100 ms; the loss must still be detected within 3 periods (750 ms)


@pytest.fixture
def cell(tmp_path):
    """Hub, bridge and ECU processes (cosim.hil.launch); yields the launcher."""
    bridge = example("bridge_remote.yaml", stats_period="100 ms")
    bridge["heartbeat"]["period"] = f"{HB_PERIOD * 1e3:g} ms"
    bridge["routes"] = {k: {**r, "timeout": "1 s"} for k, r in bridge["routes"].items()}
    ecu = example("ecu_stage.yaml", heartbeat_period=f"{HB_PERIOD * 1e3:g} ms", watchdog="1 s")
    procs = HilProcesses(tmp_path, bridge, ecu)
    try:
        procs.start()
        yield procs
    finally:
        procs.close()
        print(procs.log_tail())


def stats(cell: HilProcesses) -> dict:
    def read():
        try:
            return json.loads(cell.stats_path.read_text())
        except (OSError, ValueError):
            return None

    return wait_until(read, HANG_S, "the bridge's statistics file")


def reference(t: float) -> float:
    return 0.5 * math.sin(2 * math.pi * 0.25 * t)


class Simulation:
    """The simulation side: publishes the sinusoid at 500 Hz from a thread, all test long."""

    def __init__(self, client: DriveClient):
        self.client = client
        self.t0 = time.monotonic_ns()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run)
        self._thread.start()

    def _run(self):
        k = 0
        while not self._stop.is_set():
            now = time.monotonic_ns()
            self.client.send(reference((now - self.t0) / 1e9), t_ns=now - self.t0)
            k += 1
            self._stop.wait(max(0.0, (self.t0 + k * 2_000_000 - time.monotonic_ns()) / 1e9))

    def feedback(self, since: float) -> list[tuple[float, float]]:
        """(time, measured position) of the feedback received after `since` seconds."""
        fb = list(self.client.feedback)
        return [(t, s.values[0]) for t, s in (((t - self.t0) / 1e9, s) for t, s in fb) if t > since]

    def close(self):
        self._stop.set()
        self._thread.join(timeout=HANG_S)


def test_stage_behind_the_bus_tracks_and_survives_faults(cell):
    session = open_session([], [cell.endpoint])
    client = DriveClient(session, COMMAND, POSITION, STATUS)
    probe = simulation = None
    try:
        client.wait_status("ok", HANG_S)
        # 1. tracking, compared with the same drive simulated on the same time base: the
        #    feedback of the second second of wall time, however long a loaded machine takes
        simulation = Simulation(client)
        wait_until(lambda: simulation.feedback(2.0), HANG_S, "2 s of feedback", poll=0.05)
        drive, sim = Drive(DriveParams()), []
        for k in range(2001):
            sim.append(drive.step(1e-3, c.MODE_POSITION, reference(k * 1e-3))[0])
        late = [(t, q) for t, q in simulation.feedback(1.0) if t < 2.0]
        assert len(late) > 300, len(late)
        rms_model = math.sqrt(sum((q - sim[int(t * 1e3)]) ** 2 for t, q in late) / len(late))
        rms_ref = math.sqrt(sum((q - reference(t)) ** 2 for t, q in late) / len(late))
        assert rms_model < 0.05, rms_model  # timing jitter of three processes on loopback
        assert rms_ref < 0.1, rms_ref  # the PID's lag; the sinusoid itself has RMS 0.35

        # 2. corrupt frames from a fourth node on the hub: counted, never delivered
        probe = can.Bus(**cell.bus)
        seen = wait_until(lambda: probe.recv(0.1), HANG_S, "a feedback frame", poll=0)
        while seen.arbitration_id != 0x181:
            seen = probe.recv(1.0)
        bad = bytearray(c.pack_feedback(1, 0, 99.0))
        bad[6] ^= 0x55
        replay = c.pack_feedback(seen.data[0], 0, 98.0)  # valid CRC, an old counter
        for can_id, data in [
            (0x181, bytes(bad)),
            (0x181, replay),
            (0x181, bytes(7)),
            (0x355, c.pack_feedback(1, 0, 97.0)),
        ]:
            probe.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
        n0 = len(client.feedback)
        wait_until(lambda: len(client.feedback) > n0 + 20, HANG_S, "feedback after the injection")
        assert all(abs(s.values[0]) < 10 for _, s in client.feedback)
        st = wait_until(
            lambda: (s := stats(cell))["bus"]["unknown_id"] >= 1 and s,
            HANG_S,
            "the injected frames in the statistics",
        )
        rejected = st["routes"]["stage_position"]["rejected"]
        assert rejected.get("crc") == 1 and rejected.get("counter", 0) >= 1, rejected
        assert rejected.get("dlc") == 1, rejected

        # 3. kill the ECU: loss detected within 3 heartbeat periods, hold sent, cause reported
        assert cell.ecu is not None
        cell.ecu.kill()
        cell.ecu.wait(timeout=HANG_S)
        client.wait_status("safe", HANG_S, cause="heartbeat lost")
        with pytest.raises(HilError, match="heartbeat lost"):
            client.check()
        st = wait_until(
            lambda: (s := stats(cell))["routes"]["stage_command"]["safe_sent"] > 0 and s,
            HANG_S,
            "safe values in the statistics",
        )
        assert st["heartbeat"]["detect_ms"][-1] <= 3 * HB_PERIOD * 1e3, st["heartbeat"]

        # 4. a restarted ECU is picked up again: status ok, feedback flows
        client.statuses.clear()
        cell.start_ecu()
        client.wait_status("ok", HANG_S)
        n1 = len(client.feedback)
        wait_until(lambda: len(client.feedback) > n1 + 50, HANG_S, "feedback of the new ECU")
        wait_until(
            lambda: stats(cell)["heartbeat"]["recovered_events"] >= 1,
            HANG_S,
            "the recovery in the statistics (written every 100 ms)",
        )
    finally:
        if simulation is not None:
            simulation.close()
        if probe is not None:
            probe.shutdown()
        client.close()
        session.close()
