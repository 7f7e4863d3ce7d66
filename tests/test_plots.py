"""Plots: the layout (one axes per component), the plotted data, and valid deterministic PNGs."""

from __future__ import annotations

import math

import matplotlib.image as mpimg
import numpy as np
import pytest

from cosim.analysis_specs import MetricSpec, PlotSpec
from cosim.plots import (
    DPI,
    build_comparison_figure,
    build_figure,
    grid_shape,
    plot_comparison,
    plot_signals,
)
from cosim.recording import Recording
from cosim.report import write_report
from cosim.time import NS_PER_S as S

N = 201
JOINTS = tuple(f"Joint {i}" for i in range(1, 7))


def recording(gain: float = 1.0) -> Recording:
    t = np.arange(N) * 5_000_000 / 1e9  # 5 ms steps over 1 s
    qd = np.column_stack([0.3 * np.sin(2 * math.pi * t + k) for k in range(6)])
    q = qd - gain * 1e-3 * np.cos(2 * math.pi * t)[:, None] * np.arange(1, 7)
    return Recording(t, {"ref.q_d": qd, "robot.q": q, "ref.x": np.zeros((N, 3))})


ERROR = PlotSpec(
    "joint_error", ("ref.q_d - robot.q",), title="Joint tracking error",
    ylabel="Error (1e-3 rad)", scale=1e3, labels=JOINTS,
)  # fmt: skip


@pytest.mark.parametrize(("n", "shape"), [(1, (1, 1)), (3, (3, 1)), (5, (3, 2)), (6, (3, 2))])
def test_grid_shape(n, shape):
    assert grid_shape(n) == shape


def test_one_axes_per_component_with_the_scaled_difference():
    fig = build_figure(recording(), ERROR)
    axes = fig.axes
    assert len(axes) == 6
    assert [ax.get_title() for ax in axes] == list(JOINTS)
    rec = recording()
    expected = (rec.signal("ref.q_d") - rec.signal("robot.q")) * 1e3
    for k, ax in enumerate(axes):
        (line,) = ax.get_lines()
        np.testing.assert_allclose(line.get_xdata(), rec.time)
        np.testing.assert_allclose(line.get_ydata(), expected[:, k])
        # e_k = (k + 1) 1e-3 cos(2 pi t): amplitude k + 1 in 1e-3 rad
        assert np.max(np.abs(line.get_ydata())) == pytest.approx(k + 1)
        assert ax.get_ylabel() == "Error (1e-3 rad)"
    assert {ax.get_xlabel() for ax in axes[4:]} == {"Time (s)"}


def test_components_window_and_two_signals_per_axes():
    spec = PlotSpec("track", ("ref.q_d", "robot.q"), window=(S // 2,), components=(0, 2, 4, 5, 1))
    fig = build_figure(recording(), spec)
    assert len(fig.axes) == 5  # 3 x 2 grid, the unused slot removed
    assert fig.axes[1].get_title() == "Component 3"
    for ax in fig.axes:
        assert len(ax.get_lines()) == 2
        assert ax.get_lines()[0].get_xdata()[0] == 0.5


def test_per_component_scales_and_ylabels():
    spec = PlotSpec(
        "pose", ("ref.q_d - robot.q",), components=(0, 3), scales=(1e3, 1.0),
        ylabels=("Error (mm)", "Error (rad)"),
    )  # fmt: skip
    first, second = build_figure(recording(), spec).axes
    assert (first.get_ylabel(), second.get_ylabel()) == ("Error (mm)", "Error (rad)")
    assert np.max(np.abs(first.get_lines()[0].get_ydata())) == pytest.approx(1.0)
    assert np.max(np.abs(second.get_lines()[0].get_ydata())) == pytest.approx(4e-3)


def test_comparison_has_one_line_per_run_in_order():
    recs = {"DRNN-ASMC": recording(0.5), "SMC": recording(1.0)}
    fig = build_comparison_figure(recs, ERROR)
    assert len(fig.axes) == 6
    for k, ax in enumerate(fig.axes):
        drnn, smc = (np.max(np.abs(line.get_ydata())) for line in ax.get_lines())
        assert smc == pytest.approx(2 * drnn) and smc == pytest.approx(k + 1)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["DRNN-ASMC", "SMC"]


def test_png_files_are_valid_and_deterministic(tmp_path):
    path = plot_signals(recording(), ERROR, tmp_path / "a")
    assert path.name == "joint_error.png"
    image = mpimg.imread(path)
    height, width = image.shape[:2]
    assert width == pytest.approx(7.0 * DPI, abs=2)  # the figure width in pixels
    assert 2 * height > width > height / 2
    assert np.std(image[..., :3]) > 0.05  # something is drawn
    again = plot_signals(recording(), ERROR, tmp_path / "b")
    assert again.read_bytes() == path.read_bytes()
    cmp = plot_comparison({"A": recording(0.5), "B": recording()}, ERROR, tmp_path)
    assert mpimg.imread(cmp).shape[1] == width


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        (PlotSpec("p", ("ref.q_d - ref.x",)), "size mismatch"),
        (PlotSpec("p", ("ref.q_d", "ref.x")), "size mismatch"),
        (PlotSpec("p", ("robot.qd",)), "unknown signal"),
        (PlotSpec("p", ("robot.q",), window=(2 * S,)), "no samples"),
        (PlotSpec("p", ("robot.q",), labels=("a", "b")), "labels"),
        (PlotSpec("p", ("robot.q",), scales=(1.0,)), "scales"),
        (PlotSpec("p", ("robot.q",), ylabels=("a",)), "ylabels"),
    ],
)
def test_bad_plot_specs_raise_value_error(spec, message):
    with pytest.raises(ValueError, match=message):
        build_figure(recording(), spec)


def test_write_report_fills_a_results_folder(tmp_path):
    metric = MetricSpec("joints", "ref.q_d", "robot.q", scale=1e3, unit="1e-3 rad", labels=JOINTS)
    values = write_report(tmp_path, recording(), [metric], [ERROR], title="Run")
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "joint_error.png",
        "metrics.json",
        "metrics.md",
    ]
    # e_k = (k + 1) 1e-3 cos(2 pi t): 200 samples of one whole period (sum cos^2 = 100) plus
    # the end sample cos(2 pi) = 1, so RMSE = (k + 1) sqrt(101 / 201) in 1e-3 rad
    rmse = [values["joints"]["components"][j]["rmse"] for j in JOINTS]
    np.testing.assert_allclose(rmse, np.arange(1, 7) * math.sqrt(101 / 201), rtol=1e-12)
    with pytest.raises(ValueError, match="distinct"):
        write_report(tmp_path / "x", recording(), [], [ERROR, ERROR])
    assert not (tmp_path / "x").exists()
