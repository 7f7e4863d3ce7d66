"""A Python environment where the toolkit is importable but not installed (a virtual
environment made before the unit kinds became entry points, or the sources on PYTHONPATH):
no kind is registered, and the error says so and how to install them, instead of an empty
"expected one of:" list.

The child process is real: it runs without `site` on a search path holding the repository and
every installed package except this distribution's metadata, so `importlib.metadata` finds no
`afp_cosim.units` entry point, exactly as in such an environment.
"""

from __future__ import annotations

import os
import site
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("afp_cell", "controllers", "cosim", "fmus", "planning", "plant_exudyn")
SCENARIO = """\
name: stale
time: {stop: 10 ms}
units:
  ref: {kind: sinusoid, options: {size: 1}}
"""


@pytest.fixture(scope="module")
def stale_path(tmp_path_factory) -> str:
    """A search path: the repository's packages, then every installed package, without
    afp_cosim's metadata (the dist-info of the install, the egg-info beside the sources)."""
    farm = tmp_path_factory.mktemp("site")
    for package in PACKAGES:
        (farm / package).symlink_to(ROOT / package)
    for folder in site.getsitepackages():
        for entry in Path(folder).iterdir():
            name = entry.name.lower()
            if name.startswith(("afp_cosim", "__editable__")) or entry.suffix == ".pth":
                continue
            if not (farm / entry.name).exists():
                (farm / entry.name).symlink_to(entry)
    return str(farm)


def _cosim(stale_path: str, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    code = "import sys; from cosim.cli import main; sys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "PYTHONPATH": stale_path}
    return subprocess.run(
        [sys.executable, "-S", "-c", code, *args],
        capture_output=True,
        text=True,
        env=env,
        cwd=cwd,
    )


def test_validate_says_no_kinds_are_registered_and_how_to_install(stale_path, tmp_path):
    (tmp_path / "s.yaml").write_text(SCENARIO)
    run = _cosim(stale_path, "validate", "s.yaml", cwd=tmp_path)
    assert run.returncode == 1, run.stderr
    message = run.stdout + run.stderr
    assert "units.ref.kind" in message and "no unit kinds are registered" in message
    assert "make setup" in message and "pip install -e ." in message
    assert "expected one of: \n" not in message and not message.rstrip().endswith(":")


def test_list_says_no_kinds_are_registered(stale_path, tmp_path):
    run = _cosim(stale_path, "list", cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    kinds = run.stdout.partition("unit kinds (")[2]
    assert "none: no unit kinds are registered" in kinds and "make setup" in kinds


def test_the_installed_environment_lists_the_kinds(tmp_path):
    """The same command in this (installed) environment: the kinds are there."""
    (tmp_path / "s.yaml").write_text(SCENARIO)
    run = subprocess.run(
        [sys.executable, "-m", "cosim.cli", "validate", "s.yaml"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert run.returncode == 0, run.stdout + run.stderr
