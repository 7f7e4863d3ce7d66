"""PNG figures of a run: one subplot per component, like the thesis' tracking-error figures.

Six components (joints, or pose x, y, z, alpha, beta, gamma) are laid out in a 3 x 2 grid as in
Figures 4.10 and 6.7-6.8; each signal of a PlotSpec is one line, time in seconds on the x axis.
`plot_comparison` draws the same layout with one line per run (controller comparisons).

Rendering uses the Agg backend and Figure objects without pyplot: no display, no global figure
state, and the same input gives the same file (PNG metadata carries no timestamp).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from cosim.analysis_specs import PlotSpec, check_plot  # noqa: E402
from cosim.metrics import wrap_to_pi  # noqa: E402
from cosim.recording import Recording  # noqa: E402
from cosim.results_folder import child  # noqa: E402

DPI = 200
COLUMN_WIDTH_IN = 7.0  # two-column paper text width
ROW_HEIGHT_IN = 1.9
LINE_STYLES = ("-", "--", "-.", ":")  # lines stay distinguishable when printed in grey


def grid_shape(n: int) -> tuple[int, int]:
    """(rows, columns): up to 3 components stacked, more in two columns (6 -> 3 x 2)."""
    if n < 1:
        raise ValueError("a plot needs at least one component")
    cols = 1 if n <= 3 else 2
    return math.ceil(n / cols), cols


def _raise_first(spec: PlotSpec, problems: list[tuple[str, str]]) -> None:
    if problems:
        key, message = problems[0]
        raise ValueError(f"plot {spec.name!r}: {key}: {message}")


def _sizes(rec: Recording) -> dict[str, int]:
    return {name: values.shape[1] for name, values in rec.signals.items()}


def _series(rec: Recording, spec: PlotSpec) -> tuple[np.ndarray, list[np.ndarray], list[int]]:
    """Time, one (n, size) array per signal (windowed, wrapped, scaled) and the components."""
    _raise_first(spec, check_plot(spec, _sizes(rec)))
    start, stop = spec.bounds(rec, "plot")
    window = rec.window(start, stop)
    if len(window) == 0:
        raise ValueError(f"plot {spec.name!r}: no samples in window [{start}, {stop}] s")
    arrays = [window.evaluate(s) for s in spec.signals]
    chosen = list(spec.components) or list(range(arrays[0].shape[1]))
    scale = np.asarray(spec.scales, dtype=float) if spec.scales else spec.scale
    out = []
    for a in arrays:
        a = a.copy()
        for i in spec.wrap_angles:
            a[:, i] = wrap_to_pi(a[:, i])
        out.append(a[:, chosen] * scale)
    return window.time, out, chosen


def _figure(
    spec: PlotSpec, lines: Sequence[tuple[str, np.ndarray, np.ndarray]], chosen: list[int]
) -> Figure:
    """Lay out one axes per component; `lines` holds (legend label, time, (n, size) values)."""
    n = len(chosen)
    titles = spec.labels or tuple(f"Component {i + 1}" for i in chosen)
    rows, cols = grid_shape(n)
    fig = Figure(figsize=(COLUMN_WIDTH_IN, ROW_HEIGHT_IN * rows + 0.5), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False).ravel()
    for ax in axes[n:]:
        ax.remove()
    for k, ax in enumerate(axes[:n]):
        for j, (label, t, values) in enumerate(lines):
            style = LINE_STYLES[j % len(LINE_STYLES)]
            ax.plot(t, values[:, k], linestyle=style, linewidth=0.9, label=label)
        ax.set_title(titles[k], fontsize=9)
        ax.set_ylabel(spec.ylabels[k] if spec.ylabels else spec.ylabel, fontsize=8)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.tick_params(labelsize=7)
        ax.margins(x=0)
        if k >= n - cols:  # bottom axes of each column carry the time label
            ax.set_xlabel("Time (s)", fontsize=8)
            ax.tick_params(labelbottom=True)
    if len(lines) > 1 or spec.legend:
        handles, texts = axes[0].get_legend_handles_labels()
        fig.legend(handles, texts, loc="outside lower center", ncols=min(len(lines), 6), fontsize=8)
    if spec.title:
        fig.suptitle(spec.title, fontsize=10)
    return fig


def build_figure(rec: Recording, spec: PlotSpec) -> Figure:
    """The figure of one run (not saved): each signal of the spec one line per subplot."""
    t, arrays, chosen = _series(rec, spec)
    legend = spec.legend or spec.signals
    return _figure(spec, [(lbl, t, a) for lbl, a in zip(legend, arrays, strict=True)], chosen)


def build_comparison_figure(recs: Mapping[str, Recording], spec: PlotSpec) -> Figure:
    """The figure of several runs (not saved): one line per run (and signal), run order kept."""
    if not recs:
        raise ValueError(f"plot {spec.name!r}: no runs to compare")
    lines = []
    chosen: list[int] = []
    for run, rec in recs.items():
        t, arrays, chosen = _series(rec, spec)
        for k, a in enumerate(arrays):
            label = run if len(arrays) == 1 else f"{run}: {(spec.legend or spec.signals)[k]}"
            lines.append((label, t, a))
    sizes = {a.shape[1] for _, _, a in lines}
    if len(sizes) != 1:
        raise ValueError(f"plot {spec.name!r}: runs differ in component count {sorted(sizes)}")
    return _figure(spec, lines, chosen)


def save_figure(fig: Figure, folder: str | Path, name: str) -> Path:
    """Write <folder>/<name>.png (no timestamp metadata) and return its path."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = child(folder, name, ".png")
    fig.savefig(path, dpi=DPI, metadata={"Software": None})
    return path


def plot_signals(rec: Recording, spec: PlotSpec, folder: str | Path) -> Path:
    """Draw one run's figure into <folder>/<spec.name>.png."""
    return save_figure(build_figure(rec, spec), folder, spec.name)


def plot_comparison(recs: Mapping[str, Recording], spec: PlotSpec, folder: str | Path) -> Path:
    """Draw the comparison figure of several runs into <folder>/<spec.name>.png."""
    return save_figure(build_comparison_figure(recs, spec), folder, spec.name)
