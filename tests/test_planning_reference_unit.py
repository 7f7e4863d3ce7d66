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


def test_follower_reference_starts_smoothly_on_the_trigger_instant():
    """What the PBVS chain is given at the trigger (29 Hz): the held home pose up to and AT
    the raising instant (the plan's time 0, at rest), moving from the next sample on; velocity
    and acceleration start from rest (the acceleration within 3 % of its peak: the second
    differences of the platform poses at the plan's start, measured 2.1 %), and y_dot, y_ddot
    are the derivatives of y along the whole branch-2 motion."""
    period, k0 = 34_483_000, 242  # the scenario's trigger: 8.345 s
    unit = LayupReference("follow", "parallel", "leader_follower", CELL_BASE)
    unit.setup({}, 0)
    outs = []
    for k in range(k0 - 2, k0 + 3):
        unit.set_inputs({"start": np.array([float(k >= k0)])})
        unit.do_step(k * period, period)
        outs.append(unit.get_outputs())
    home = unit.pre[0].y[-1]
    for o in outs[:3]:  # before and at the trigger (to rounding: the held lead-in is sampled)
        np.testing.assert_allclose(o["y"], home, rtol=0, atol=1e-15)
    main = unit.main[0]
    for j in (3, 4):  # then the plan, its time 0 at the trigger instant
        np.testing.assert_allclose(outs[j]["y"], main.at((j - 2) * period / 1e9)[0], atol=1e-15)
        assert np.abs(outs[j]["y"] - home).max() > 1e3 * 1e-15
    assert np.abs(outs[2]["y_dot"]).max() < 1e-4 * np.abs(main.y_dot).max()
    assert np.abs(outs[2]["y_ddot"]).max() < 0.03 * np.abs(main.y_ddot).max()
    h = 1e-4
    for t in np.linspace(h, main.duration - h, 97):
        (yp, vp, _), (ym, vm, _), (_, v, a) = main.at(t + h), main.at(t - h), main.at(t)
        np.testing.assert_allclose((yp - ym) / (2 * h), v, atol=1e-3 * np.abs(main.y_dot).max())
        np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=2e-2 * np.abs(main.y_ddot).max())
