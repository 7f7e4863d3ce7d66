"""Scenario metric/plot sections -> the analysis specs of cosim.metrics and cosim.plots."""

from __future__ import annotations

from collections.abc import Sequence

from cosim.metrics import MetricSpec
from cosim.plots import PlotSpec
from cosim.scenario.schema import Scenario
from cosim.time import to_s


def _window(window: Sequence[int]) -> tuple[float, float | None]:
    start = to_s(window[0]) if window else 0.0
    stop = to_s(window[1]) if len(window) > 1 else None
    return start, stop


def metric_specs(s: Scenario) -> list[MetricSpec]:
    specs = []
    for name, m in s.metrics.items():
        start, stop = _window(m.window)
        specs.append(
            MetricSpec(
                name=name,
                signal=m.signal,
                minus=m.minus,
                start=start,
                stop=stop,
                stats=tuple(m.stats),
                scale=m.scale,
                unit=m.unit,
                labels=tuple(m.labels),
                wrap_angles=tuple(m.wrap_angles),
                components=tuple(m.components),
                scales=tuple(m.scales),
                units=tuple(m.units),
            )
        )
    return specs


def plot_specs(s: Scenario) -> list[PlotSpec]:
    specs = []
    for name, p in s.plots.items():
        start, stop = _window(p.window)
        specs.append(
            PlotSpec(
                name=name,
                signals=tuple(p.signals),
                title=p.title,
                ylabel=p.ylabel,
                start=start,
                stop=stop,
                scale=p.scale,
                labels=tuple(p.labels),
                legend=tuple(p.legend),
                wrap_angles=tuple(p.wrap_angles),
                components=tuple(p.components),
                scales=tuple(p.scales),
                ylabels=tuple(p.ylabels),
            )
        )
    return specs
