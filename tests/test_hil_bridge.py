"""The bridge in one process on python-can's `virtual` bus, the test playing the far node.

    test (Zenoh client) --zenoh loopback-- Bridge --virtual CAN-- test (bus client = "ECU")

Bridge files are checked before anything opens; corrupt frames are counted by reason and never
reach Zenoh; stale commands and a lost heartbeat make the bridge send the safe value and
report the cause; a node that comes back is picked up again.
"""

from __future__ import annotations

import json
import threading

import can
import pytest
from hil_testlib import (
    COMMAND,
    EXAMPLES,
    HANG_S,
    POSITION,
    STATUS,
    example,
    free_port,
    wait_until,
    write_yaml,
)

from cosim.cli import main
from cosim.hil import codecs as c
from cosim.hil.bridge import Bridge
from cosim.hil.client import DriveClient
from cosim.hil.config import load_bridge
from cosim.hil.errors import BridgeFileError
from cosim.hil.zenoh_io import from_wire, open_session
from cosim.links import wire


def bridge_file(tmp_path, channel: str, port: int, timeout: str | None = None, **changes):
    """The example bridge on a virtual channel; `timeout` replaces every route's timeout."""
    data = example(
        "bridge_remote.yaml", can={"interface": "virtual", "channel": channel, "fd": True}
    )
    data["zenoh"] = {"listen": [f"tcp/127.0.0.1:{port}"]}
    data.update(changes)
    if timeout is not None:
        data["routes"] = {k: {**r, "timeout": timeout} for k, r in data["routes"].items()}
    return load_bridge(write_yaml(tmp_path / "bridge.yaml", data))


def test_example_bridge_file_checks(capsys):
    from hil_testlib import EXAMPLES

    assert main(["bridge", str(EXAMPLES / "bridge_remote.yaml"), "--check"]) == 0
    assert "ok (2 routes, interface remote)" in capsys.readouterr().out


def test_bad_bridge_file_is_rejected_with_every_key_path(tmp_path, capsys):
    (tmp_path / "broken.dbc").write_text('VERSION ""\nBO_ twelve X: 8 ECU\n')
    data = example(
        "bridge_remote.yaml", can={"interface": "vcan-of-dreams", "channel": "x"}, dbc="broken.dbc"
    )
    data["routes"]["stage_command"]["can_id"] = 0x800  # 11-bit id out of range
    data["routes"]["stage_position"]["can_id"] = 0x2000_0000  # even 29 bits do not hold it
    data["routes"]["stage_position"]["extended"] = True
    data["routes"]["pose"] = {
        "key": "afp-cosim/hil/pose",
        "can_id": 0x100,
        "codec": "pose_fd",
        "direction": "from_can",
        "period": "2 ms",
        "colour": "red",
    }
    path = write_yaml(tmp_path / "bad.yaml", data)
    with pytest.raises(BridgeFileError) as e:
        load_bridge(path)
    text = str(e.value)
    for expected in (
        "can.interface: unknown interface 'vcan-of-dreams'",
        "routes.stage_command.can_id: CAN id 0x800 out of range for an 11-bit standard id",
        "routes.stage_position.can_id: CAN id 0x20000000 out of range for a 29-bit extended",
        "routes.pose.codec: codec 'pose_fd' needs a 64-byte CAN FD frame, but can.fd is not true",
        "dbc: ",
        "does not parse",
        "routes.pose.colour: unknown key 'colour'",
    ):
        assert expected in text, text
    assert len(e.value.problems) == 6
    assert main(["bridge", str(path), "--check"]) == 1
    assert "can.interface" in capsys.readouterr().err


def test_bridge_file_is_read_as_strictly_as_a_scenario(tmp_path):
    """The bridge file goes through the scenario loader's bounded reader: a duplicate key (plain
    YAML keeps the last silently) and a self-referencing alias are errors with their line."""
    text = (EXAMPLES / "bridge_remote.yaml").read_text()
    duplicated = tmp_path / "twice.yaml"
    duplicated.write_text(text + "status_key: afp-cosim/hil/other\n" * 2)
    with pytest.raises(BridgeFileError, match="duplicate key 'status_key'"):
        load_bridge(duplicated)
    looped = tmp_path / "loop.yaml"
    looped.write_text("routes: &r {a: *r}\n")
    with pytest.raises(BridgeFileError, match="alias"):
        load_bridge(looped)


