"""Merge the partitions' results folders into the one-process layout.

Every partition records at the same instants (cosim.links.partition keeps every instant of
the whole system) with the same formatting, so the merge only moves columns: the time column
of each partition must be the same text, row by row, and the columns are put back in the
order of the scenario's `record:` list. The merged file is therefore byte-identical to the
timeseries.csv of a one-process run. Metrics and plots are computed on it once.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from cosim.errors import LinkError
from cosim.recording import column_names
from cosim.scenario.apply import Plan
from cosim.scenario.partitions import Layout


def _columns(path: Path) -> tuple[list[str], list[list[str]]]:
    text = path.read_text(encoding="ascii")
    lines = text.split("\n")[:-1]  # an unterminated last line is incomplete (cosim.recording)
    if not lines:
        raise LinkError(f"{path}: no header")
    rows = [line.split(",") for line in lines]
    return rows[0], rows[1:]


def merge_csv(plan: Plan, lay: Layout, folder: Path) -> Path:
    """Write folder/timeseries.csv from folder/<part>/timeseries.csv (LinkError if they do not
    line up: different instants, or a partition that stopped early)."""
    tables = {p: _columns(folder / p / "timeseries.csv") for p in lay.partitions}
    times = None
    for part, (_, rows) in tables.items():
        column = [r[0] for r in rows]
        if times is None:
            times = column
        elif column != times:
            raise LinkError(f"partition {part} recorded other instants than the first partition")
    spans: dict[tuple[str, str], tuple[str, int, int]] = {}
    for part, (header, _) in tables.items():
        index = {name: i for i, name in enumerate(header)}
        for unit, port in plan.record:
            if lay.owner[unit] != part:
                continue
            size = plan.system.units[unit].description.output(port).size
            first = column_names(f"{unit}.{port}", size)[0]
            spans[unit, port] = (part, index[first], size)
    names = ["time"]
    for unit, port in plan.record:
        names += column_names(f"{unit}.{port}", spans[unit, port][2])
    lines = [",".join(names)]
    for k, t in enumerate(times or []):
        row: list[str] = [t]
        for ref in plan.record:
            part, i, size = spans[ref]
            row += tables[part][1][k][i : i + size]
        lines.append(",".join(row))
    out = folder / "timeseries.csv"
    tmp = folder / f".timeseries.{os.getpid()}.tmp"
    tmp.write_text("\n".join(lines) + "\n", encoding="ascii")
    tmp.replace(out)
    return out


def events_of(csv: Path, plan: Plan) -> dict:
    """name -> raising time in s (None: not raised) from the recorded `<event>.at` columns."""
    from cosim.recording import read_csv

    names = [n for n, e in plan.system.units.items() if e.description.kind == "event"]
    if not names:
        return {}
    rec = read_csv(csv)
    out = {}
    for name in names:
        raised = rec.signals.get(f"{name}.raised")
        at = rec.signals.get(f"{name}.at")
        hit = [] if raised is None else [k for k in range(len(rec)) if raised[k, 0] > 0.5]
        out[name] = float(at[hit[0], 0]) if hit and at is not None else None
    return out


def merge_results(plan: Plan, lay: Layout, folder: Path, codes: dict | None) -> dict:
    """The merged results folder: CSV (if every partition completed), metrics, plots and a
    manifest naming every partition's state, wall time and link statistics."""
    parts = {}
    for part in lay.partitions:
        path = folder / part / "manifest.json"
        m: dict = json.loads(path.read_text()) if path.exists() else {"status": "missing"}
        link: dict = m.get("link", {})
        parts[part] = {
            "status": m.get("status"),
            "wall_time_s": m.get("wall_time_s"),
            "partition_wall_time_s": m.get("partition_wall_time_s"),
            "messages_sent": link.get("messages_sent"),
            "bytes_sent": link.get("bytes_sent"),
            "messages_received": link.get("messages_received"),
            "latency": link.get("latency"),
            "peer_lost": m.get("peer_lost"),
            "terminated_by": m.get("terminated_by"),
            "error": m.get("error"),
            "exit_code": None if codes is None else codes.get(part),
        }
    states = {p["status"] for p in parts.values()}
    if states in ({"completed"}, {"terminated"}):  # an event stops every partition at once
        status = states.pop()
    else:
        status = "peer_lost" if "peer_lost" in states else "failed"
    manifest: dict = {
        "scenario": plan.scenario.name,
        "file": str(plan.file),
        "resolved": plan.data,
        "status": status,
        "partitions": lay.partitions,
        "partitions_run": parts,
    }
    if status == "terminated":  # the event's own partition names it (the others agree)
        named = [(part, p["terminated_by"]) for part, p in parts.items() if p["terminated_by"]]
        own = [b for part, b in named if lay.owner.get(b["unit"]) == part]
        manifest["terminated_by"] = (own or [b for _, b in named] or [None])[0]
    if status in ("completed", "terminated"):
        csv = merge_csv(plan, lay, folder)
        manifest["events"] = events_of(csv, plan)
        manifest["metrics"] = _analyse(plan, csv, folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = folder / "manifest.json"
    out.write_text(json.dumps(manifest, indent=2, default=str) + "\n")
    return manifest


def _analyse(plan: Plan, csv: Path, folder: Path) -> dict:
    from cosim.recording import read_csv
    from cosim.report import write_report

    s = plan.scenario
    if not s.metrics and not s.plots:
        return {}
    rec = read_csv(csv)
    end_s = float(rec.time[-1]) if len(rec) else 0.0
    plots = [p for p in s.plots.values() if p.start < end_s]
    specs = [m for m in s.metrics.values() if m.start < end_s]
    return write_report(folder, rec, specs, plots, s.description or s.name)
