"""Hostile and clumsy scenario input, case by case (the corpus in test_bad_input_corpus.py
generates more): each is refused before anything runs, naming the file and the key path or
line, and no message quotes a file the scenario pointed at."""

from __future__ import annotations

import os
import textwrap

import pytest

from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.scenario.apply import plan_scenario

BASE = """
name: s
time: {start: 0 s, stop: 1 s, step: 1 ms}
units:
  ref: {kind: sinusoid, options: {size: 2}, parameters: {omega: 2.0}}
"""
SECRET = "top-secret-line"


def write(folder, text, name="s.yaml"):
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


def problems(path, allow=()):
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path, allow)
    assert SECRET not in str(err.value)
    return [(p.path, p.message) for p in err.value.problems]


def one(path, allow=()):
    (found,) = problems(path, allow)
    return found


@pytest.mark.parametrize(
    ("value", "expected"),
    [
        ("1e308", "expected a duration <= 1e+06 s"),
        ("1.0e+308", "expected a duration <= 1e+06 s"),
        (".inf", "expected a finite duration"),
        (".nan", "expected a finite duration"),
        ("'1e999 s'", "expected a duration <= 1e+06 s"),
        ("'\uff11 s'", "expected ASCII digits"),
        ("-1", "expected a duration >= 0"),
        ("'0.1 ns'", "below the 1 ns resolution"),
        ("'2 parsecs'", "unknown time unit"),
        ("'" + "1" * 300 + " s'", "expected a duration"),
    ],
)
def test_bad_durations(tmp_path, value, expected):
    path, message = one(write(tmp_path, BASE.replace("stop: 1 s", f"stop: {value}")))
    assert path == "time.stop" and expected in message


@pytest.mark.parametrize("value", [".nan", "[1, .nan]", ".inf", "[-.inf, 1]"])
def test_non_finite_parameters_blame_the_unit_that_holds_them(tmp_path, value):
    path, message = one(write(tmp_path, BASE.replace("omega: 2.0", f"omega: {value}")))
    assert path.startswith("units.ref.parameters.omega") and "finite" in message


def test_duplicate_keys_are_refused_with_both_lines(tmp_path):
    text = BASE + "units:\n  other: {kind: constant}\n"
    text = text.replace("omega: 2.0", "omega: 2.0, omega: 3.0")
    found = problems(write(tmp_path, text))
    assert ("units.ref.parameters.omega", "line 5: duplicate key 'omega' (first at line 5); "
            "YAML would keep only the last") in found  # fmt: skip
    assert any(p == "units" and "first at line 4" in m for p, m in found)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a: &x [1, *x]\n", "an alias refers to a node that contains it"),
        ("a: &x {b: *x}\n", "an alias refers to a node that contains it"),
        (
            "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
            + "".join(
                f"l{i}: &l{i} [{', '.join([f'*{p}'] * 10)}]\n"
                for i, p in enumerate(["a", "l0", "l1", "l2", "l3", "l4", "l5"])
            ),
            "aliases expand to more than 200000 values",
        ),  # fmt: skip
        ("a: " + "[" * 500 + "]" * 500 + "\n", "nested deeper than 32 levels"),
        ("a: " + "{b: " * 40 + "1" + "}" * 40 + "\n", "nested deeper than 32 levels"),
        ("seed: " + "9" * 5000 + "\n", "integer literal too long"),
        ("seed: 2024-13-45\n", "not a valid date or time"),
        ("units: [1, 2\n", "invalid YAML"),
    ],
)
def test_yaml_bombs_and_oddities_give_a_line(tmp_path, text, expected):
    _, message = one(write(tmp_path, text))
    assert message.startswith("line ") and expected in message


@pytest.mark.parametrize(
    ("raw", "expected"),
    [
        (
            BASE.replace("name: s", "name: caf\xe9").encode("latin-1"),
            "line 2, column 10: not UTF-8",
        ),
        (BASE.encode("utf-16"), "the file is UTF-16 encoded"),
        (BASE.encode("utf-32"), "the file is UTF-32 encoded"),
        (BASE.encode() + b"\0", "a NUL byte"),
        (BASE.encode() + b"#" * (2 << 20), "file too large"),
    ],
)
def test_encodings_and_sizes(tmp_path, raw, expected):
    path = tmp_path / "s.yaml"
    path.write_bytes(raw)
    assert expected in one(path)[1]


