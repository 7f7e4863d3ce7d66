"""Scenario sections `partitions:` and `link:`: which units run on which computer, and how the
computers reach each other (Zenoh endpoints, lease, TLS, access control).

    partitions:
      computer1: [camera, akf, base_pose]
      computer2: [reference, robot, ctrl, transformer]
    link:
      zenoh:
        listen: {computer2: [tcp/127.0.0.1:7447]}     # who listens where
        connect: {computer1: [tcp/127.0.0.1:7447]}    # who connects to whom
        lease: 1 s                                   # a hung peer is lost after ~ this
        tls: {root_ca: ca.pem, cert: "{part}.pem", key: "{part}.key"}
        access_control: true                         # each partition publishes only its keys

The schema stores the two sections as plain data (cosim.scenario.schema); this module checks
them strictly, with key paths, once the units are wired (`check_partitions`), and turns them
into a `Layout` for the partition runner. A scenario without `partitions:` runs in one process
as before; with it, `cosim run S` still runs every partition in one process (the reference).
"""

from __future__ import annotations

import ipaddress
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cosim.scenario.schema import Duration, Scenario
from cosim.scenario.strict import Problems, convert
from cosim.system import SystemStructure


@dataclass
class TlsConfig:
    root_ca: str = ""  # PEM certificate of the CA that signed every partition's certificate
    cert: str = ""  # PEM certificate of this partition; "{part}" is replaced by its name
    key: str = ""  # PEM private key of this partition; "{part}" is replaced by its name
    # the connecting side checks that the listener's certificate names the host it dials
    # (subject alternative name), as HTTPS does; false only for certificates without host names
    verify_name: bool = True


@dataclass
class ZenohConfig:
    listen: dict[str, list[str]] = field(default_factory=dict)  # partition -> endpoints
    connect: dict[str, list[str]] = field(default_factory=dict)  # partition -> endpoints
    lease: Duration = Duration(1_000_000_000)  # liveliness lease: a hung peer is lost after it
    wait: Duration = Duration(60_000_000_000)  # how long a partition waits for its peers
    tls: TlsConfig | None = None  # mutual TLS (needs tls/ endpoints)
    access_control: bool = False  # each partition may publish only on the keys it owns


@dataclass
class LinkConfig:
    zenoh: ZenohConfig = field(default_factory=ZenohConfig)


@dataclass
class Layout:
    """The checked partitioning: unit -> partition, partitions in scenario order, the link."""

    partitions: dict[str, list[str]]
    owner: dict[str, str]
    link: LinkConfig
    base: Path  # folder of the scenario file (relative TLS paths)

    def tls_files(self, part: str) -> dict[str, Path] | None:
        tls = self.link.zenoh.tls
        if tls is None:
            return None
        return {
            k: resolve_path(self.base, getattr(tls, k), part) for k in ("root_ca", "cert", "key")
        }


PROTOCOLS = ("tcp", "tls", "udp", "quic")
_ENDPOINT = re.compile(
    r"^(?P<proto>[a-z]+)/(?P<host>\[[0-9a-fA-F:.]+\]|[^/:\s\[\]]+):(?P<port>\d+)$"
)


def parse_endpoint(text: str) -> tuple[str, str, int]:
    """'tcp/127.0.0.1:7447' -> ('tcp', '127.0.0.1', 7447); ValueError says what is expected."""
    m = _ENDPOINT.match(text) if isinstance(text, str) else None
    if m is None:
        raise ValueError(f"endpoint {text!r}: expected PROTOCOL/HOST:PORT, e.g. tcp/127.0.0.1:7447")
    proto, host, port = m["proto"], m["host"], int(m["port"])
    if proto not in PROTOCOLS:
        raise ValueError(f"endpoint {text!r}: protocol {proto!r}; expected one of {PROTOCOLS}")
    if not 0 < port < 65536:
        raise ValueError(f"endpoint {text!r}: port must be 1..65535")
    return proto, host.strip("[]"), port


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def resolve_path(base: Path, text: str, part: str) -> Path:
    return (base / text.replace("{part}", part)).resolve()


def check_partitions(s: Scenario, system: SystemStructure, base: Path, problems: Problems) -> None:
    """Every problem of the partitions/link sections, with key paths (nothing if absent)."""
    link = _link(s, problems)
    if not s.partitions:
        if s.link is not None:
            problems.add("partitions", "a `link:` section needs `partitions:`")
        return
    owner: dict[str, str] = {}
    for part, units in s.partitions.items():
        where = f"partitions.{part}"
        if not re.fullmatch(r"[A-Za-z0-9_\-]+", part):
            problems.add(where, "partition names are letters, digits, '_' or '-'")
        for i, unit in enumerate(units or []):
            if unit in problems.broken_units:
                continue
            if unit not in system.units:
                known = ", ".join(system.units)
                problems.add(f"{where}[{i}]", f"unknown unit {unit!r} (known: {known})")
            elif unit in owner:
                problems.add(f"{where}[{i}]", f"unit {unit!r} is already in {owner[unit]}")
            else:
                owner[unit] = part
    for unit in system.units:
        if unit not in owner and unit not in problems.broken_units:
            problems.add("partitions", f"unit {unit!r} is in no partition")
    _check_crossing_types(system, owner, problems)
    if link is not None:
        _check_link(link, s.partitions, base, problems)


