"""The simulated drive: its dynamics against the closed form, and the drive behind the CAN bus
(bridge + ECU in lockstep, python-can `virtual` bus, one process) against the same drive
simulated directly.

    DriveClient --zenoh--> Bridge --virtual CAN--> Ecu (lockstep: one 1 ms step per command)
        ^                    |                        |
        +------ feedback ----+<------- FEEDBACK ------+
"""

from __future__ import annotations

import math
import threading

import pytest
from hil_testlib import COMMAND, POSITION, STATUS, example, free_port, write_yaml

from cosim.hil import codecs as c
from cosim.hil.bridge import Bridge
from cosim.hil.client import DriveClient
from cosim.hil.config import load_bridge
from cosim.hil.drive import Drive, DriveParams
from cosim.hil.ecu import Ecu, load_ecu
from cosim.hil.zenoh_io import open_session


def test_torque_step_matches_the_closed_form():
    p = DriveParams(inertia=0.02, damping=0.1)
    d, tau, dt = Drive(p), 0.5, 0.001
    for _ in range(1500):
        d.step(dt, c.MODE_TORQUE, tau)
    t, a = 1.5, p.damping / p.inertia
    q = tau / p.damping * (t - (1 - math.exp(-a * t)) / a)
    w = tau / p.damping * (1 - math.exp(-a * t))
    assert d.q == pytest.approx(q, rel=1e-12)
    assert d.w == pytest.approx(w, rel=1e-12)


def test_pid_reaches_a_position_step_and_hold_keeps_it():
    d = Drive(DriveParams())
    for _ in range(20000):  # 20 s: the integral's slow pole is near -ki/kp = -0.5 1/s
        d.step(0.001, c.MODE_POSITION, 0.3)
    assert d.q == pytest.approx(0.3, abs=1e-6)  # integral action: no steady-state error
    for _ in range(500):
        d.step(0.001, c.MODE_HOLD, 0.0)
    assert d.q == pytest.approx(0.3, abs=1e-6)


def reference(t: float) -> float:
    return 0.5 * math.sin(2 * math.pi * 1.0 * t)


def test_lockstep_through_the_bus_equals_the_all_simulated_drive(tmp_path):
    """Same 1 ms steps, same commands: the only difference is the codec's quantisation
    (0.1 urad on the command and on the measured position, half a count each way), so the
    positions agree to 2e-7 rad."""
    port, channel = free_port(), f"lockstep-{free_port()}"
    bus_cfg = {"interface": "virtual", "channel": channel, "fd": True}
    b = example("bridge_remote.yaml", can=bus_cfg, zenoh={"listen": [f"tcp/127.0.0.1:{port}"]})
    # lockstep is not real time: the timeouts only have to cover the slowest step of a loaded
    # machine (a safe value in between would be a command the all-simulated run never saw)
    b["heartbeat"]["period"] = "200 ms"
    for route in b["routes"].values():
        route["timeout"] = "10 s"
    e = example("ecu_stage.yaml", can=bus_cfg, mode="lockstep", heartbeat_period="200 ms")
    bridge = Bridge(load_bridge(write_yaml(tmp_path / "bridge.yaml", b)))
    ecu_cfg = load_ecu(write_yaml(tmp_path / "ecu.yaml", e))
    stop = threading.Event()
    ecu_thread = threading.Thread(target=Ecu(ecu_cfg).run, args=(stop,))
    session = open_session([], [f"tcp/127.0.0.1:{port}"])
    client = None
    try:
        bridge.start()
        ecu_thread.start()
        client = DriveClient(session, COMMAND, POSITION, STATUS)
        client.wait_status("ok", 20)
        measured = []
        n = 400
        for k in range(n):
            client.send(reference(k * 1e-3), t_ns=k * 1_000_000)
            measured.append(client.wait_feedback(k + 1, timeout=5).values[0])
        simulated = Drive(ecu_cfg.drive)
        expected = [simulated.step(1e-3, c.MODE_POSITION, reference(k * 1e-3))[0] for k in range(n)]
        worst = max(abs(a - b) for a, b in zip(measured, expected, strict=True))
        assert worst <= 2e-7, worst
        assert max(map(abs, expected)) > 0.3  # the stage did move: this is tracking
        st = bridge.stats()
        assert st["routes"]["stage_position"]["gaps"] == 0
        assert st["routes"]["stage_command"]["safe_sent"] == 0
    finally:
        if client is not None:
            client.close()
        stop.set()
        if ecu_thread.is_alive():
            ecu_thread.join(timeout=5)
        bridge.stop()
        session.close()
