"""The command line: help with examples, describe, validate exit codes, export."""

from __future__ import annotations

import json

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
    assert main(["describe", "nope"]) == 2  # a usage mistake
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


SHORT = """
name: short
time: {stop: 20 ms, step: 1 ms}
units:
  ref: {kind: sinusoid, options: {size: 2}, parameters: {omega: 3}}
metrics:
  late: {signal: ref.y, window: [10 ms]}
"""


@pytest.mark.parametrize("stop", ["2x", "-1s", "0s", "1e999 s"])
def test_a_bad_stop_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, stop):
    path = tmp_path / "s.yaml"
    path.write_text(SHORT)
    out = tmp_path / "out"
    assert main(["run", str(path), f"--stop={stop}", "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --stop") and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists() and list(tmp_path.iterdir()) == [path]


def test_describe_of_a_kind_needing_options_is_one_line(capsys):
    assert main(["describe", "table"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--option" in err
    assert main(["describe", "sinusoid", "--option", "size"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


def test_debug_shows_the_traceback():
    with pytest.raises(Exception, match="nothing named 'nope'"):
        main(["describe", "nope", "--debug"])


def test_a_metric_past_the_stop_is_named_not_skipped_silently(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(SHORT)
    out = tmp_path / "out"
    assert main(["run", str(path), "--stop", "5 ms", "-o", str(out), "-q"]) == 0
    err = capsys.readouterr().err
    assert "metric 'late' skipped" in err and "10 ms" not in err and "0.01 s" in err
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["skipped"] and "late" in manifest["skipped"][0]


def test_unknown_variant_is_a_usage_error(tmp_path, capsys):
    path = tmp_path / "s.yaml"
    path.write_text(SHORT)
    assert main(["run", str(path), "--variant", "x", "-q", "-o", str(tmp_path / "o")]) == 2
    assert "no variant 'x'" in capsys.readouterr().err


BAD_ANALYSIS = """
name: bad_analysis
time: {stop: 20 ms, step: 1 ms}
units:
  ref: {kind: sinusoid, options: {size: 2}}
  other: {kind: sinusoid, options: {size: 3}}
metrics:
  m: {signal: ref.y, labels: [a, b, c], components: [0, 5], wrap_angles: [2], scales: [1]}
  diff: {signal: ref.y, minus: other.y}
plots:
  p: {signals: [ref.y, other.y]}
  q: {signals: [ref.y], ylabels: [x], legend: [a, b], window: [10 ms, 5 ms]}
"""


def test_validate_checks_metric_and_plot_settings_as_the_run_does(tmp_path, capsys):
    path = tmp_path / "bad.yaml"
    path.write_text(BAD_ANALYSIS)
    assert main(["validate", str(path)]) == 1
    err = capsys.readouterr().err
    for where in (
        "metrics.m.components",
        "metrics.m.wrap_angles",
        "metrics.m.labels",
        "metrics.m.scales",
        "metrics.diff.minus",
        "plots.p.signals",
        "plots.q.window",
    ):
        assert f"bad.yaml: {where}:" in err, where
    assert main(["run", str(path), "-q", "-o", str(tmp_path / "out")]) == 1
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.partial").exists()