def _collect(session, key: str, n_values: int):
    got: list = []
    dec = wire.Decoder()

    def on(s):
        sample = from_wire(dec, s.payload.to_bytes(), key, n_values)
        if sample is not None:
            got.append(sample)

    return got, session.declare_subscriber(key, on)


def _msg(can_id: int, data: bytes) -> can.Message:
    return can.Message(arbitration_id=can_id, data=data, is_extended_id=False, is_fd=len(data) > 8)


def test_corrupt_frames_are_counted_and_never_delivered(tmp_path):
    port, channel = free_port(), f"corrupt-{free_port()}"
    cfg = bridge_file(tmp_path, channel, port, heartbeat={"period": "1 s"})
    cfg.routes["pose"] = type(cfg.routes["stage_position"])(
        key="afp-cosim/hil/pose",
        can_id=0x110,
        direction="from_can",
        codec="pose_classic",
        period=int(2e6),
    )
    bus = can.Bus(interface="virtual", channel=channel)
    session = open_session([], [f"tcp/127.0.0.1:{port}"])
    br = Bridge(cfg)
    try:
        br.start()
        positions, s1 = _collect(session, POSITION, 2)
        poses, s2 = _collect(session, "afp-cosim/hil/pose", 6)
        routes = [r for r in br.routes if r.publisher is not None]
        wait_until(
            lambda: all(r.publisher.matching_status.matching for r in routes),
            HANG_S,
            "the bridge's publishers to see this test's subscribers",
            poll=0.02,
        )
        fb = c.pack_feedback
        bad_crc = bytearray(fb(2, 0, 99.0))
        bad_crc[6] ^= 0xFF
        frames = [
            (0x701, c.pack_heartbeat(2, 1, 0)),
            (0x181, fb(1, 0, 0.1)),
            (0x181, bytes(bad_crc)),  # crc
            (0x181, fb(2, 0, 0.2)),
            (0x181, fb(2, 0, 98.0)),  # repeated counter
            (0x181, fb(3, 0, 97.0)[:7]),  # short DLC
            (0x355, fb(3, 0, 96.0)),  # unknown id
            (0x181, fb(3, 0, 0.3)),
        ]
        good = c.pack_pose_classic(1, (0.1, 0.2, 0.3, 0.01, 0.02, 0.03))
        other = c.pack_pose_classic(2, (9.0, 9.0, 9.0, 1.0, 1.0, 1.0))
        frames += [(0x110 + i, f) for i, f in enumerate(good)]
        frames += [(0x110, other[0]), (0x112, other[2]), (0x113, other[3])]  # missing part
        frames += [(0x110, other[0]), (0x111, other[1]), (0x112, good[2]), (0x113, other[3])]
        final = c.pack_pose_classic(3, (0.4, 0.5, 0.6, 0.04, 0.05, 0.06))
        frames += [(0x110 + i, f) for i, f in enumerate(final)]
        for can_id, data in frames:
            bus.send(_msg(can_id, data))
        # the last frames sent are good ones on each route: the bridge handles frames in bus
        # order and Zenoh delivers in order, so once they arrived everything before them has
        # been decided (delivered or counted)
        wait_until(lambda: len(positions) >= 3 and len(poses) >= 2, HANG_S, "the good samples")
        assert [round(s.values[0], 7) for s in positions] == [0.1, 0.2, 0.3]
        assert [round(s.values[0], 6) for s in poses] == [0.1, 0.4]
        st = br.stats()
        assert st["routes"]["stage_position"]["rejected"] == {"crc": 1, "counter": 1, "dlc": 1}
        assert st["routes"]["pose"]["rejected"] == {"incomplete": 1, "counter": 1}
        assert st["bus"]["unknown_id"] == 1
        s1.undeclare()
        s2.undeclare()
    finally:
        br.stop()
        session.close()
        bus.shutdown()