def test_a_utf8_bom_is_fine(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_bytes(b"\xef\xbb\xbf" + textwrap.dedent(BASE).encode())
    assert plan_scenario(path).scenario.name == "s"


def test_extends_reads_only_regular_files_inside_the_folder(tmp_path):
    os.mkfifo(tmp_path / "fifo.yaml")
    (tmp_path / "sub").mkdir()
    (tmp_path / "secret.txt").write_text(f"{SECRET}: [\n")
    outside = tmp_path.parent / f"{tmp_path.name}-outside.yaml"
    outside.write_text(BASE)
    (tmp_path / "link.yaml").symlink_to(outside)
    cases = {
        "fifo.yaml": "not a regular file",
        "/dev/zero": "outside the scenario's folder",
        "sub": "not a regular file",
        "missing.yaml": "file not found",
        "link.yaml": "outside the scenario's folder",
        f"../{outside.name}": "outside the scenario's folder; pass --allow-path DIR",
    }
    for target, expected in cases.items():
        path, message = one(write(tmp_path, f"extends: {target}\n", "child.yaml"))
        assert path == "extends" and expected in message, target
    child = write(tmp_path, f"extends: ../{outside.name}\nname: child\n", "child.yaml")
    assert plan_scenario(child, [tmp_path.parent]).scenario.name == "child"
    _, message = one(write(tmp_path, "extends: secret.txt\n", "child.yaml"))
    assert message.startswith("line 2")  # the YAML error gives the line, not the text


def test_extends_chains_are_bounded(tmp_path):
    write(tmp_path, BASE, "c10.yaml")
    for i in range(10):
        write(tmp_path, f"extends: c{i + 1}.yaml\n", f"c{i}.yaml")
    path, message = one(tmp_path / "c0.yaml")
    assert path == "extends" and "more than 8 files" in message
    assert plan_scenario(tmp_path / "c3.yaml").scenario.name == "s"


@pytest.mark.parametrize(
    ("old", "new", "where"),
    [
        ("name: s", "name: ../../x", "name"),
        ("name: s", "name: /abs/path", "name"),
        ("name: s", "name: '..'", "name"),
        ("name: s", "name: " + "x" * 65, "name"),
        ("  ref:", "  '../r':", "units.../r"),
        ("  ref:", "  r\u00e9f:", "units.r\u00e9f"),
        ("units:", "plots: {'../../../x': {signals: [ref.y]}}\nunits:", "plots.../../../x"),
        ("units:", "metrics: {'a/b': {signal: ref.y}}\nunits:", "metrics.a/b"),
        ("units:", "compare: {variants: {'..': {}}}\nunits:", "compare.variants..."),
    ],
)
def test_names_that_would_leave_the_results_folder(tmp_path, old, new, where):
    path, message = one(write(tmp_path, BASE.replace(old, new)))
    assert path == where and "name" in message


def test_default_name_from_an_odd_file_name_is_made_safe(tmp_path):
    path = write(tmp_path, BASE.replace("name: s\n", ""), "my scenario (v2).yaml")
    assert plan_scenario(path).scenario.name == "my_scenario__v2_"


def tables(tmp_path):
    files = {
        "ragged.csv": "time,a,b\n0,1,2\n1,2\n2,3,4\n",
        "nan.csv": "time,a\n0,1\n1,nan\n2,3\n",
        "inf.csv": "time,a\n0,1\n1,1e999\n2,3\n",
        "wide.csv": "time,a\n0,\uff11\n1,2\n",
        "secret.csv": f"time,a\n0,{SECRET}\n1,2\n",
        "header.csv": f"time,{SECRET}\n0,1\n1,2\n",
        "short.csv": "time,a\n0,1\n",
        "back.csv": "time,a\n0,1\n0,2\n",
    }
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    return files


@pytest.mark.parametrize(
    ("file", "expected"),
    [
        ("ragged.csv", "row 3 has 2 fields, the header 3"),
        ("nan.csv", "row 3, column 2: not a decimal number"),
        ("inf.csv", "row 3, column 2: not a finite number"),
        ("wide.csv", "row 2, column 2: not a decimal number"),
        ("secret.csv", "row 2, column 2: not a decimal number"),
        ("short.csv", "at least two rows"),
        ("back.csv", "must increase strictly"),
        ("/etc/passwd", "outside the scenario's folder"),
        ("/dev/zero", "outside the scenario's folder"),
    ],
)
def test_bad_tables(tmp_path, file, expected):
    tables(tmp_path)
    text = BASE + f"  tab: {{kind: table, options: {{file: {file}}}}}\n"
    path, message = one(write(tmp_path, text))
    assert path.startswith("units.tab.options") and expected in message


def test_a_table_outside_may_be_allowed_and_is_still_not_echoed(tmp_path):
    text = BASE + "  tab: {kind: table, options: {file: /etc/passwd}}\n"
    path, message = one(write(tmp_path, text), ["/etc"])
    assert path == "units.tab.options.file" and "root" not in message


def test_cli_allow_path(tmp_path, capsys):
    tables(tmp_path)
    (tmp_path / "cell").mkdir()
    (tmp_path / "good.csv").write_text("time,a\n0,1\n1,2\n")
    text = BASE + "  tab: {kind: table, options: {file: ../good.csv}}\n"
    scenario = write(tmp_path / "cell", text)
    assert main(["validate", str(scenario)]) == 1
    assert "pass --allow-path DIR" in capsys.readouterr().err
    assert main(["validate", "--allow-path", str(tmp_path), str(scenario)]) == 0


@pytest.mark.parametrize("omega0", ["0", "-0.1"])
def test_a_kind_checks_its_own_parameter_ranges_while_planning(tmp_path, omega0):
    text = BASE + f"  f: {{kind: fourier, parameters: {{omega0: {omega0}}}}}\n"
    path, message = one(write(tmp_path, text))
    assert path == "units.f.parameters.omega0" and "must be > 0" in message
