"""Split runs beyond two partitions on one host: an event on one computer that stops the
others at its instant, three partitions as three processes, and the two-host `--merge` path
(each partition into its own results folder, gathered by hand). Every CSV is byte-identical
to the one-process run of the same scenario."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import yaml
from link_testlib import cosim, finish, free_port, on_port, run_split
from test_partitions_split import one_process, topology

from cosim.cli import main
from cosim.recording import read_csv

# a 7 ms event on `left` (with `sine`): sin(4 t) <= 0.9 from t = 0.5054 s on; not before 0.3 s
HALT = {"when": "sine.y <= 0.9", "at": "0.3 s", "period": "7 ms", "action": "stop"}
T_HALT = 0.511  # the first 7 ms instant at or after 0.5054 s


def with_halt(tmp: Path) -> Path:
    path = topology(tmp)
    data = yaml.safe_load(path.read_text())
    data["events"]["halt"] = HALT
    data["partitions"]["left"].append("halt")
    out = tmp / "halting.yaml"
    out.write_text(yaml.safe_dump(data, sort_keys=False))
    return out


def manifest(folder: Path) -> dict:
    return json.loads((folder / "manifest.json").read_text())


def test_an_event_on_one_computer_stops_the_other_at_its_instant(tmp_path):
    base = with_halt(tmp_path)
    ref = one_process(base, tmp_path / "one")
    one = manifest(tmp_path / "one")
    assert one["status"] == "terminated" and one["terminated_by"]["time_s"] == T_HALT
    assert read_csv(ref).time[-1] == T_HALT

    scenario = on_port(tmp_path, base, free_port())
    codes, outs = run_split(scenario, tmp_path / "split", ["left", "right"], timeout=120)
    assert codes == [0, 0], outs
    assert (tmp_path / "split" / "timeseries.csv").read_bytes() == ref.read_bytes()
    merged = manifest(tmp_path / "split")
    assert merged["status"] == "terminated"
    assert merged["terminated_by"] == one["terminated_by"]
    for part in ("left", "right"):  # `right` has no `halt`: it stopped on the proxy's word
        m = manifest(tmp_path / "split" / part)
        assert m["status"] == "terminated" and m["terminated_by"]["time_s"] == T_HALT
        assert m["terminated_by"]["unit"] == "halt"


def three_partitions(tmp: Path, ports: tuple[int, int]) -> Path:
    """The multi-rate topology on three computers; every pair of them exchanges values:
    left -> right (rise, sine), left -> mid (rise), right -> mid (fall, delayed)."""
    data = yaml.safe_load(topology(tmp).read_text())
    data["partitions"] = {
        "left": ["sine", "rise"],
        "mid": ["tab2", "seen"],
        "right": ["tab", "fall", "late"],
    }
    a, b = (f"tcp/127.0.0.1:{p}" for p in ports)
    data["link"] = {
        "zenoh": {
            "listen": {"right": [a], "mid": [b]},
            "connect": {"mid": [a], "left": [a, b]},
            "lease": "1 s",
            "wait": "60 s",
        }
    }
    path = tmp / "three.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_three_partitions_as_three_processes_are_byte_identical(tmp_path):
    scenario = three_partitions(tmp_path, (free_port(), free_port()))
    ref = one_process(scenario, tmp_path / "one")  # the same file: `partitions:` unused there
    assert ref.read_bytes() == one_process(topology(tmp_path), tmp_path / "plain").read_bytes()
    codes, outs = run_split(scenario, tmp_path / "split", ["left", "mid", "right"], timeout=180)
    assert codes == [0, 0, 0], outs
    assert (tmp_path / "split" / "timeseries.csv").read_bytes() == ref.read_bytes()
    m = manifest(tmp_path / "split")
    assert m["status"] == "completed" and set(m["partitions_run"]) == {"left", "mid", "right"}
    for part in ("left", "mid", "right"):
        mine = manifest(tmp_path / "split" / part)
        assert mine["link"]["messages_received"] > 0 and mine["link"]["decode_errors"] == {}
        assert sorted(mine["peers"]) == sorted({"left", "mid", "right"} - {part})


def test_two_hosts_each_with_its_own_folder_merge_to_the_one_process_csv(tmp_path, capsys):
    """As on two hosts: each partition writes its own results folder; the user copies one
    partition's folder next to the other's and runs `--merge`."""
    base = topology(tmp_path)
    scenario = on_port(tmp_path, base, free_port())
    ref = one_process(base, tmp_path / "one")
    hosts = {part: tmp_path / f"host_{part}" for part in ("left", "right")}
    procs = [
        cosim("run", str(scenario), "--part", part, "-o", str(folder), "-q")
        for part, folder in hosts.items()
    ]
    outs = finish(procs, 120)
    assert [p.returncode for p in procs] == [0, 0], outs
    assert "run --merge" in outs[0]  # the first partition says how to gather the results
    assert not (hosts["left"] / "timeseries.csv").exists()
    shutil.copytree(hosts["right"] / "right", hosts["left"] / "right")
    assert main(["run", str(scenario), "--merge", "-o", str(hosts["left"])]) == 0
    assert (hosts["left"] / "timeseries.csv").read_bytes() == ref.read_bytes()
    m = manifest(hosts["left"])
    assert m["status"] == "completed"
    assert {p: v["status"] for p, v in m["partitions_run"].items()} == {
        "left": "completed",
        "right": "completed",
    }
    assert "completed" in capsys.readouterr().out
