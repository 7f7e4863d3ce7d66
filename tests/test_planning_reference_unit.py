"""The `layup_reference` unit plays `Sampled.at` (planning.cooperative), the definition of the
references, through its stacked tables: byte for byte the same outputs, through the trigger,
for both robots and both plans, with the trigger on the lead-in's rest and while it settles."""

from __future__ import annotations

import numpy as np
import pytest

from planning.cooperative import CELL_BASE
from planning.reference_unit import LayupReference

STEP = 1_000_000  # ns
STOP = 13_500_000_000


def definition(unit: LayupReference, t_ns: int, started_ns: int | None) -> dict[str, np.ndarray]:
    """The outputs from Sampled.at: the lead-in, or branch 2 plus the lead-in's remainder."""
    pre = [p.at(t_ns / 1e9) for p in unit.pre]
    values = pre
    if started_ns is not None:
        main = [p.at((t_ns - started_ns) / 1e9) for p in unit.main]
        rest = [(p.y[-1], np.zeros(6), np.zeros(6)) for p in unit.pre]
        values = [
            tuple(a + b - c for a, b, c in zip(m, r, f, strict=True))
            for m, r, f in zip(main, pre, rest, strict=True)
        ]
    out = {"y": values[0][0], "y_dot": values[0][1], "y_ddot": values[0][2]}
    if unit.robot == "serial":
        out["roller_d"] = values[1][0]
    return out


@pytest.mark.parametrize("plan", ["leader_follower", "baseline"])
@pytest.mark.parametrize("robot, period", [("serial", STEP), ("parallel", 34_483_000)])
@pytest.mark.parametrize("trigger_ns", [3_000_000_000, 8_344_886_000])  # lead-in moving / at A
def test_outputs_are_the_bytes_of_the_definition(plan, robot, period, trigger_ns):
    unit = LayupReference("ref", robot, plan, CELL_BASE)
    unit.setup({}, 0)
    started = None
    kept = []
    for t_ns in range(0, STOP, period):
        raised = t_ns >= trigger_ns
        unit.set_inputs({"start": np.array([float(raised)])})
        unit.do_step(t_ns, period)
        if raised and started is None:
            started = t_ns
        got, want = unit.get_outputs(), definition(unit, t_ns, started)
        assert list(got) == list(want)
        for port, value in want.items():
            assert got[port].tobytes() == value.tobytes(), (port, t_ns)
        kept.append((t_ns, {k: v.copy() for k, v in got.items()}, got))
    # outputs the caller kept are never written again (the unit contract)
    for t_ns, copy, held in kept[:: max(1, len(kept) // 50)]:
        for port in copy:
            assert held[port].tobytes() == copy[port].tobytes(), (port, t_ns)
