"""The package layers (pyproject [tool.importlinter]) hold, and the check bites: a forbidden
import or an import cycle, even one hidden inside a function, breaks a contract and fails
`lint-imports`."""

from __future__ import annotations

import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"][
    "root_packages"
]


def lint(tree: Path) -> subprocess.CompletedProcess:
    """`lint-imports` on the packages under `tree` with the project's own contracts."""
    code = "import sys; from importlinter.cli import lint_imports as f; sys.exit(f(no_cache=True))"
    return subprocess.run(
        [sys.executable, "-c", code],
        cwd=tree,
        env={"PYTHONPATH": str(tree), "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
    )


@pytest.fixture
def tree(tmp_path: Path) -> Path:
    for name in PACKAGES:
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("*.pyc"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def add_function_import(module: Path, statement: str) -> None:
    module.write_text(module.read_text() + f"\n\ndef _hidden():\n    {statement}\n")


def test_the_repository_keeps_every_contract(tree: Path):
    result = lint(tree)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 broken" in result.stdout


@pytest.mark.parametrize(
    ("module", "statement", "contract"),
    [
        ("plant_exudyn/serial_robot.py", "from controllers import smc", "packages import one way"),
        ("controllers/smc.py", "import plant_exudyn.serial_robot", "packages import one way"),
        ("afp_cell/poses.py", "import casadi", "the cell description is plain data"),
        ("cosim/unit.py", "from cosim.scenario import apply", "inside cosim"),
        ("plant_exudyn/lockstep.py", "from cosim.scenario import schema", "packages import one"),
        ("controllers/layout.py", "from controllers import smc", "no import cycles"),
        ("cosim/units/signals.py", "from cosim.scenario import apply", "no import cycles"),
    ],
)
def test_a_forbidden_import_inside_a_function_breaks_a_contract(tree, module, statement, contract):
    add_function_import(tree / module, statement)
    result = lint(tree)
    assert result.returncode != 0
    broken = [line for line in result.stdout.splitlines() if " BROKEN" in line]
    assert any(line.startswith(contract) for line in broken), result.stdout
