"""The metric and plot settings of a scenario, defined once.

`MetricSpec` and `PlotSpec` are at the same time the scenario schema of `metrics.<name>` and
`plots.<name>` (converted strictly by cosim.scenario.strict: unknown keys, wrong types, bad
durations are errors with their key path), what the pre-flight checks against the recorded
signals (`check_metric`, `check_plot`, run by `cosim validate` and before `cosim run`
simulates), and what the analysis computes and draws from (cosim.metrics, cosim.plots, which
run the same checks first). A setting added here is known to all three.

`name` is the entry's key in its section (`metrics: {joint_tracking: ...}`), never a YAML key.
Windows are `[start]` or `[start, stop]` durations; `start` and `stop` give them in seconds.
With `after: <event>` they count from the instant that event was raised, read from the run's
own record (`<event>.raised`, `<event>.at`), so a changed scenario cannot silently mis-window
the table; `bounds(rec)` gives the absolute window of a recorded run.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, get_args

from cosim.time import Duration, to_s

Stat = Literal["mae", "rmse", "rms", "max_abs", "mean", "std"]
STAT_NAMES: tuple[str, ...] = get_args(Stat)
Problems = list[tuple[str, str]]  # (setting, message)


def _setting(default: Any = None, doc: str = "", *, factory: Any = None) -> Any:
    if factory is not None:
        return field(default_factory=factory, metadata={"doc": doc})
    return field(default=default, metadata={"doc": doc})


def entry_name(doc: str) -> Any:
    """The field that holds the entry's key in its section (cosim.scenario.strict fills it)."""
    return field(default="", metadata={"doc": doc, "key": True})


class _Windowed:
    """`window` ([start] or [start, stop], ns) in seconds, from `after`'s instant if set."""

    name: str
    window: tuple[int, ...]
    after: str | None

    @property
    def start(self) -> float:
        return to_s(self.window[0]) if self.window else 0.0

    @property
    def stop(self) -> float | None:
        return to_s(self.window[1]) if len(self.window) > 1 else None

    def bounds(self, rec: Any, what: str) -> tuple[float, float | None]:
        """(start, stop) in s of the run recorded in `rec` (a cosim.recording.Recording):
        `window` itself, or shifted to the instant event `after` was raised (ValueError if
        it never was)."""
        if not self.after:
            return self.start, self.stop
        raised = rec.signal(f"{self.after}.raised")[:, 0]
        if len(raised) == 0 or raised[-1] < 0.5:
            raise ValueError(
                f"{what} {self.name!r}: after: event {self.after!r} was never raised in this run, "
                "so the window has no start"
            )
        t0 = float(rec.signal(f"{self.after}.at")[-1, 0])
        return t0 + self.start, None if self.stop is None else t0 + self.stop

    def _after_problems(self, sizes: Mapping[str, int]) -> Problems:
        if not self.after:
            return []
        missing = [
            f"{self.after}.{p}" for p in ("raised", "at") if f"{self.after}.{p}" not in sizes
        ]
        if missing:
            message = f"event {self.after!r}: {missing} not recorded (the window counts from it)"
            return [("after", message)]
        return []

    def _window_problems(self) -> Problems:
        if len(self.window) > 2:
            return [("window", f"expected [start] or [start, stop], got {len(self.window)} items")]
        if self.stop is not None and self.stop < self.start:
            return [("window", f"stop {self.stop:g} s is before start {self.start:g} s")]
        return []


@dataclass(frozen=True)
class MetricSpec(_Windowed):
    """One metric: statistics of `signal` (or `signal - minus`) per component over a window."""

    name: str = entry_name("key in metrics.json, e.g. joint_tracking")
    signal: str = _setting("", "'unit.port'")
    minus: str | None = _setting(None, "'unit.port': the metric is of signal - minus")
    window: tuple[Duration, ...] = _setting((), "[start] or [start, stop]; () = the whole run")
    after: str | None = _setting(None, "event name: the window counts from its raising instant")
    stats: tuple[Stat, ...] = _setting(("mae", "rmse"), "statistics to report")
    scale: float = _setting(1.0, "multiply before reporting (1000: m -> mm, rad -> 1e-3 rad)")
    unit: str = _setting("", "label of the scaled unit, e.g. '1e-3 rad', 'mm'")
    labels: tuple[str, ...] = _setting((), "per reported component (default '1' .. 'n')")
    wrap_angles: tuple[int, ...] = _setting((), "0-based components wrapped to [-pi, pi)")
    components: tuple[int, ...] = _setting((), "0-based components to report; () = all")
    scales: tuple[float, ...] = _setting((), "per reported component, overrides scale")
    units: tuple[str, ...] = _setting((), "per reported component, overrides unit")

    def references(self) -> list[tuple[str, str]]:
        """(setting, 'unit.port') of every signal the metric reads."""
        return [(k, v) for k, v in (("signal", self.signal), ("minus", self.minus)) if v]


