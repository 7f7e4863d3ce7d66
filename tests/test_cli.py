"""The command line: help with examples, describe, validate exit codes, export."""

from __future__ import annotations

import pytest

from cosim.cli import main

SCENARIOS = "scenarios"


def test_help_of_every_verb_shows_examples(capsys):
    for argv in ([], ["run"], ["validate"], ["export"], ["describe"]):
        with pytest.raises(SystemExit):
            main([*argv, "--help"])
        out = capsys.readouterr().out
        assert "example" in out and "cosim " in out


def test_describe_shows_ports_sizes_units_and_defaults(capsys):
    assert main(["describe", "serial_robot"]) == 0
    out = capsys.readouterr().out
    assert "tau[6]             N.m" in out and "q0[6]" in out and "(default 0)" in out
    assert "no feedthrough" in out
    assert main(["describe", "sinusoid", "--option", "size=3"]) == 0
    assert "amplitude[3]" in capsys.readouterr().out
    assert main(["describe", "pid"]) == 0
    assert "kp[6]" in capsys.readouterr().out
    assert main(["describe", "nope"]) == 1
    assert "nothing named 'nope'" in capsys.readouterr().err


def test_validate_exit_codes(tmp_path, capsys):
    assert main(["validate", f"{SCENARIOS}/serial_smc.yaml"]) == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text("time: {stop: 1 s}\nunits: {a: {kind: konst}}\n")
    assert main(["validate", str(bad)]) == 1
    assert "units.a.kind" in capsys.readouterr().err


def test_export_writes_a_loadable_fmu(tmp_path, capsys):
    from fmpy import read_model_description

    assert main(["export", "pid", "--fmi", "3", "-o", str(tmp_path)]) == 0
    path = tmp_path / "pid_fmi3.fmu"
    assert str(path) in capsys.readouterr().out
    assert read_model_description(str(path)).fmiVersion == "3.0"
