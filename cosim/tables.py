"""Markdown tables of metrics: one run (metrics.md), and controllers side by side.

The comparison layout is that of the thesis' Tables 4.3, 5.1-5.3 and 6.1-6.2: one row per
component and index ("Joint 1 | MAE"), one column per controller, values in the metric's
scaled unit. Numbers are printed with `format_number`, so a table and metrics.json agree.
Tables read metrics dicts only (cosim.metrics makes them); they import nothing of the toolkit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

STAT_TITLES = {
    "mae": "MAE",
    "rmse": "RMSE",
    "rms": "RMS",
    "max_abs": "Max abs",
    "mean": "Mean",
    "std": "Std",
}

MISSING = "n/a"


def format_number(value: float | None) -> str:
    """A metric value as printed in tables: 4 significant digits; None (non-finite) -> n/a."""
    if value is None:
        return MISSING
    return f"{value:.4g}"


def stat_title(stat: str) -> str:
    return STAT_TITLES.get(stat, stat)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(_cell(c) for c in cells) + " |"


def _rule(n_text: int, n_numbers: int) -> str:
    return "|" + "---|" * n_text + "---:|" * n_numbers


def _label_column(units: Mapping[str, str], labels: Sequence[str]) -> tuple[str, list[str]]:
    """Header and row labels: a common unit goes in the header, mixed units in each row."""
    used = {units.get(label, "") for label in labels}
    if len(used) <= 1:
        unit = used.pop() if used else ""
        return (f"Component ({unit})" if unit else "Component"), list(labels)
    rows = [f"{label} ({units[label]})" if units.get(label) else label for label in labels]
    return "Component", rows


def _describe(name: str, metric: Mapping) -> str:
    what = f"`{metric['signal']}`"
    if metric.get("minus"):
        what = f"`{metric['signal']} - {metric['minus']}`"
    start, stop = metric["window"]
    since = f" (from event `{metric['after']}`)" if metric.get("after") else ""
    return f"{what} over [{start:g}, {stop:g}] s{since}, {metric['samples']} samples."


def metric_table(name: str, metric: Mapping) -> str:
    """One metric: rows = components, columns = stats."""
    stats = list(metric.get("stats") or next(iter(metric["components"].values()), {}))
    labels = list(metric["components"])
    header, rows = _label_column(metric.get("units", {}), labels)
    lines = [_row([header] + [stat_title(s) for s in stats]), _rule(1, len(stats))]
    for label, row_label in zip(labels, rows, strict=True):
        values = metric["components"][label]
        lines.append(_row([row_label] + [format_number(values.get(s)) for s in stats]))
    return "\n".join(lines)


def metrics_markdown(metrics: Mapping[str, Mapping], title: str) -> str:
    """A markdown document: the title, then one section and table per metric."""
    parts = [f"# {title}", ""]
    for name, metric in metrics.items():
        parts += [f"## {name}", "", _describe(name, metric), "", metric_table(name, metric), ""]
    return "\n".join(parts)


def _component_units(runs: Mapping[str, Mapping], metric: str) -> tuple[list[str], dict]:
    """Components in first-seen order and their unit, checking that the runs agree on units."""
    labels: list[str] = []
    units: dict[str, str] = {}
    for run, metrics in runs.items():
        if metric not in metrics:
            continue
        entry = metrics[metric]
        run_units = entry.get("units") or dict.fromkeys(entry["components"], entry.get("unit", ""))
        for label in entry["components"]:
            unit = run_units.get(label, "")
            if label not in units:
                labels.append(label)
                units[label] = unit
            elif units[label] != unit:
                raise ValueError(
                    f"metric {metric!r}, component {label!r}: run {run!r} reports in "
                    f"{unit!r}, another run in {units[label]!r}"
                )
    return labels, units


def comparison_table(
    runs: Mapping[str, Mapping],
    metric: str,
    stats: Sequence[str] = ("mae", "rmse"),
    title: str = "",
) -> str:
    """Controllers side by side: rows component x stat, columns the runs in the given order.

    `runs` maps a controller name to the metrics dict of its run. A run without the metric (or a
    component, or a stat) shows n/a; ValueError if no run has the metric or units disagree.
    """
    if not any(metric in m for m in runs.values()):
        raise ValueError(f"no run has metric {metric!r} (runs: {', '.join(runs) or 'none'})")
    labels, units = _component_units(runs, metric)
    header, row_labels = _label_column(units, labels)
    lines = [f"### {title}", ""] if title else []
    lines += [_row([header, "Index", *runs]), _rule(2, len(runs))]
    for label, row_label in zip(labels, row_labels, strict=True):
        for stat in stats:
            cells = [row_label, stat_title(stat)]
            for metrics in runs.values():
                values = metrics.get(metric, {}).get("components", {}).get(label, {})
                cells.append(format_number(values.get(stat)))
            lines.append(_row(cells))
    return "\n".join(lines) + "\n"


def rank_runs(runs: Mapping[str, Mapping], metric: str, stat: str = "mae") -> list[str]:
    """Run names ordered best first by the mean of `stat` over the metric's components.

    This is the order the thesis reports (e.g. DRNN-ASMC < RNN-ASMC < RBF-ASMC < SMC); runs
    with a missing or non-finite value come last, in their given order.
    """

    def score(name: str) -> float:
        entry = runs[name].get(metric)
        if not entry:
            return float("inf")
        values = [c.get(stat) for c in entry["components"].values()]
        if not values or any(v is None for v in values):
            return float("inf")
        return sum(values) / len(values)

    return sorted(runs, key=score)