@dataclass(frozen=True)
class PlotSpec(_Windowed):
    """One figure: signals (or differences) per component over a time window."""

    name: str = entry_name("file stem: <name>.png")
    signals: tuple[str, ...] = _setting((), "each 'unit.port' or 'unit.port - unit.port'")
    title: str = _setting("", "figure title")
    ylabel: str = _setting("", "y axis label with unit, e.g. 'Error (1e-3 rad)'")
    window: tuple[Duration, ...] = _setting((), "[start] or [start, stop]; () = the whole run")
    after: str | None = _setting(None, "event name: the window counts from its raising instant")
    scale: float = _setting(1.0, "multiply values before plotting")
    labels: tuple[str, ...] = _setting((), "per component subplot titles")
    legend: tuple[str, ...] = _setting((), "per signal legend entries (default the signal)")
    scales: tuple[float, ...] = _setting((), "per drawn component, overrides scale")
    ylabels: tuple[str, ...] = _setting((), "per drawn component, overrides ylabel")
    wrap_angles: tuple[int, ...] = _setting((), "0-based components wrapped to [-pi, pi)")
    components: tuple[int, ...] = _setting((), "0-based components to draw; () = all")

    def references(self) -> list[tuple[str, str]]:
        """(setting, 'unit.port') of every signal the plot reads (both sides of a difference)."""
        parts = [(i, p.strip()) for i, text in enumerate(self.signals) for p in text.split(" - ")]
        return [(f"signals[{i}]", p) for i, p in parts]


def _unknown(what: str, name: str, sizes: Mapping[str, int]) -> tuple[str, str]:
    return (what, f"unknown signal {name!r} (recorded: {', '.join(sizes) or 'none'})")


def _index_problems(spec: Any, size: int, of: str = "") -> Problems:
    out = []
    for key in ("wrap_angles", "components"):
        bad = [i for i in getattr(spec, key) if not 0 <= i < size]
        if bad:
            out.append((key, f"index {bad[0]} out of range 0..{size - 1}{of}"))
    return out


def _count_problems(spec: Any, keys: tuple[str, ...], n: int, what: str) -> Problems:
    out = []
    for key in keys:
        values = getattr(spec, key)
        if values and len(values) != n:
            out.append((key, f"{len(values)} {key} for {n} {what}"))
    return out


def check_metric(spec: MetricSpec, sizes: Mapping[str, int]) -> Problems:
    """Everything wrong with a metric's settings, given the size of each recorded signal."""
    out = spec._window_problems() + spec._after_problems(sizes)
    unknown = [s for s in spec.stats if s not in STAT_NAMES]
    if unknown or not spec.stats:
        out.append(("stats", f"unknown stats {unknown} (known: {list(STAT_NAMES)})"))
    size = sizes.get(spec.signal)
    if size is None:
        return out + [_unknown("signal", spec.signal, sizes)]
    if spec.minus:
        other = sizes.get(spec.minus)
        if other is None:
            return out + [_unknown("minus", spec.minus, sizes)]
        if other != size:
            message = f"{spec.signal!r} has {size} components, {spec.minus!r} has {other}"
            return out + [("minus", f"size mismatch: {message}")]
    out += _index_problems(spec, size, f" of {spec.signal!r}")
    n = len(spec.components) or size
    out += _count_problems(spec, ("labels", "scales", "units"), n, "reported components")
    if spec.labels and len(set(spec.labels)) != len(spec.labels):
        out.append(("labels", f"labels must be distinct, got {list(spec.labels)}"))
    return out


def check_plot(spec: PlotSpec, sizes: Mapping[str, int]) -> Problems:
    """Everything wrong with a plot's settings, given the size of each recorded signal."""
    if not spec.signals:
        return [("signals", "a plot needs at least one signal")]
    out = spec._window_problems() + spec._after_problems(sizes)
    found: list[tuple[str, int]] = []
    for text in spec.signals:
        parts = [p.strip() for p in text.split(" - ")]
        missing = [p for p in parts if p not in sizes]
        if missing:
            out.append(_unknown("signals", missing[0], sizes))
        elif len({sizes[p] for p in parts}) != 1:
            out.append(("signals", f"size mismatch in {text!r}"))
        else:
            found.append((text, sizes[parts[0]]))
    if len({n for _, n in found}) > 1:
        (a, na), (b, nb) = found[0], next(f for f in found if f[1] != found[0][1])
        out.append(("signals", f"size mismatch: {a!r} has {na} components, {b!r} has {nb}"))
    if not found or out:
        return out
    size = found[0][1]
    out += _index_problems(spec, size)
    out += _count_problems(spec, ("labels", "scales", "ylabels"), len(spec.components) or size,
                           "components")  # fmt: skip
    if spec.legend and len(spec.legend) != len(spec.signals):
        out.append(("legend", f"{len(spec.legend)} legend entries, {len(spec.signals)} lines"))
    return out


def check_spec(spec: MetricSpec | PlotSpec, sizes: Mapping[str, int]) -> Problems:
    """check_metric or check_plot, by the kind of setting."""
    return check_metric(spec, sizes) if isinstance(spec, MetricSpec) else check_plot(spec, sizes)