class FakeEcu:
    """The far node: heartbeats from a thread; records the command frames it gets."""

    def __init__(self, channel: str, period: float):
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.period = period
        self.commands: list[c.Command] = []
        self.beating = threading.Event()
        self._stop = threading.Event()
        self._counter = 0
        self._threads = [threading.Thread(target=self._beat), threading.Thread(target=self._rx)]
        for t in self._threads:
            t.start()

    def _beat(self):
        while not self._stop.wait(self.period):
            if self.beating.is_set():
                self.bus.send(_msg(0x701, c.pack_heartbeat(2, 1, self._counter)))
                self._counter += 1

    def _rx(self):
        while not self._stop.is_set():
            m = self.bus.recv(0.01)
            if m is not None and m.arbitration_id == 0x201:
                self.commands.append(c.unpack_command(bytes(m.data)))

    def restart(self):
        self._counter = 0  # a rebooted node counts from 0 again
        self.beating.set()

    def close(self):
        self._stop.set()
        for t in self._threads:
            t.join()
        self.bus.shutdown()


def test_stale_command_and_lost_heartbeat_send_the_safe_value(tmp_path):
    port, channel = free_port(), f"safe-{free_port()}"
    period = 0.25  # lost after 625 ms: a loaded machine stalls a thread for a good part of
    # 100 ms, which must not look like a lost node; streams stale after 1 s for the same reason
    cfg = bridge_file(tmp_path, channel, port, "1 s", heartbeat={"period": "250 ms"})
    ecu = FakeEcu(channel, period)
    br = Bridge(cfg)
    session = open_session([], [f"tcp/127.0.0.1:{port}"])
    client = None
    try:
        br.start()
        client = DriveClient(session, COMMAND, POSITION, STATUS)
        ecu.beating.set()
        assert client.wait_status("ok", HANG_S)["cause"] == "heartbeat and all streams fresh"

        def commands_until(pred, what):
            def step():
                client.send(0.25)
                return pred()

            wait_until(step, HANG_S, what, poll=0.005)

        commands_until(lambda: any(m.mode == c.MODE_POSITION for m in ecu.commands), "commands")
        # 1. the simulation stops sending: stale after 1 s, the bridge holds position
        n = len(ecu.commands)
        status = client.wait_status("safe", HANG_S)
        assert "stale command on stage_command" in status["cause"]
        wait_until(lambda: any(m.mode == c.MODE_HOLD for m in ecu.commands[n:]), HANG_S, "hold")
        with pytest.raises(Exception, match="stale command"):
            client.check()
        # 2. a new simulation (its seq starts at 1 again): forwarded, status ok
        client.close()
        client = DriveClient(session, COMMAND, POSITION, STATUS)
        commands_until(lambda: client.statuses and client.statuses[-1]["state"] == "ok", "ok")
        # 3. the far node dies: lost within 3 periods of its last heartbeat, hold sent,
        #    commands withheld
        ecu.beating.clear()
        client.statuses.clear()
        commands_until(
            lambda: client.statuses and client.statuses[-1]["state"] == "safe", "heartbeat loss"
        )
        assert "heartbeat lost" in client.last_status()["cause"]
        detect = br.stats()["heartbeat"]["detect_ms"]
        assert detect and detect[-1] <= 3 * period * 1e3, detect
        n = len(ecu.commands)
        for _ in range(40):
            client.send(0.5)
            threading.Event().wait(0.005)
        assert ecu.commands[n:] and all(m.mode == c.MODE_HOLD for m in ecu.commands[n:])
        # 4. the node reboots (counter from 0): picked up again, commands flow
        ecu.restart()
        client.statuses.clear()
        commands_until(
            lambda: any(m.mode == c.MODE_POSITION for m in ecu.commands[n:]),
            "commands after the restart",
        )
        st = br.stats()
        assert st["heartbeat"]["recovered_events"] == 1
        assert st["routes"]["stage_command"]["safe_sent"] >= 2
        json.dumps(st)
    finally:
        if client is not None:
            client.close()
        br.stop()
        session.close()
        ecu.close()
