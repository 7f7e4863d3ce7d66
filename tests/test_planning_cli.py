"""`cosim plan joint`: printed numbers, the CSV the `table` unit plays, the plot, bad input;
`cosim plan layup`: the tables of both robots, the same plan as the cooperative scenario's."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.scenario.apply import plan_scenario
from cosim.units.signals import Table
from planning import quintic

QF = "--qf=pi/6,pi/6,-pi/3,-pi/6,pi/4,pi/6"
SCENARIOS = Path(__file__).parent.parent / "scenarios"


def test_plan_joint_prints_writes_a_playable_table_and_a_plot(tmp_path, capsys):
    out = tmp_path / "plan"
    assert (
        main(
            [
                "plan",
                "joint",
                "--q0",
                "0",
                "0",
                "0",
                "0",
                "0",
                "0",
                QF,
                "--lambda",
                "0.3",
                "-o",
                str(out),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    qf = np.array([np.pi / 6, np.pi / 6, -np.pi / 3, -np.pi / 6, np.pi / 4, np.pi / 6])
    t_f = quintic.optimal_time(np.zeros(6), qf, 0.3)
    assert f"t_f = {t_f:.4f} s" in text and "iterations" in text and " ms " in text
    assert "all limits hold" in text
    assert (out / "plan.png").stat().st_size > 10_000
    table = Table("ref", out / "plan.csv", columns=[f"q[{j}]" for j in range(1, 7)])
    assert table.t[0] == 0.0 and table.t[-1] == pytest.approx(t_f, rel=1e-6)
    for t in (0.0, 1.2345, 0.5 * t_f, t_f):
        q, _, _ = quintic.profile(np.zeros(6), qf, t_f, np.array([t]))
        np.testing.assert_allclose(table.compute(t)["y"], q[0], atol=1e-5)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--lambda", "1.5"], "error: lambda must lie in (0, 1) (eq. 4.2), got 1.5"),
        (["--lambda", "0"], "error: lambda must lie in (0, 1)"),
        (["--deg", "--q0", "0", "0", "0", "0", "150", "0"], "error: q0: joint 5 = 2.6180 rad"),
        (["--q0", "0", "0", "0"], "error: --q0 needs 6 joint angles, got 3"),
        (["--q0", "0", "0", "0", "0", "0", "pie"], "error: --q0: not an angle: 'pie'"),
    ],
)
def test_bad_input_is_one_clear_line(tmp_path, capsys, argv, message):
    base = ["plan", "joint", "--q0", "0", "0", "0", "0", "0", "0", QF, "-o", str(tmp_path)]
    assert main(base + argv) == 1
    err = capsys.readouterr().err
    assert err.startswith(message) and err.count("\n") == 1


@pytest.mark.parametrize("test", ["1", "2"])
def test_plan_layup_writes_tables_for_both_robots(tmp_path, capsys, test):
    assert main(["plan", "layup", "--test", test, "--dt", "0.1", "-o", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert f"Test {test}:" in out and "joint 5 peak" in out
    serial = Table("q", tmp_path / "serial.csv")
    parallel = Table("x", tmp_path / "parallel.csv", columns=[f"theta[{j}]" for j in range(1, 7)])
    assert serial.columns == [f"q[{j}]" for j in range(1, 7)]
    np.testing.assert_array_equal(serial.t, parallel.t)
    assert np.degrees(np.abs(serial.data[:, 4])).max() < 120.0
    assert np.abs(parallel.data).max() < 0.9948
    assert (tmp_path / "layup.png").stat().st_size > 10_000
    if test == "2":
        assert "offset motion triggered at t = " in out


@pytest.mark.parametrize("test, scenario", [("1", "layup_test1.yaml"), ("2", "layup_test2.yaml")])
def test_plan_layup_is_the_scenarios_branch2_reference(tmp_path, capsys, test, scenario):
    """With its defaults `cosim plan layup` writes exactly the branch-2 motion that the
    scenario's reference units play after the trigger: one cell layout, one plan."""
    assert main(["plan", "layup", "--test", test, "-o", str(tmp_path)]) == 0
    capsys.readouterr()
    plan = plan_scenario(SCENARIOS / scenario, [SCENARIOS])
    lead, follow = (plan.system.units[u].unit for u in ("lead", "follow"))
    serial = np.loadtxt(tmp_path / "serial.csv", delimiter=",", skiprows=1)
    parallel = np.loadtxt(tmp_path / "parallel.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(serial[:, 1:], lead.main[0].y)
    np.testing.assert_array_equal(parallel[:, 1:7], follow.main[0].y)
    assert serial[-1, 0] == pytest.approx(lead.t_f, abs=1e-12)
