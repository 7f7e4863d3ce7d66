"""Error indexes of a recorded run: MAE, RMSE, RMS and friends per component over a window.

These are the indexes of the thesis' tables (Tables 4.1-4.3, 5.1-5.3, 6.1-6.2): for a tracking
error e_k = signal_k - minus_k over the N samples of a window,

    MAE  = (1/N) sum |e_k|            RMSE = sqrt((1/N) sum e_k^2)

and RMS (the same formula) for control signals such as torques. Samples are the recorded rows,
so a uniformly recorded run gives the time average; the window excludes the transient when the
thesis reports "after convergence" (Table 5.1).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from cosim.analysis_specs import STAT_NAMES, MetricSpec, check_metric
from cosim.recording import Recording, difference

__all__ = ["STATS", "MetricSpec", "check_metric", "compute_metric", "compute_metrics"]

STATS: dict[str, Callable[[np.ndarray], float]] = {
    "mae": lambda e: float(np.mean(np.abs(e))),
    "rmse": lambda e: float(np.sqrt(np.mean(e * e))),
    "rms": lambda e: float(np.sqrt(np.mean(e * e))),
    "max_abs": lambda e: float(np.max(np.abs(e))),
    "mean": lambda e: float(np.mean(e)),
    "std": lambda e: float(np.std(e)),  # population std (ddof=0), consistent with RMS
}
assert tuple(STATS) == STAT_NAMES, "every statistic of the schema (analysis_specs.Stat) is here"


def wrap_to_pi(values: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-pi, pi): an error of 2 pi - 0.1 rad is -0.1 rad."""
    return (values + math.pi) % (2.0 * math.pi) - math.pi


def error_signal(
    rec: Recording, signal: str, minus: str | None = None, wrap_angles: Sequence[int] = ()
) -> np.ndarray:
    """signal (or signal - minus) as (n, size), with the given components wrapped to [-pi, pi)."""
    values = difference(rec, signal, minus) if minus else rec.signal(signal).copy()
    size = values.shape[1]
    for i in wrap_angles:
        if not 0 <= i < size:
            raise ValueError(f"wrap_angles index {i} out of range for {signal!r} (size {size})")
        values[:, i] = wrap_to_pi(values[:, i])
    return values


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


def compute_metric(rec: Recording, spec: MetricSpec) -> dict:
    """One metric as a JSON-ready dict (see compute_metrics). Raises ValueError on bad specs."""
    sizes = {name: values.shape[1] for name, values in rec.signals.items()}
    problems = check_metric(spec, sizes)
    if problems:
        key, message = problems[0]
        raise ValueError(f"metric {spec.name!r}: {key}: {message}")
    start, stop = spec.bounds(rec, "metric")
    window = rec.window(start, stop)
    if len(window) == 0:
        raise ValueError(
            f"metric {spec.name!r}: no samples in window [{start}, {stop}] s "
            f"(recording covers [{_span(rec)}] s)"
        )
    values = error_signal(window, spec.signal, spec.minus, spec.wrap_angles)
    chosen = list(spec.components) or list(range(values.shape[1]))
    n = len(chosen)
    labels = list(spec.labels) or [str(i + 1) for i in chosen]
    scales = list(spec.scales) or [spec.scale] * n
    units = list(spec.units) or [spec.unit] * n
    components = {}
    for label, i, scale in zip(labels, chosen, scales, strict=True):
        e = values[:, i] * scale
        components[label] = {s: _finite(STATS[s](e)) for s in spec.stats}
    out = {
        "signal": spec.signal,
        "minus": spec.minus,
        "window": [start, float(window.time[-1])],
        "unit": units[0] if len(set(units)) == 1 else "",  # "" = mixed, see "units"
        "units": dict(zip(labels, units, strict=True)),
        "samples": len(window),
        "stats": list(spec.stats),
        "components": components,
    }
    if spec.after:  # the window counts from this event's instant (only then: same JSON as before)
        out["after"] = spec.after
    return out


def compute_metrics(rec: Recording, specs: Sequence[MetricSpec]) -> dict:
    """Metrics of a run, JSON-ready and in spec order::

    {name: {"signal", "minus", "window": [start, time of the last sample used], "unit",
            "units": {label: unit}, "samples": n, "stats": [...],
            "components": {label: {stat: value}}}}

    Values are in the scaled unit; a non-finite value (a diverged run) is None (JSON null).
    """
    names = [s.name for s in specs]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ValueError(f"metric names must be distinct, repeated: {duplicates}")
    return {spec.name: compute_metric(rec, spec) for spec in specs}


def _span(rec: Recording) -> str:
    if len(rec) == 0:
        return "empty"
    return f"{rec.time[0]:g}, {rec.time[-1]:g}"
