"""The bridge file: which CAN bus, which Zenoh endpoints, which routes. Checked before starting.

A bridge file is YAML; loading is strict (unknown keys are errors) and collects every problem
with its key path before raising BridgeFileError, so a wrong interface name, an id outside its
11/29-bit range, a 64-byte codec on a classical bus or a DBC that does not parse are all
reported at once and nothing is opened. `can:` is passed to `can.Bus(**can)` unchanged:
pointing the bridge at real hardware is a change of that mapping only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from cosim.errors import ScenarioError
from cosim.hil.errors import BridgeFileError
from cosim.hil.routes import CODECS
from cosim.scenario.loader import read_yaml
from cosim.scenario.schema import Duration
from cosim.scenario.strict import Problems, convert

MAX_STANDARD_ID, MAX_EXTENDED_ID = 0x7FF, 0x1FFFFFFF


@dataclass
class ZenohConfig:
    """Zenoh peer endpoints; scouting is always off, so a peer is reached only as written."""

    listen: list[str] = field(default_factory=list)  # e.g. tcp/127.0.0.1:7460
    connect: list[str] = field(default_factory=list)  # endpoints of the simulation side


@dataclass
class HeartbeatConfig:
    """Heartbeats both ways: the bridge sends on tx_id, expects the far node on rx_id."""

    tx_id: int = 0x700  # the bridge's own heartbeat frame
    rx_id: int = 0x701  # the ECU's heartbeat frame
    node: int = 1  # the bridge's node id in its heartbeat
    period: Duration = Duration(10_000_000)  # both ways
    # no far heartbeat for this long: lost. Default 2.5 periods: two beats missed, detected
    # within 3 periods of the last one even with the supervisor's tick (period / 10)
    timeout: Duration | None = None
    extended: bool = False  # 29-bit ids


@dataclass
class RouteConfig:
    """One stream: a Zenoh key <-> a CAN id (and the ids after it for multi-frame codecs)."""

    key: str = ""  # Zenoh key expression
    can_id: int = -1  # first CAN id of the route
    direction: Literal["to_can", "from_can"] = "to_can"
    codec: str = ""  # one of cosim.hil.routes.CODECS
    extended: bool = False  # 29-bit id
    period: Duration | None = None  # nominal period of the stream (statistics, default timeout)
    timeout: Duration | None = None  # no fresh data for this long: stale; default 3 periods
    safe: float | Literal["hold", "zero", "none"] | None = None  # to_can: sent when stale/lost


@dataclass
class BridgeConfig:
    """A whole bridge file. `can` goes to python-can as it is."""

    name: str = "bridge"
    can: dict[str, Any] = field(default_factory=dict)
    zenoh: ZenohConfig = field(default_factory=ZenohConfig)
    dbc: str | None = None  # DBC file with the HIL messages (default: the built-in one)
    status_key: str = ""  # Zenoh key of the bridge's status messages (JSON)
    heartbeat: HeartbeatConfig = field(default_factory=HeartbeatConfig)
    routes: dict[str, RouteConfig] = field(default_factory=dict)
    stats_period: Duration = Duration(1_000_000_000)  # how often statistics are logged
    base: Path = Path(".")  # folder of the bridge file (relative dbc paths)


def read_config(path: Path, schema: Any, problems: Problems) -> Any:
    """A bridge or ECU file converted to `schema`, read by the scenario loader's bounded YAML
    reader (size, nesting, aliases, duplicate keys); None with the problems added if invalid."""
    try:
        data = read_yaml(path)
    except ScenarioError as e:
        raise BridgeFileError(e.problems) from None
    return convert(schema, data, "", problems)


def load_bridge(path: str | Path) -> BridgeConfig:
    """Read and check a bridge file; BridgeFileError with every problem found."""
    path = Path(path)
    problems = Problems(str(path))
    cfg = read_config(path, BridgeConfig, problems)
    if cfg is not None:
        cfg.base = path.parent
        check_bridge(cfg, problems)
    if problems or cfg is None:
        raise BridgeFileError(problems)
    return cfg


def check_bridge(cfg: BridgeConfig, problems: Problems) -> None:
    """Everything that is wrong with a converted bridge file, added to `problems`."""
    fd = _check_can(cfg.can, problems)
    if not cfg.zenoh.listen and not cfg.zenoh.connect:
        problems.add("zenoh", "give listen or connect endpoints (scouting is off)")
    if cfg.dbc is not None:
        _check_dbc(cfg.base / cfg.dbc, problems)
    if not cfg.status_key:
        problems.add("status_key", "missing: the Zenoh key the bridge reports its state on")
    hb = cfg.heartbeat
    used: dict[int, str] = {}
    for name, cid in (("tx_id", hb.tx_id), ("rx_id", hb.rx_id)):
        _check_id(f"heartbeat.{name}", cid, hb.extended, problems)
        used[cid] = f"heartbeat.{name}"
    if hb.period <= 0:
        problems.add("heartbeat.period", "must be > 0")
    if not cfg.routes:
        problems.add("routes", "no routes")
    for name, route in cfg.routes.items():
        if route is not None:
            _check_route(f"routes.{name}", route, fd, used, problems)


def _check_can(can: dict[str, Any], problems: Problems) -> bool:
    import can as pycan

    interface = can.get("interface", can.get("bustype"))
    if interface is None:
        problems.add("can.interface", "missing; e.g. socketcan, virtual, remote, pcan")
    elif interface not in pycan.VALID_INTERFACES:
        known = ", ".join(sorted(pycan.VALID_INTERFACES))
        problems.add("can.interface", f"unknown interface {interface!r}; python-can knows {known}")
    fd = can.get("fd", False)
    if not isinstance(fd, bool):
        problems.add("can.fd", f"expected true or false, got {fd!r}")
    return fd is True


def _check_dbc(path: Path, problems: Problems) -> None:
    from cosim.hil.dbc import check_dbc, load_dbc

    try:
        db = load_dbc(path)
    except Exception as e:  # cantools raises parser-specific errors
        problems.add("dbc", f"{path}: does not parse: {str(e).splitlines()[0][:200]}")
        return
    for p in check_dbc(db):
        problems.add("dbc", f"{path}: {p}")


def _check_id(path: str, cid: int, extended: bool, problems: Problems) -> bool:
    top = MAX_EXTENDED_ID if extended else MAX_STANDARD_ID
    if not 0 <= cid <= top:
        fmt = "a 29-bit extended" if extended else "an 11-bit standard"
        problems.add(path, f"CAN id {cid:#x} out of range for {fmt} id (0 .. {top:#x})")
        return False
    return True


def _check_route(
    path: str, r: RouteConfig, fd: bool, used: dict[int, str], problems: Problems
) -> None:
    if not r.key or any(c in r.key for c in " #?$"):
        problems.add(f"{path}.key", f"expected a Zenoh key expression, got {r.key!r}")
    codec = CODECS.get(r.codec)
    if codec is None:
        problems.add(f"{path}.codec", f"unknown codec {r.codec!r}; known: {', '.join(CODECS)}")
        return
    if r.can_id < 0:
        problems.add(f"{path}.can_id", "missing")
    elif _check_id(f"{path}.can_id", r.can_id, r.extended, problems):
        last = r.can_id + codec.n_ids - 1
        if codec.n_ids > 1:
            _check_id(f"{path}.can_id", last, r.extended, problems)  # the route's last frame
        for cid in range(r.can_id, last + 1):
            if cid in used:
                problems.add(f"{path}.can_id", f"CAN id {cid:#x} already used by {used[cid]}")
            used[cid] = path
    if codec.length > 8 and not fd:
        problems.add(
            f"{path}.codec",
            f"codec {r.codec!r} needs a {codec.length}-byte CAN FD frame, but can.fd is not true "
            "(a classical frame carries 8 bytes); use a classical codec such as pose_classic",
        )
    if r.direction not in codec.directions:
        problems.add(f"{path}.direction", f"codec {r.codec!r} goes {' or '.join(codec.directions)}")
    if r.period is None and r.timeout is None:
        problems.add(f"{path}.timeout", "give a timeout or a period (timeout = 3 periods)")
    for key in ("period", "timeout"):
        value = getattr(r, key)
        if value is not None and value <= 0:
            problems.add(f"{path}.{key}", "must be > 0")
    if r.safe is not None and r.direction == "from_can":
        problems.add(f"{path}.safe", "only a to_can route sends a safe value")
    elif r.safe is not None and r.safe not in codec.safe_values and not isinstance(r.safe, float):
        problems.add(
            f"{path}.safe", f"codec {r.codec!r} takes safe: {', '.join(codec.safe_values)}"
        )


def route_timeout_ns(r: RouteConfig) -> int:
    """A route's stale timeout: as given, else three nominal periods."""
    if r.timeout is not None:
        return int(r.timeout)
    assert r.period is not None
    return 3 * int(r.period)


def heartbeat_timeout_ns(hb: HeartbeatConfig) -> int:
    return int(hb.timeout) if hb.timeout is not None else 5 * int(hb.period) // 2
