"""Run one partition of a scenario over Zenoh, or every partition as local processes.

    cosim run S --part computer2     this computer's partition -> results/<name>/computer2/
    cosim run S --spawn              one local process per partition, then the merged folder
    cosim run S --merge              merge partition folders gathered from several hosts

Each partition records its own units with the ordinary recorder into `<folder>/<part>/`
(timeseries.csv, manifest.json with the link's statistics and the final state). The merge puts
the columns back into the one-process order: every partition records at the same instants with
the same formatting, so the merged timeseries.csv is byte-identical to a one-process run; the
metrics and plots are then computed once on it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from cosim.errors import CosimError, LinkError
from cosim.links import wire
from cosim.links.exchange import Exchange, PeerLost
from cosim.links.merge import merge_results
from cosim.links.partition import crossings, digest, partition_plan
from cosim.links.zenoh_session import ZenohLink
from cosim.scenario.apply import Plan
from cosim.scenario.partitions import Layout, layout, plain
from cosim.time import to_s

CHILD_ENV = "AFP_COSIM_SPAWNED"  # set for --spawn's children: the parent merges, they do not


@dataclass
class PartitionResult:
    part: str
    folder: Path
    status: str
    wall_s: float
    link: dict = field(default_factory=dict)
    error: str | None = None


def require_layout(plan: Plan) -> Layout:
    lay = layout(plan.scenario, plan.file.parent)
    if lay is None:
        raise CosimError(f"{plan.file}: --part/--spawn/--merge need a `partitions:` section")
    return lay


def run_partition(
    plan: Plan,
    part: str,
    folder: Path,
    progress: bool = True,
    stop_ns: int | None = None,
    realtime: float | None = None,
) -> PartitionResult:
    """Run partition `part` into `folder/part`; the peers run the others (see module doc)."""
    from cosim.run import run_plan

    lay = require_layout(plan)
    if part not in lay.partitions:
        raise CosimError(f"no partition {part!r}; partitions: {', '.join(lay.partitions)}")
    stop = stop_ns if stop_ns is not None else plan.scenario.time.stop
    z = lay.link.zenoh
    run = wire.run_id(plan.scenario.name)
    exchange = Exchange(part, run, crossings(plan.system, lay.owner), _unset, to_s(z.wait))
    link = ZenohLink(lay, part, exchange)
    exchange.send_raw = link.send
    pplan = partition_plan(plan, lay, part, exchange)
    out = folder / part
    error: BaseException | None = None
    t0 = time.perf_counter()
    waited = 0.0
    try:
        link.open()
        waited = link.handshake(digest(plan, stop), to_s(z.wait))
        try:
            # CSV whatever the scenario says: the merge lines up the partitions' text rows
            run_plan(pplan, out, progress, stop_ns, realtime, fmt="csv")
        except BaseException as e:  # noqa: BLE001 - recorded below, re-raised by the caller
            error = e
        link.finish(exchange.now_ns or stop, error is not None, to_s(z.wait))
    finally:
        link.close()
    wall = time.perf_counter() - t0
    stats = {"run_id": run, "handshake_wait_s": waited, **exchange.stats.as_dict()}
    stats["decode_errors"] = dict(exchange.decoder.errors)
    lost = _peer_lost(error) or (exchange.lost if error is not None else None)
    status = "peer_lost" if lost else _status_of(out / "manifest.json")  # run_plan's label
    status = status if status not in (None, "running") else "failed"
    extra = {
        "partition": part,
        "partitions": lay.partitions,
        "peers": [p for p in lay.partitions if p != part],
        "link": {"zenoh": _settings(z), **stats},
        "partition_wall_time_s": wall,
        "status": status,
    }
    if lost is not None:
        extra["peer_lost"] = {
            "partition": lost.partition,
            "how": lost.how,
            "last_common_s": None if lost.last_common_ns is None else to_s(lost.last_common_ns),
        }
    _update_manifest(out / "manifest.json", extra)
    result = PartitionResult(part, out, status, wall, stats, None if error is None else str(error))
    if error is not None:
        raise error
    return result


def _settings(z) -> dict:
    """The link settings for the manifest, durations in seconds."""
    out = plain(z)
    out["lease_s"], out["wait_s"] = to_s(out.pop("lease")), to_s(out.pop("wait"))
    return out


def _unset(key: str, data: bytes) -> None:
    raise LinkError("the link is not open yet")


def _peer_lost(error: BaseException | None) -> PeerLost | None:
    while error is not None:
        if isinstance(error, PeerLost):
            return error
        error = error.__cause__ or error.__context__
    return None


def _status_of(path: Path) -> str | None:
    """The final state run_plan wrote: completed, or terminated (an event asked to stop)."""
    try:
        return json.loads(path.read_text()).get("status")
    except (OSError, ValueError):
        return None


def _update_manifest(path: Path, extra: dict) -> None:
    data = json.loads(path.read_text()) if path.exists() else {"status": "failed"}
    data.update(extra)
    tmp = path.with_suffix(f".{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
    tmp.replace(path)


def spawn(
    plan: Plan, folder: Path, argv_extra: list[str], progress: bool = True, grace_s: float = 10.0
) -> dict:
    """One local process per partition (`--part`), then the merged folder. Returns the merged
    manifest. Children are always killed when this returns or raises."""
    lay = require_layout(plan)
    env = dict(os.environ, **{CHILD_ENV: "1"})
    procs: dict[str, subprocess.Popen] = {}
    try:
        for part in lay.partitions:
            cmd = [sys.executable, "-m", "cosim.cli", "run", str(plan.file), "--part", part]
            cmd += ["-o", str(folder), *argv_extra] + ([] if progress else ["-q"])
            procs[part] = subprocess.Popen(cmd, env=env)
        failed_at: float | None = None
        while any(p.poll() is None for p in procs.values()):
            if failed_at is None and any(p.poll() not in (None, 0) for p in procs.values()):
                failed_at = time.monotonic()  # the others notice within their lease
            if failed_at is not None and time.monotonic() - failed_at > grace_s:
                break
            time.sleep(0.05)
    finally:
        for p in procs.values():
            if p.poll() is None:
                p.kill()
            p.wait()
    codes = {part: p.returncode for part, p in procs.items()}
    return merge_results(plan, lay, folder, codes)


def run_cli(plan: Plan, folder: Path, args) -> int:
    """`cosim run` with --part, --spawn or --merge (cosim.cli hands over here)."""
    extra: list[str] = []
    if args.stop:
        extra += ["--stop", args.stop]
    if args.realtime is not None:
        extra += ["--realtime", str(args.realtime)]
    if args.spawn:
        manifest = spawn(plan, folder, extra, progress=not args.quiet)
        return _report(folder, manifest)
    lay = require_layout(plan)
    if args.merge:
        return _report(folder, merge_results(plan, lay, folder, None))
    stop = None
    if args.stop:
        from cosim.time import parse_duration

        stop = parse_duration(args.stop)
    try:
        r = run_partition(plan, args.part, folder, not args.quiet, stop, args.realtime)
    except LinkError as e:
        print(f"[{args.part}] {e}", file=sys.stderr)
        return 1
    s = r.link
    print(f"[{r.part}] results: {r.folder}/  ({r.status}, {r.wall_s:.2f} s wall)")
    print(
        f"[{r.part}] link: {s['messages_sent']} messages sent ({s['bytes_sent']} B), "
        f"{s['messages_received']} received; latency p50 {s['latency'].get('p50_ms', 0):.3f} ms"
    )
    first = next(iter(lay.partitions))
    if r.part == first and not os.environ.get(CHILD_ENV):
        if all((folder / p / "timeseries.csv").exists() for p in lay.partitions):
            _wait_final(folder, lay, timeout_s=10.0)
            return _report(folder, merge_results(plan, lay, folder, None))
        print(f"[{r.part}] copy the other partitions' folders into {folder}/ and run --merge")
    return 0


def _wait_final(folder: Path, lay: Layout, timeout_s: float) -> None:
    """The peers on this machine write their final manifest right after the link closes."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        states = []
        for part in lay.partitions:
            try:
                states.append(json.loads((folder / part / "manifest.json").read_text())["status"])
            except (OSError, ValueError, KeyError):
                states.append("running")
        if "running" not in states:
            return
        time.sleep(0.05)


def _report(folder: Path, manifest: dict) -> int:
    print(f"results: {folder}/  ({manifest['status']})")
    for part, info in manifest.get("partitions_run", {}).items():
        print(
            f"  {part}: {info.get('status')}, {info.get('wall_time_s', 0) or 0:.2f} s wall, "
            f"{info.get('messages_sent', 0)} messages sent"
        )
    md = folder / "metrics.md"
    ended = manifest["status"] in ("completed", "terminated")
    if md.exists() and ended:
        print(md.read_text().rstrip())
    return 0 if ended else 1
