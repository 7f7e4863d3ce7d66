"""Bad partitions and link sections are rejected by `cosim validate`, each with its key path."""

from __future__ import annotations

import pytest
import yaml

from cosim.cli import main

BASE = {
    "name": "bad",
    "time": {"stop": "0.1 s"},
    "units": {
        "a": {"kind": "sinusoid"},
        "b": {"kind": "table", "options": {"file": "t.csv", "start_input": True}},
    },
    "events": {"e": {"when": "a.y >= 0.5"}},
    "connections": ["e.raised -> b.start"],
    "partitions": {"one": ["a", "e"], "two": ["b"]},
    "link": {"zenoh": {"listen": {"two": ["tcp/127.0.0.1:7447"]}}},
}


def check(tmp_path, capsys, change) -> str:
    (tmp_path / "t.csv").write_text("t,y\n0,0\n1,1\n")
    data = yaml.safe_load(yaml.safe_dump(BASE))
    change(data)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    code = main(["validate", str(path)])
    err = capsys.readouterr().err
    return err if code == 1 else ""


def _loop(d):  # e reads b, b starts on e: feedthrough both, across the link, no delay
    d["connections"] = ["e.raised -> b.start"]
    d["events"]["e"]["when"] = "b.y[0] >= 0.5"
    d["partitions"] = {"one": ["a", "e"], "two": ["b"]}


CASES = {
    "unit in two partitions": (
        lambda d: d["partitions"]["two"].append("a"),
        "partitions.two[1]: unit 'a' is already in one",
    ),
    "unit in none": (
        lambda d: d["partitions"]["one"].remove("a"),
        "partitions: unit 'a' is in no partition",
    ),
    "loop across the link": (_loop, "partitions: a loop across the link between one and two"),
    "endpoint that does not parse": (
        lambda d: d["link"]["zenoh"]["listen"].update(two=["tcp/127.0.0.1"]),
        "link.zenoh.listen.two[0]: endpoint 'tcp/127.0.0.1': expected PROTOCOL/HOST:PORT",
    ),
    "unknown protocol": (
        lambda d: d["link"]["zenoh"].update(connect={"one": ["carrier/pigeon:1"]}),
        "link.zenoh.connect.one[0]: endpoint 'carrier/pigeon:1'",
    ),
    "TLS files that do not exist": (
        lambda d: d["link"]["zenoh"].update(
            listen={"two": ["tls/127.0.0.1:7447"]},
            tls={"root_ca": "ca.pem", "cert": "{part}.pem", "key": "{part}.key"},
        ),
        "link.zenoh.tls.root_ca: no such file:",
    ),
    "unknown link key": (
        lambda d: d["link"]["zenoh"].update(leese="1 s"),
        "link.zenoh.leese: unknown key 'leese'",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_partition_input_is_rejected_with_its_key_path(tmp_path, capsys, case):
    change, expected = CASES[case]
    err = check(tmp_path, capsys, change)
    assert expected in err, err


def test_the_base_is_valid_and_the_loop_with_a_delay_is_accepted(tmp_path, capsys):
    assert check(tmp_path, capsys, lambda d: None) == ""

    def delayed(d):
        _loop(d)
        d["connections"] = [{"src": "e.raised", "dst": "b.start", "delay": True}]

    assert check(tmp_path, capsys, delayed) == ""
