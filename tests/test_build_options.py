"""A controller's `build:` options have a schema (controllers.build_options), converted by the
same option converter as a unit kind's options: a bad build option is rejected by the
pre-flight (`cosim validate`) with the file, its key path and what was expected, before any
factory runs. Bad values are generated per field type (hypothesis) for every registry
controller; the schema is checked against the factories it stands for."""

from __future__ import annotations

import dataclasses
import inspect
import math
import types
from pathlib import Path
from typing import Annotated, Any, Union, get_args, get_origin, get_type_hints

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from controllers import registry
from cosim.cli import main
from cosim.errors import ScenarioError
from cosim.kind import Bound, Length, OneOf
from cosim.scenario.apply import plan_scenario

NAMES = registry.names()
NOT_DATA = {"dyn", "params"}  # factory arguments that are Python objects, not scenario data


def schema_fields(name: str) -> dict[str, Any]:
    schema = registry.build_options(name)
    return get_type_hints(schema, include_extras=True)


def alternatives(tp: Any) -> list[tuple[Any, list[Any]]]:
    """(base type, constraint markers) of each non-None alternative of a field type."""
    if get_origin(tp) in (Union, types.UnionType):
        return [alt for a in get_args(tp) if a is not type(None) for alt in alternatives(a)]
    if get_origin(tp) is Annotated:
        base, *marks = get_args(tp)
        return [(base, marks)]
    return [(tp, [])]


def bad_values(tp: Any) -> st.SearchStrategy:
    """Values no alternative of `tp` accepts."""
    alts = alternatives(tp)
    bases = {get_origin(b) or b for b, _ in alts}
    out = [st.booleans(), st.lists(st.text(max_size=3), min_size=1, max_size=3)]
    if dict not in bases:
        out.append(st.dictionaries(st.text(min_size=1, max_size=3), st.integers(), min_size=1))
    if str not in bases:
        out.append(st.text(max_size=5))
    if bases & {float, tuple}:
        out.append(st.sampled_from([math.nan, math.inf, -math.inf]))
    if float not in bases and int not in bases:
        out.append(st.floats(allow_nan=False, allow_infinity=False))
    for base, marks in alts:
        for m in marks:
            if isinstance(m, Bound) and m.ge is not None:
                out.append(st.integers(max_value=int(m.ge) - 1, min_value=-(10**6)))
            if isinstance(m, Bound) and m.gt is not None:
                out.append(st.floats(max_value=m.gt, min_value=-1e6))
            if isinstance(m, Length):
                lengths = st.integers(0, 2 * m.n + 2).filter(lambda n, m=m: n not in (m.n, 1))
                out.append(lengths.flatmap(lambda n: st.lists(st.floats(-1, 1), min_size=n,
                                                              max_size=n)))  # fmt: skip
            if isinstance(m, OneOf):
                out.append(st.text(max_size=8).filter(lambda s, m=m: s not in m.values))
        if base is int:
            out.append(st.floats(allow_nan=False).filter(lambda x: math.isinf(x) or x != int(x)))
    return st.one_of(out)


def scenario(tmp: Path, name: str, build: dict) -> Path:
    data = {
        "name": "build",
        "time": {"stop": "10 ms"},
        "units": {"c": {"kind": "controller", "controller": name, "build": build}},
    }
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def build_problems(path: Path) -> list:
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path)
    return [p for p in err.value.problems if p.path.startswith("units.c.build")]


CASES = [(name, key) for name in NAMES for key in schema_fields(name)]


@pytest.mark.parametrize(("name", "key"), CASES)
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_a_bad_build_value_is_rejected_with_its_key_path(tmp_path_factory, name, key, data):
    tp = schema_fields(name)[key]
    value = data.draw(bad_values(tp), label=f"{name}.build.{key}")
    path = scenario(tmp_path_factory.mktemp("b"), name, {key: value})
    found = build_problems(path)
    assert found, f"{name}: build.{key} = {value!r} was accepted"
    assert all(p.path.startswith(f"units.c.build.{key}") for p in found), found
    assert all("expected" in p.message for p in found), found  # the schema, not the factory
    assert all(p.file == str(path) for p in found)


@pytest.mark.parametrize("name", NAMES)
@settings(max_examples=5, deadline=None)
@given(key=st.from_regex(r"[a-z][a-z_]{0,10}", fullmatch=True))
def test_an_unknown_build_option_is_named(tmp_path_factory, name, key):
    if key in schema_fields(name):
        return
    found = build_problems(scenario(tmp_path_factory.mktemp("u"), name, {key: 1.0}))
    assert [p.path for p in found] == [f"units.c.build.{key}"]
    assert f"unknown option {key!r}; expected one of:" in found[0].message


def test_every_problem_of_a_build_is_reported_at_once(tmp_path, capsys):
    build = {"hold_pose": [0, 0], "Kp": "high", "gamma": [1, 2, 3], "speed": 3}
    path = scenario(tmp_path, "task_smc", build)
    assert main(["validate", str(path)]) == 1
    captured = capsys.readouterr()
    out = captured.out + captured.err
    for line in (
        "units.c.build.hold_pose: expected a list (each a number) of 6 items, got [0, 0]",
        "units.c.build.Kp: expected a number or a list (each a number) of 6 items",
        "units.c.build.gamma: expected a number or a list (each a number) of 6 items",
        "units.c.build.speed: unknown option 'speed'",
    ):
        assert f"{path}: {line}" in out, out


@pytest.mark.parametrize("name", NAMES)
def test_the_schema_covers_every_keyword_the_factory_reads(name):
    """Own keywords of the factory and, for factories taking overrides, every parameter."""
    fields = set(schema_fields(name))
    factory = registry.factory(name)
    sig = inspect.signature(factory)
    own = {
        p.name
        for p in sig.parameters.values()
        if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name not in NOT_DATA
    }
    assert own <= fields, own - fields
    if any(p.kind is p.VAR_KEYWORD for p in sig.parameters.values()):
        parameters = {p.name for p in factory().parameters}
        assert parameters <= fields, parameters - fields


@pytest.mark.parametrize("name", NAMES)
def test_the_default_build_still_validates(tmp_path, name):
    plan = plan_scenario(scenario(tmp_path, name, {}))
    assert plan.system.units["c"].description.kind == "controller"


def test_given_values_reach_the_factory(tmp_path):
    """A valid build passes the schema unchanged in meaning: the AKF's window sizes its state
    (eq. 3.15), the task SMC's hold pose sets tau_hold."""
    plan = plan_scenario(scenario(tmp_path, "akf", {"window": 7, "q_rule": "estimate"}))
    step = plan.system.units["c"].unit.step
    assert step.n_x == registry.factory("akf")(window=7, q_rule="estimate").n_x
    assert step.n_x != registry.factory("akf")().n_x
    pose = [0.0, 0.0, 0.118, 0.0, 0.0, 0.0]
    plan = plan_scenario(scenario(tmp_path, "task_smc", {"hold_pose": pose, "Kp": 2.0}))
    ports = {p.name: p.start for p in plan.system.units["c"].unit.step.parameters}
    expected = {
        p.name: p.start
        for p in registry.factory("task_smc")(hold_pose=pose, Kp=2.0, dt=1e-3).parameters
    }
    assert ports == expected and ports["Kp"] == (2.0,) * 6


def test_dataclass_schemas(tmp_path):
    for name in NAMES:
        assert dataclasses.is_dataclass(registry.build_options(name))
