"""A unit kind from another distribution: registered by its entry point alone, it is usable in
scenarios, checked by its own options schema and described, with no edit in cosim."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from cosim.cli import main
from cosim.units.kinds import kind_names

MODULE = """
from dataclasses import dataclass
from typing import Annotated

from cosim.kind import Bound, UnitKind, option
from cosim.unit import Port, UnitDescription
from cosim.units.builtin import BuiltinUnit


class Ramp(BuiltinUnit):
    def __init__(self, name, size, slope):
        super().__init__(name)
        self.size, self.slope = size, slope

    def describe(self):
        return UnitDescription(
            outputs=(Port("y", self.size, "", "slope * t"),), feedthrough=True, kind="ramp"
        )

    def compute(self, t):
        import numpy as np

        return {"y": np.full(self.size, self.slope * t)}


@dataclass(frozen=True)
class RampOptions:
    size: Annotated[int, Bound(ge=1)] = option(1, "components of y")
    slope: float = option(1.0, "dy/dt")


KIND = UnitKind("a ramp from a third-party package", RampOptions,
                lambda req: Ramp(req.name, req.options.size, req.options.slope))
"""


@pytest.fixture
def plugin(tmp_path: Path, monkeypatch) -> Path:
    (tmp_path / "demo_ramp_kind.py").write_text(textwrap.dedent(MODULE))
    info = tmp_path / "demo_ramp_kind-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: demo-ramp-kind\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[afp_cosim.units]\nramp = demo_ramp_kind:KIND\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_an_entry_point_adds_a_kind(plugin, capsys):
    assert "ramp" in kind_names()
    scenario = plugin / "s.yaml"
    scenario.write_text(
        "time: {stop: 5 ms}\nunits:\n  r: {kind: ramp, options: {size: 2, slope: 3.0}}\n"
    )
    assert main(["validate", str(scenario)]) == 0
    assert main(["describe", "ramp"]) == 0
    out = capsys.readouterr().out
    assert "a ramp from a third-party package" in out and "an integer >= 1; default 1" in out
    scenario.write_text("time: {stop: 5 ms}\nunits:\n  r: {kind: ramp, options: {size: 0}}\n")
    assert main(["validate", str(scenario)]) == 1
    assert "units.r.options.size: expected an integer >= 1, got 0" in capsys.readouterr().err


def test_without_the_entry_point_the_kind_is_unknown(tmp_path, capsys):
    assert "ramp" not in kind_names()
    scenario = tmp_path / "s.yaml"
    scenario.write_text("time: {stop: 5 ms}\nunits:\n  r: {kind: ramp}\n")
    assert main(["validate", str(scenario)]) == 1
    assert "units.r.kind: unknown kind 'ramp'" in capsys.readouterr().err
