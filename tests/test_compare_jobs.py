"""Comparisons in parallel: `--jobs N` gives the bytes of a run one variant at a time, one
progress line per variant naming it, and one lock and one `.prev` for the whole folder."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from test_compare import BASE, write

from cosim.cli import main
from cosim.compare import run_comparison
from cosim.scenario.apply import plan_scenario
from cosim.time import parse_duration

ROOT = Path(__file__).resolve().parents[1]


def _files(folder: Path) -> dict[str, bytes]:
    """Every file of a results folder but those naming wall times or the folder itself
    (manifests, comparison.json) and the PNGs."""
    skip = ("manifest.json", "comparison.json")
    return {
        str(p.relative_to(folder)): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name not in skip and p.suffix != ".png"
    }


def test_variants_in_processes_write_what_one_at_a_time_writes(tmp_path):
    """A real comparison (Exudyn parallel robot, controller FMUs, camera): every variant's
    timeseries.csv and metrics, and the comparison tables, byte for byte."""
    path = ROOT / "scenarios" / "pbvs_case1.yaml"
    stop = parse_duration("0.3 s")
    one = run_comparison(plan_scenario(path), tmp_path / "one", False, stop, jobs=1)
    two = run_comparison(plan_scenario(path), tmp_path / "two", False, stop, jobs=2)
    assert list(one) == list(two) and len(one) > 1
    a, b = _files(tmp_path / "one"), _files(tmp_path / "two")
    assert sorted(a) == sorted(b) and any(k.endswith("timeseries.csv") for k in a)
    assert [k for k in a if a[k] != b[k]] == []
    assert {n: r.metrics for n, r in one.items()} == {n: r.metrics for n, r in two.items()}
    assert all(r.folder.parent == tmp_path / "two" for r in two.values())


def test_one_lock_and_one_prev_for_the_whole_comparison(tmp_path):
    out = tmp_path / "out"
    for _ in range(2):
        run_comparison(plan_scenario(write(tmp_path, BASE)), out, progress=False, jobs=2)
    assert sorted(os.listdir(tmp_path)) == ["cmp.yaml", "out", "out.lock", "out.prev"]
    inside = sorted(p.name for p in out.iterdir() if p.is_dir())
    assert inside == ["large", "small"]
    assert not [p for p in out.rglob("*") if p.suffix in (".lock", ".prev", ".partial")]


def test_progress_names_each_variant(tmp_path, capfd):
    path = write(tmp_path, BASE)
    code = main(["run", str(path), "-o", str(tmp_path / "out"), "--jobs", "2"])
    assert code == 0
    err = capfd.readouterr().err
    for name in ("small", "large"):
        assert any(line.startswith(f"[cmp/{name}] t = ") for line in err.splitlines()), err


@pytest.mark.parametrize("jobs", ["0", "-1"])
def test_jobs_must_be_positive(tmp_path, capsys, jobs):
    code = main(["run", str(write(tmp_path, BASE)), "-o", str(tmp_path / "o"), "--jobs", jobs])
    assert code == 2 and "--jobs" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
