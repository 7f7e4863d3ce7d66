"""Metric and plot windows keyed to an event (`after: <event>`): the window counts from the
instant the run recorded the event at, so a changed scenario cannot silently mis-window it."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.analysis_specs import MetricSpec, PlotSpec, check_metric, check_plot
from cosim.metrics import compute_metric
from cosim.plots import plot_signals
from cosim.recording import Recording


def recording(t_event: float | None, n: int = 200, dt: float = 0.005) -> Recording:
    """e = t (so every window has its own MAE); the event raised at t_event (None: never)."""
    t = np.arange(n) * dt
    raised = np.zeros(n) if t_event is None else (t >= t_event - 1e-12).astype(float)
    at = np.where(raised > 0.5, t_event or 0.0, 0.0)
    signals = {"ref.y": t[:, None].copy(), "trig.raised": raised[:, None], "trig.at": at[:, None]}
    return Recording(t, signals)


def metric(**kw) -> MetricSpec:
    return MetricSpec(name="m", signal="ref.y", stats=("mae",), **kw)


@pytest.mark.parametrize("t_event", [0.3, 0.655])
def test_window_starts_at_the_recorded_event_instant(t_event):
    rec = recording(t_event)
    keyed = compute_metric(rec, metric(after="trig", window=(0,)))
    fixed = compute_metric(rec, metric(window=(round(t_event * 1e9),)))
    assert keyed["window"] == fixed["window"] and keyed["window"][0] == t_event
    assert keyed["components"] == fixed["components"] and keyed["after"] == "trig"
    assert "after" not in fixed  # unkeyed metrics keep their JSON as before


def test_offsets_count_from_the_event_and_follow_it():
    spec = metric(after="trig", window=(100_000_000, 200_000_000))  # [0.1 s, 0.2 s] after it
    early, late = (compute_metric(recording(t), spec) for t in (0.3, 0.6))
    assert early["window"] == pytest.approx([0.4, 0.5]) and late["window"] == pytest.approx(
        [0.7, 0.8]
    )
    assert late["components"]["1"]["mae"] == pytest.approx(early["components"]["1"]["mae"] + 0.3)


def test_an_event_never_raised_is_an_error_naming_it():
    with pytest.raises(ValueError, match="metric 'm': after: event 'trig' was never raised"):
        compute_metric(recording(None), metric(after="trig"))


def test_an_unrecorded_event_is_a_preflight_problem():
    sizes = {"ref.y": 1, "trig.raised": 1}
    assert check_metric(metric(after="trig"), sizes) == [
        ("after", "event 'trig': ['trig.at'] not recorded (the window counts from it)")
    ]
    plot = PlotSpec(name="p", signals=("ref.y",), after="nope")
    assert [k for k, _ in check_plot(plot, sizes)] == ["after"]


def test_plot_window_keyed_to_the_event(tmp_path):
    rec = recording(0.5)
    spec = PlotSpec(name="p", signals=("ref.y",), after="trig", window=(0,))
    path = plot_signals(rec, spec, tmp_path)
    assert path.stat().st_size > 1000
    with pytest.raises(ValueError, match="plot 'p': after: event 'trig' was never raised"):
        plot_signals(recording(None), spec, tmp_path)
