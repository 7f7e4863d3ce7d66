"""The stage drive as a unit of a scenario: simulated in-process (`drive`) or behind the CAN bus
(`hil_drive`), with the same ports, so one scenario line moves the stage into hardware.

drive       the axis of cosim.hil.drive stepped by the master: q_ref in, q out (at t + dt).
hil_drive   the same ports; each step publishes q_ref over Zenoh to a `cosim bridge`, which sends
            the CAN command to the drive (`cosim ecu-sim` or real hardware) and returns its
            measured q. `sync: lockstep` waits for the answer to this step's command (the ECU in
            lockstep mode steps once per command: the run equals the `drive` run to the codec's
            quantisation); `sync: latest` takes the newest measurement (a real-time drive).
            A bridge that reports a lost heartbeat or a stale stream stops the run with its
            cause (HilError, wrapped by the master in UnitError).

`launch:` lets a scenario bring its own bus: the python-can-remote hub, the bridge and the ECU
are started as child processes on free loopback ports (their files rewritten to those ports)
in setup() and killed in end(), so `cosim run scenarios/hil_stage.yaml` is self-contained. In
lockstep the launched bridge's heartbeat period is 200 ms and its stream timeouts 10 s: the run
is not real time, and a safe value sent during a pause of a loaded machine would be a command
the all-simulated run never saw.
Without `launch`, the unit connects to a bridge that is already running (real hardware).
"""

from __future__ import annotations

import dataclasses
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml

from cosim.hil import codecs as c
from cosim.hil.drive import Drive, DriveParams
from cosim.hil.errors import HilError
from cosim.kind import Bound, KindError, UnitKind, UnitRequest, option
from cosim.unit import Port, Unit, UnitDescription

_PARAMS = tuple(f.name for f in dataclasses.fields(DriveParams))
_UNITS = {
    "inertia": "kg.m2",
    "damping": "N.m.s/rad",
    "kp": "N.m/rad",
    "ki": "N.m/(rad.s)",
    "kd": "N.m.s/rad",
    "tau_max": "N.m",
    "q0": "rad",
}
_PORTS_IN = (Port("q_ref", 1, "rad", "desired stage angle"),)
_PORTS_OUT = (Port("q", 1, "rad", "measured stage angle"),)


class DriveUnit(Unit):
    """The stage's drive simulated in the master (no feedthrough: q at t + dt)."""

    def __init__(self, name: str):
        super().__init__(name)
        self.drive = Drive(DriveParams())
        self.q_ref = 0.0

    def describe(self) -> UnitDescription:
        d = DriveParams()
        params = tuple(Port(n, 1, _UNITS[n], f"drive {n}", (getattr(d, n),)) for n in _PARAMS)
        return UnitDescription(_PORTS_IN, _PORTS_OUT, params, feedthrough=False, kind="drive")

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        given = {k: float(np.asarray(v).reshape(-1)[0]) for k, v in parameters.items()}
        self.drive = Drive(dataclasses.replace(DriveParams(), **given))

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        if "q_ref" in values:
            self.q_ref = float(values["q_ref"][0])

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self.drive.step(dt_ns / 1e9, c.MODE_POSITION, self.q_ref)

    def get_outputs(self) -> dict[str, np.ndarray]:
        return {"q": np.array([self.drive.q])}


@dataclasses.dataclass(frozen=True)
class CanDriveOptions:
    bridge: str | None = option(None, "bridge file (its keys and endpoint); needed to run")
    ecu: str | None = option(None, "ECU file, started when launch is true")
    launch: bool = option(False, "start hub, bridge and ECU as child processes (loopback)")
    sync: Literal["lockstep", "latest"] = option("lockstep", "wait for each answer, or not")
    timeout: Annotated[float, Bound(gt=0)] = option(5.0, "seconds to wait for an answer")
    q0: float = option(0.0, "q before the first measurement arrives (sync: latest)")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _Launched:
    """Hub, bridge and ECU as child processes on free loopback ports; `close()` kills them."""

    def __init__(self, bridge: dict[str, Any], ecu: dict[str, Any] | None, lockstep: bool):
        self.folder = Path(tempfile.mkdtemp(prefix="cosim-hil-"))
        hub, zport = _free_port(), _free_port()
        bus = {"interface": "remote", "channel": f"ws://127.0.0.1:{hub}/", "fd": True}
        self.endpoint = f"tcp/127.0.0.1:{zport}"
        bridge = {**bridge, "can": bus, "zenoh": {"listen": [self.endpoint]}}
        if lockstep:  # not real time: the timeouts only have to cover a loaded machine's
            bridge["heartbeat"] = {**bridge.get("heartbeat", {}), "period": "200 ms"}  # pauses
            bridge["routes"] = {k: {**r, "timeout": "10 s"} for k, r in bridge["routes"].items()}
        (self.folder / "bridge.yaml").write_text(yaml.safe_dump(bridge))
        self.log = (self.folder / "children.log").open("w")
        self.procs: list[subprocess.Popen] = []
        try:
            self._start(
                "-m", "can_remote", "-i", "virtual", "-c", "hub", "-H", "127.0.0.1", "-p", str(hub)
            )
            self._wait_port(hub)
            self._start("-m", "cosim.cli", "bridge", str(self.folder / "bridge.yaml"), "-q")
            if ecu is not None:
                ecu = {**ecu, "can": bus, "mode": "lockstep" if lockstep else "realtime"}
                if lockstep:
                    ecu["heartbeat_period"] = "200 ms"
                (self.folder / "ecu.yaml").write_text(yaml.safe_dump(ecu))
                self._start("-m", "cosim.cli", "ecu-sim", str(self.folder / "ecu.yaml"), "-q")
        except BaseException:
            self.close()
            raise

    def _start(self, *args: str) -> None:
        self.procs.append(
            subprocess.Popen([sys.executable, *args], stdout=self.log, stderr=subprocess.STDOUT)
        )

    def _wait_port(self, port: int, timeout: float = 20.0) -> None:
        deadline = time.monotonic() + timeout
        while True:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    return
            if time.monotonic() > deadline or self.procs[-1].poll() is not None:
                raise HilError(f"the CAN hub did not start on port {port}")
            time.sleep(0.05)

    def close(self) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
        self.procs.clear()
        self.log.close()