def _check_crossing_types(
    system: SystemStructure, owner: dict[str, str], problems: Problems
) -> None:
    """The link's wire carries float64 values (cosim.links.wire): a typed port (an FMU's Int64,
    Boolean, ...) crossing computers would arrive as floats, so it is refused here."""
    for c in system.connections:
        if c.src not in owner or c.dst not in owner or owner[c.src] == owner[c.dst]:
            continue
        dtype = system.units[c.src].description.output(c.src_port).dtype
        if dtype != "float64":
            problems.add(
                "partitions",
                f"connection {c}: {c.src}.{c.src_port} is {dtype} and crosses from partition "
                f"{owner[c.src]} to {owner[c.dst]}; links carry float64 values only: keep both "
                "units in one partition",
            )


def _link(s: Scenario, problems: Problems) -> LinkConfig | None:
    if s.link is None:
        return None
    return convert(LinkConfig, s.link, "link", problems)


def _check_link(link: LinkConfig, parts: dict, base: Path, problems: Problems) -> None:
    z = link.zenoh
    if z.lease <= 0:
        problems.add("link.zenoh.lease", "must be > 0")
    if z.wait <= 0:
        problems.add("link.zenoh.wait", "must be > 0")
    protos = set()
    for section, table in (("listen", z.listen), ("connect", z.connect)):
        for part, endpoints in table.items():
            where = f"link.zenoh.{section}.{part}"
            if part not in parts:
                problems.add(where, f"unknown partition {part!r} (known: {', '.join(parts)})")
            for i, text in enumerate(endpoints or []):
                try:
                    protos.add(parse_endpoint(text)[0])
                except ValueError as e:
                    problems.add(f"{where}[{i}]", str(e))
    if len(parts) > 1 and not z.listen:
        problems.add("link.zenoh.listen", "at least one partition must listen")
    if z.tls is not None:
        for key in ("root_ca", "cert", "key"):
            text = getattr(z.tls, key)
            if not text:
                problems.add(f"link.zenoh.tls.{key}", "a path is needed")
                continue
            for part in parts:
                path = resolve_path(base, text, part)
                if not path.is_file():
                    problems.add(f"link.zenoh.tls.{key}", f"no such file: {path}")
                    break
        if protos - {"tls", "quic"}:
            problems.add("link.zenoh", "with `tls:`, every endpoint must be tls/ (or quic/)")
    elif "tls" in protos:
        problems.add("link.zenoh.tls", "tls/ endpoints need `tls:` (root_ca, cert, key)")
    if z.access_control and z.tls is None:
        problems.add("link.zenoh.access_control", "needs `tls:` (peers are named by certificate)")


def layout(s: Scenario, base: Path) -> Layout | None:
    """The Layout of a checked scenario (None without `partitions:`)."""
    if not s.partitions:
        return None
    problems = Problems("")
    link = _link(s, problems) or LinkConfig()
    owner = {u: p for p, units in s.partitions.items() for u in units}
    return Layout({p: list(u) for p, u in s.partitions.items()}, owner, link, base)


def crossing_loops(system: SystemStructure, loop: list[str], owner: dict[str, str]) -> str | None:
    """If an algebraic loop spans partitions, say so (it would need a value from the future)."""
    parts = sorted({owner[u] for u in loop if u in owner})
    if len(parts) < 2:
        return None
    path = " -> ".join(loop + loop[:1])
    return (
        f"a loop across the link between {' and '.join(parts)} without delay: {path}; each side "
        "would wait for the other at the same instant. Declare one of its connections with "
        "`delay: true` or put a unit without feedthrough in it"
    )


def owners(s: Scenario) -> dict[str, str]:
    """unit -> partition from the raw section (for messages before the check ran)."""
    out: dict[str, str] = {}
    for part, units in (s.partitions or {}).items():
        for u in units or []:
            if isinstance(u, str):
                out.setdefault(u, part)
    return out


def plain(value: Any) -> Any:
    """A JSON-friendly copy of a config dataclass (for the manifest)."""
    import dataclasses

    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {k: plain(v) for k, v in dataclasses.asdict(value).items()}
    return value
