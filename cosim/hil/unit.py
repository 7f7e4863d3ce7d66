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
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml

from cosim.hil import codecs as c
from cosim.hil.drive import Drive, DriveParams
from cosim.hil.errors import HilError
from cosim.hil.launch import HilProcesses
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


def launched(bridge: dict[str, Any], ecu: dict[str, Any] | None, lockstep: bool) -> HilProcesses:
    """The hub, bridge and ECU of `launch: true` (cosim.hil.launch), not yet started. In
    lockstep the run is not real time: the timeouts only have to cover a loaded machine's
    pauses (heartbeat 200 ms, stream timeouts 10 s); statistics every 200 ms."""
    bridge = {**bridge, "stats_period": "200 ms"}
    if lockstep:
        bridge["heartbeat"] = {**bridge.get("heartbeat", {}), "period": "200 ms"}
        bridge["routes"] = {k: {**r, "timeout": "10 s"} for k, r in bridge["routes"].items()}
    if ecu is not None:
        ecu = {**ecu, "mode": "lockstep" if lockstep else "realtime"}
        if lockstep:
            ecu["heartbeat_period"] = "200 ms"
    return HilProcesses(Path(tempfile.mkdtemp(prefix="cosim-hil-")), bridge, ecu)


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
        self._launched: HilProcesses | None = None
        self._sent = 0
        self.statistics: dict[str, Any] | None = None  # the bridge's, at the end of the run

    def describe(self) -> UnitDescription:
        return UnitDescription(
            _PORTS_IN,
            _PORTS_OUT,
            (),
            feedthrough=False,
            kind="hil_drive",
            info={
                "bridge": self.options.bridge,
                "sync": self.options.sync,
                "statistics": self.statistics,
            },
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
            self._launched = launched(self.bridge_cfg, self.ecu_cfg, opts.sync == "lockstep")
            self._launched.start()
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
                period = 0.2 if self._launched is not None else _seconds(self.bridge_cfg)
                self.statistics = _summary(self._client.fresh_stats(2 * period + 1.0))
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


def _seconds(bridge: dict[str, Any]) -> float:
    """The bridge file's stats_period in seconds (1 s, the bridge's default, if unreadable)."""
    from cosim.time import parse_duration

    try:
        return parse_duration(str(bridge.get("stats_period", "1 s"))) / 1e9
    except Exception:  # noqa: BLE001 - only bounds a wait at the end of a run
        return 1.0


def _summary(stats: dict[str, Any] | None) -> dict[str, Any] | None:
    """The bridge's statistics for the run's manifest: CAN frames and bytes each way, bus and
    error frames, the heartbeat's losses, and per route frames, gaps, stale, rejected frames
    by reason (crc, counter, dlc, ...) and safe values sent."""
    if stats is None:
        return None
    bus, hb = stats.get("bus", {}), stats.get("heartbeat", {})
    return {
        "bridge": stats.get("bridge"),
        "state": stats.get("state"),
        "can": {
            "frames_sent": bus.get("tx"),
            "frames_received": bus.get("rx"),
            "bytes_sent": bus.get("tx_bytes"),
            "bytes_received": bus.get("rx_bytes"),
            "bus_errors": bus.get("bus_errors"),
            "error_frames": bus.get("error_frames"),
            "unknown_id": bus.get("unknown_id"),
        },
        "heartbeat": {
            k: hb.get(k) for k in ("sent", "received", "gaps", "lost_events", "recovered_events")
        },
        "routes": {
            name: {
                k: r.get(k)
                for k in ("direction", "frames", "forwarded", "gaps", "stale_events", "safe_sent")
            }
            | {
                "crc_failures": r.get("rejected", {}).get("crc", 0),
                "rejected": r.get("rejected", {}),  # every reason: crc, counter, dlc, ...
                "wire_rejected": r.get("wire_rejected"),
            }
            for name, r in stats.get("routes", {}).items()
        },
    }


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