class CanDriveUnit(Unit):
    """The stage's drive behind a bridge (see the module docstring). Owns its Zenoh session,
    and with `launch` the hub, bridge and ECU processes; end() releases them."""

    def __init__(self, name: str, options: CanDriveOptions, base: Path):
        super().__init__(name)
        self.options, self.base = options, base
        self.bridge_cfg: dict[str, Any] = {}
        self.ecu_cfg: dict[str, Any] | None = None
        self.q_ref, self.q = 0.0, options.q0
        self._client: Any = None
        self._session: Any = None
        self._launched: _Launched | None = None
        self._sent = 0

    def describe(self) -> UnitDescription:
        return UnitDescription(
            _PORTS_IN,
            _PORTS_OUT,
            (),
            feedthrough=False,
            kind="hil_drive",
            info={"bridge": self.options.bridge, "sync": self.options.sync},
        )

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        from cosim.hil.client import DriveClient
        from cosim.hil.zenoh_io import open_session

        opts = self.options
        if opts.bridge is None:
            raise HilError(f"unit {self.name}: options.bridge names no bridge file")
        self.bridge_cfg = yaml.safe_load((self.base / opts.bridge).read_text())
        if opts.launch and opts.ecu:
            self.ecu_cfg = yaml.safe_load((self.base / opts.ecu).read_text())
        routes = self.bridge_cfg["routes"]
        command = next(r["key"] for r in routes.values() if r["direction"] == "to_can")
        position = next(r["key"] for r in routes.values() if r["direction"] == "from_can")
        if self.options.launch:
            self._launched = _Launched(
                self.bridge_cfg, self.ecu_cfg, self.options.sync == "lockstep"
            )
            connect = [self._launched.endpoint]
        else:
            connect = list(self.bridge_cfg["zenoh"].get("listen", []))
        self._session = open_session([], connect)
        self._client = DriveClient(self._session, command, position, self.bridge_cfg["status_key"])
        self._client.wait_ready(30.0)

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        if "q_ref" in values:
            self.q_ref = float(values["q_ref"][0])

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        client = self._client
        if self._sent > 0:
            client.check()  # a lost drive stops the run with the bridge's cause
        self._sent = client.send(self.q_ref, t_ns=t_ns)
        if self.options.sync == "lockstep":
            self.q = client.wait_feedback(self._sent, self.options.timeout).values[0]
        elif client.feedback:
            self.q = client.feedback[-1][1].values[0]

    def get_outputs(self) -> dict[str, np.ndarray]:
        return {"q": np.array([self.q])}

    def end(self) -> None:
        try:
            if self._client is not None:
                self._client.close()
            if self._session is not None:
                self._session.close()
        except Exception:  # end must not raise
            pass
        finally:
            self._client = self._session = None
            if self._launched is not None:
                self._launched.close()
                self._launched = None


DRIVE = UnitKind(
    "the stage's drive (inertia, friction, PID of eq. 5.48), simulated",
    dataclasses.make_dataclass("DriveOptions", [], frozen=True),
    lambda req: DriveUnit(req.name),
)


def _hil_drive(req: UnitRequest) -> Unit:
    for key in ("bridge", "ecu"):
        given = getattr(req.options, key)
        if given is not None and not (req.base / given).is_file():
            raise KindError(f"options.{key}", f"file not found: {given} (in {req.base})")
    return CanDriveUnit(req.name, req.options, req.base)


HIL_DRIVE = UnitKind(
    "the stage's drive behind a CAN bus (via cosim bridge; optional launch)",
    CanDriveOptions,
    _hil_drive,
)
