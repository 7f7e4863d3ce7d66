"""Every unit kind's options are checked by its own schema before anything runs.

The corpus below holds, for each kind, unknown keys, wrong types, out-of-range values and keys
of other kinds. Each entry must be rejected by `cosim validate` (exit 1) with the full key path
and what was expected, and by `cosim run` before a results file is written. Problems of one
unit are reported together, not one per attempt.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from cosim.cli import main

HEADER = "time: {stop: 10 ms, step: 1 ms}\nunits:\n"

# (unit body as YAML flow mapping, key path under units.u, fragment of the message)
CORPUS = [
    # serial_robot
    ("{kind: serial_robot, options: {substeps: '2'}}", "options.substeps", "an integer >= 1"),
    ("{kind: serial_robot, options: {substeps: 0}}", "options.substeps", "<= 10000, got 0"),
    ("{kind: serial_robot, options: {substeps: 1.5}}", "options.substeps", "an integer"),
    ("{kind: serial_robot, options: {solver: RK45}}", "options.solver", "one of 'RK44'"),
    ("{kind: serial_robot, options: {solvr: RK44}}", "options.solvr", "unknown option"),
    ("{kind: serial_robot, options: 3}", "options", "expected a mapping"),
    ("{kind: serial_robot, fmi: 3}", "fmi", "has no key 'fmi'"),
    ("{kind: serial_robot, path: nothing.fmu}", "path", "has no key 'path'"),
    ("{kind: serial_robot, controller: smc}", "controller", "has no key 'controller'"),
    ("{kind: serial_robot, build: {whatever: 1}}", "build", "has no key 'build'"),
    # parallel_robot
    ("{kind: parallel_robot, options: {input_mode: velocity}}", "options.input_mode", "one of"),
    ("{kind: parallel_robot, options: {substeps: -1}}", "options.substeps", ">= 1"),
    ("{kind: parallel_robot, options: {layout: cubic}}", "options.layout", "'rigid'"),
    ("{kind: parallel_robot, options: {newton_tolerance: 0}}", "options.newton_tolerance", "> 0"),
    (
        "{kind: parallel_robot, options: {newton_tolerance: '1e-8'}}",
        "options.newton_tolerance",
        "a number",
    ),
    (
        "{kind: parallel_robot, options: {reuse_jacobian: 'yes'}}",
        "options.reuse_jacobian",
        "true or false",
    ),
    (
        "{kind: parallel_robot, options: {geometry: {base_radius: big}}}",
        "options.geometry.base_radius",
        "a number",
    ),
    (
        "{kind: parallel_robot, options: {geometry: {crank_lenght: 0.1}}}",
        "options.geometry.crank_lenght",
        "unknown option",
    ),
    (
        "{kind: parallel_robot, options: {geometry: {platform: {mass: 9, com: [0, 0]}}}}",
        "options.geometry.platform.com",
        "a list of 3 items",
    ),
    (
        "{kind: parallel_robot, options: {mandrel: {raduis: 0.03}}}",
        "options.mandrel.raduis",
        "unknown option",
    ),
    # photogrammetry
    ("{kind: photogrammetry, options: {targets: platform}}", "options.targets", "a list"),
    ("{kind: photogrammetry, options: {targets: [1]}}", "options.targets[0]", "a string"),
    (
        "{kind: photogrammetry, options: {report_frame: camera}}",
        "options.report_frame",
        "one of 'sensor', 'world'",
    ),
    ("{kind: photogrammetry, options: {camera: {baseline: -1}}}", "options.camera", "baseline"),
    (
        "{kind: photogrammetry, options: {camera: {image_size: [2048]}}}",
        "options.camera.image_size",
        "a list of 2 items",
    ),
    (
        "{kind: photogrammetry, options: {placement: {position: [0, 0]}}}",
        "options.placement.position",
        "a list of 3 items",
    ),
    (
        "{kind: photogrammetry, options: {working_volume: {lowr: [0, 0, 0]}}}",
        "options.working_volume.lowr",
        "unknown option",
    ),
    ("{kind: photogrammetry, options: {seed: 1.5}}", "options.seed", "an integer"),
    (
        "{kind: photogrammetry, options: {targets: [platform], mounts: {platform: [0, 0]}}}",
        "options",
        "mounts.platform: expected a pose of 6 finite numbers",
    ),
    # planned references
    ("{kind: layup_reference, options: {robot: arm}}", "options.robot", "one of"),
    ("{kind: layup_reference, options: {plan: test3}}", "options.plan", "one of"),
    ("{kind: layup_reference, options: {home: [0, 0]}}", "options.home", "of 6 items"),
    ("{kind: layup_reference, options: {end_turn: 45}}", "options.end_turn", "<= 30"),
    ("{kind: layup_reference, options: {approach_lambda: 1}}", "options.approach_lambda", "< 1"),
    # signal sources
    ("{kind: sinusoid, options: {size: 0}}", "options.size", "an integer >= 1"),
    ("{kind: sinusoid, options: {size: '6'}}", "options.size", "an integer >= 1, got '6'"),
    ("{kind: sinusoid, options: {unit: 3}}", "options.unit", "a string"),
    ("{kind: sinusoid, options: {amplitude: 1}}", "options.amplitude", "unknown option"),
    ("{kind: fourier, options: {harmonics: 0}}", "options.harmonics", ">= 1"),
    ("{kind: fourier, options: {size: -2}}", "options.size", ">= 1"),
    ("{kind: constant, options: {size: [6]}}", "options.size", "an integer"),
    ("{kind: table, options: {}}", "options.file", "required"),
    ("{kind: table, options: {file: 3}}", "options.file", "a string"),
    ("{kind: table, options: {file: missing.csv}}", "options.file", "missing.csv"),
    ("{kind: table, options: {file: t.csv, columns: x}}", "options.columns", "a list"),
    # controller
    ("{kind: controller, controller: smc, options: {foo: 1}}", "options.foo", "unknown option"),
    ("{kind: controller, controller: nope}", "controller", "unknown controller 'nope'"),
    ("{kind: controller}", "controller", "needs `controller:`"),
    ("{kind: controller, controller: akf, build: {window: 1}}", "build.window", "integer >= 2"),
    ("{kind: controller, controller: smc, build: {Kz: 1}}", "build.Kz", "unknown option 'Kz'"),
    (
        "{kind: controller, controller: smc, build: {Ks: [1, 2]}}",
        "build.Ks",
        "list (each a number) of 6",
    ),
    ("{kind: controller, controller: smc, path: x.fmu}", "path", "has no key 'path'"),
    (
        "{kind: controller, controller: smc, period: 5 ms, parameters: {dt: 0.001}}",
        "parameters.dt",
        "contradicts the unit's period",
    ),
    ("{kind: controller, controller: smc, build: {dt: 0.002}}", "build.dt", "contradicts"),
    # fmu
    ("{kind: fmu, path: x.fmu, options: {logging: true}}", "options.logging", "unknown option"),
    ("{kind: fmu}", "path", "needs `path:`"),
    ("{kind: fmu, path: x.fmu, controller: smc}", "controller", "has no key 'controller'"),
    ("{kind: fmu, path: x.fmu, fmi: 2}", "fmi", "has no key 'fmi'"),
    ("{kind: fmu, path: missing.fmu}", "path", "not found"),
    # the stage's drive, simulated or behind the CAN bridge (cosim.hil)
    ("{kind: drive, options: {inertia: 1}}", "options.inertia", "unknown option"),
    ("{kind: hil_drive, options: {sync: sometimes}}", "options.sync", "'lockstep'"),
    ("{kind: hil_drive, options: {bridge: none.yaml}}", "options.bridge", "not found"),
    # the kind itself
    ("{kind: serial_robt}", "kind", "unknown kind 'serial_robt'; expected one of: constant"),
]


def write(tmp_path: Path, body: str) -> Path:
    (tmp_path / "t.csv").write_text("time,a\n0,0\n1,1\n")
    path = tmp_path / "s.yaml"
    path.write_text(HEADER + f"  u: {body}\n")
    return path


@pytest.mark.parametrize(("body", "key", "fragment"), CORPUS)
def test_validate_rejects_with_the_full_key_path(tmp_path, capsys, body, key, fragment):
    path = write(tmp_path, body)
    assert main(["validate", str(path)]) == 1
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if f": units.u.{key}: " in line]
    assert lines, err
    assert any(fragment in line for line in lines), err


@pytest.mark.parametrize(("body", "key", "fragment"), CORPUS[::7])
def test_run_stops_before_the_simulation(tmp_path, capsys, body, key, fragment):
    path = write(tmp_path, body)
    out = tmp_path / "out"
    assert main(["run", str(path), "-o", str(out), "--quiet"]) == 1
    assert f"units.u.{key}" in capsys.readouterr().err
    assert not (out / "timeseries.csv").exists()


def test_every_problem_of_a_unit_is_reported_at_once(tmp_path, capsys):
    body = (
        "{kind: serial_robot, fmi: 3, path: nothing.fmu, controller: smc, build: {whatever: 1},"
        " options: {substeps: '2', solvr: RK44}}"
    )
    assert main(["validate", str(write(tmp_path, body))]) == 1
    err = capsys.readouterr().err
    assert "6 problem(s)" in err
    assert "units.u.options.substeps: expected an integer >= 1 and <= 10000, got '2'" in err
    for key in ("fmi", "path", "controller", "build", "options.solvr"):
        assert f"units.u.{key}: " in err


def test_every_kind_is_in_the_corpus():
    from cosim.units.kinds import kind_names

    covered = {body.split("kind: ")[1].split("}")[0].split(",")[0] for body, _, _ in CORPUS}
    assert set(kind_names()) <= covered


def test_describe_prints_the_schema_that_validate_checks(capsys):
    from cosim.scenario.options import option_rows
    from cosim.units.kinds import KINDS

    for name in ("serial_robot", "parallel_robot", "photogrammetry", "sinusoid", "fourier"):
        assert main(["describe", name]) == 0, name
        out = capsys.readouterr().out
        assert "options (units.<name>.options):" in out
        flat = " ".join(out.split())  # long type texts are wrapped
        for option, text, default, _ in option_rows(KINDS[name].options):
            assert f"  {option} " in out and f"{text}; default {default}" in flat, option
    rows = {row[0]: row for row in option_rows(KINDS["serial_robot"].options)}
    assert rows["substeps"][1:3] == ("an integer >= 1 and <= 10000", "1")
    table = [row[0] for row in option_rows(KINDS["table"].options)]
    assert table == ["file", "columns", "start_input"]


def test_describe_of_a_controller_names_its_state_and_the_period_rule(capsys):
    assert main(["describe", "smc"]) == 0
    out = capsys.readouterr().out
    assert "internal state (6): integral[6]" in out and "the unit's period sets dt" in out
