"""A unit's own stop request in a split run: a third-party FMU that asks to terminate (the
stair model, fmi2Discard + fmi2Terminated / FMI 3 terminateSimulation) on one computer ends
the other computer's partition at the same instant, as one process ends, with the same CSV
bytes and the same `terminated_by` (cosim.links.partition: the stop channel)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from link_testlib import free_port, on_port, run_split
from test_partitions_split import one_process
from thirdparty_build import build

T_END = 0.35  # the stair's requested stop (a 50 ms unit: its step 0.35 .. 0.40 ends at 0.35)


def scenario(tmp: Path, fmi: int) -> tuple[Path, Path]:
    """The stair on `left`, a sinusoid and a table on `right`; nothing of the stair crosses, so
    only the stop channel tells `right` to end."""
    stair = build("stair", fmi)
    (tmp / "ramp.csv").write_text("t,a\n0,0\n0.2,1\n")
    text = f"""
name: stopping
time: {{start: 0 s, stop: 1 s, step: 1 ms}}
units:
  stair: {{kind: fmu, path: {stair}, period: 50 ms, parameters: {{t_end: {T_END}}}}}
  sine: {{kind: sinusoid, period: 1 ms, parameters: {{omega: 4.0}}}}
  tab: {{kind: table, period: 2 ms, options: {{file: ramp.csv}}}}
partitions:
  left: [stair]
  right: [sine, tab]
record: {{period: 1 ms}}
"""
    path = tmp / "stopping.yaml"
    path.write_text(text)
    return path, stair.parent.parent


def manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


@pytest.mark.parametrize("fmi", [2, 3])
def test_an_fmu_that_terminates_on_one_computer_stops_the_other_at_its_instant(tmp_path, fmi):
    base, fmus = scenario(tmp_path, fmi)
    allow = ("--allow-path", str(fmus))
    ref = one_process(base, tmp_path / "one", *allow)
    one = manifest(tmp_path / "one")
    assert one["status"] == "terminated", one.get("error")
    assert one["terminated_by"]["unit"] == "stair"
    assert one["terminated_by"]["time_s"] == pytest.approx(T_END, abs=1e-12)

    split = on_port(tmp_path, base, free_port())
    codes, outs = run_split(split, tmp_path / "split", ["left", "right"], *allow, timeout=120)
    assert codes == [0, 0], outs
    assert (tmp_path / "split" / "timeseries.csv").read_bytes() == ref.read_bytes()
    merged = manifest(tmp_path / "split")
    assert merged["status"] == "terminated"
    assert merged["terminated_by"] == one["terminated_by"]
    for part in ("left", "right"):  # `right` holds no stair: it stopped on the link's word
        m = manifest(tmp_path / "split" / part)
        assert m["status"] == "terminated", m.get("error")
        assert m["terminated_by"]["unit"] == "stair"
        assert m["terminated_by"]["time_s"] == one["terminated_by"]["time_s"]
