"""The FMU export toolchain: validity, binary hygiene, Python-free execution, the build cache.

Every exported step function (the test controller and every controller the registry can
import) is built for FMI 2.0 and 3.0 and checked by fmpy's validator; the test controller's
binary is run from a C host in an empty environment and compared with CasADi in Python.
"""

from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu
from fmu_testlib import (
    C_HOST,
    closed_loop,
    host_inputs,
    make_test_pi,
    reference_run,
    step_functions,
)

from cosim.errors import BuildError
from fmus import build as fb
from fmus.model_description import guid

STEPS = step_functions()
CASES = [(name, v) for name in STEPS for v in (2, 3)]
HEADERS = fb.FMI_HEADERS


@pytest.mark.parametrize(("name", "version"), CASES)
def test_fmpy_validation_finds_no_problems(built, name, version):
    _, path = built(name, version)
    assert validate_fmu(str(path)) == []


@pytest.mark.parametrize(("name", "version"), CASES)
def test_fmu_contents_and_guid(built, name, version):
    step, path = built(name, version)
    md = fmpy.read_model_description(str(path))
    assert md.guid == guid(step)
    assert md.coSimulation.modelIdentifier == step.name
    plat = fmpy.platform if version == 2 else fmpy.platform_tuple
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
    assert f"binaries/{plat}/{step.name}.so" in names
    wrapper = "fmi2_cs.c" if version == 2 else "fmi3_cs.c"
    for src in (wrapper, "afp_core.c", "afp_core.h", "afp_step.c", "afp_model.h"):
        assert f"sources/{src}" in names
    assert ("sources/buildDescription.xml" in names) == (version == 3)
    # structured naming: every vector port appears as name[1] .. name[n]
    var_names = {v.name for v in md.modelVariables}
    for port in (*step.inputs, *step.outputs, *step.parameters):
        n = port.size
        expected = [port.name] if n == 1 else [f"{port.name}[{i}]" for i in range(1, n + 1)]
        assert set(expected) <= var_names


def _extract_library(path: Path, version: int, into: Path) -> Path:
    plat = fmpy.platform if version == 2 else fmpy.platform_tuple
    with zipfile.ZipFile(path) as zf:
        member = next(n for n in zf.namelist() if n.startswith(f"binaries/{plat}/"))
        zf.extract(member, into)
    return into / member


# FMI 2.0 section 3: functions of model exchange only; a co-simulation FMU need not have them.
_FMI2_ME_ONLY = {
    "fmi2EnterEventMode", "fmi2NewDiscreteStates", "fmi2EnterContinuousTimeMode",
    "fmi2CompletedIntegratorStep", "fmi2SetTime", "fmi2SetContinuousStates",
    "fmi2GetDerivatives", "fmi2GetEventIndicators", "fmi2GetContinuousStates",
    "fmi2GetNominalsOfContinuousStates",
}  # fmt: skip


def _required_functions(version: int) -> set[str]:
    """FMI 2: common + co-simulation functions; FMI 3: every declared function."""
    header = (HEADERS / f"fmi{version}Functions.h").read_text()
    pattern = rf"FMI{version}_Export\s+fmi{version}\w+TYPE\s+(fmi{version}\w+);"
    declared = set(re.findall(pattern, header))
    return declared - _FMI2_ME_ONLY if version == 2 else declared


@pytest.mark.parametrize("version", [2, 3])
def test_binary_needs_only_libc_libm_and_exports_exactly_the_fmi_api(built, version, tmp_path):
    _, path = built("test_pi", version)
    lib = _extract_library(path, version, tmp_path)
    dynamic = subprocess.run(["readelf", "-d", "-W", str(lib)], capture_output=True, text=True)
    needed = set(re.findall(r"\(NEEDED\).*\[(.+)\]", dynamic.stdout))
    assert needed == {"libc.so.6", "libm.so.6"}
    syms = subprocess.run(["readelf", "--dyn-syms", "-W", str(lib)], capture_output=True, text=True)
    exported, versions = set(), set()
    for line in syms.stdout.splitlines():
        cols = line.split()
        if len(cols) >= 8 and cols[4] in ("GLOBAL", "WEAK"):
            if cols[6] == "UND":
                versions.update(re.findall(r"@GLIBC_([\d.]+)", cols[7]))
            else:
                exported.add(cols[7])
    assert exported == _required_functions(version)
    # symbol pinning (glibc portability): nothing newer than glibc 2.14 is referenced
    newest = max(tuple(int(x) for x in v.split(".")) for v in versions)
    assert newest <= (2, 14), versions


@pytest.mark.parametrize("version", [2, 3])
def test_binary_runs_from_a_c_host_in_an_empty_environment(built, version, tmp_path):
    step, path = built("test_pi", version)
    lib = _extract_library(path, version, tmp_path)
    (tmp_path / "host.c").write_text(C_HOST)
    host = tmp_path / "host"
    cc = subprocess.run(
        ["gcc", "-O0", f"-DFMI={version}", f"-I{HEADERS}", "host.c", "-o", str(host), "-ldl"],
        cwd=tmp_path, capture_output=True, text=True,
    )  # fmt: skip
    assert cc.returncode == 0, cc.stderr
    n, kp = 200, 3.5
    dt = float(step.default_parameters()[0])
    run = subprocess.run(
        ["env", "-i", str(host), str(lib), guid(step), str(n), repr(dt), repr(kp)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    printed = np.array([[float(x) for x in line.split()] for line in run.stdout.splitlines()])
    p = step.default_parameters()
    p[1] = kp
    xi = np.asarray(step.initial_state, float)
    expected = np.zeros((n, 2))
    for k in range(n):
        expected[k], xi = step.evaluate(host_inputs(k), xi, p)
    assert printed.shape == (n, 2)
    assert np.array_equal(printed, expected)


def test_cache_hit_does_not_compile_and_changed_default_rebuilds(tmp_path, monkeypatch):
    monkeypatch.setenv("AFP_COSIM_FMU_CACHE", str(tmp_path / "cache"))
    step = make_test_pi()
    before = fb.compile_count()
    first = fb.build_fmu(step, 2)
    assert fb.compile_count() == before + 1
    assert first.is_relative_to(tmp_path / "cache")
    mtime = first.stat().st_mtime_ns
    second = fb.build_fmu(make_test_pi(), 2)  # an equal but separately built StepFunction
    assert second == first
    assert fb.compile_count() == before + 1
    assert second.stat().st_mtime_ns == mtime
    changed = fb.build_fmu(make_test_pi(kp=9.0), 2)
    assert fb.compile_count() == before + 2
    assert changed != first
    guids = {fmpy.read_model_description(str(p)).guid for p in (first, changed)}
    assert len(guids) == 2
    copied = fb.build_fmu(step, 2, out_dir=tmp_path / "out")
    assert copied == tmp_path / "out" / "test_pi.fmu"
    assert copied.read_bytes() == first.read_bytes()
    assert fb.compile_count() == before + 2


def test_compiler_failure_raises_build_error_with_compiler_output(tmp_path, monkeypatch):
    monkeypatch.setenv("AFP_COSIM_FMU_CACHE", str(tmp_path))
    monkeypatch.setattr(fb, "CFLAGS", (*fb.CFLAGS, "-fno-such-option-here"))
    with pytest.raises(BuildError, match="no-such-option-here"):
        fb.build_fmu(make_test_pi(), 3)
    assert not any(tmp_path.rglob("*.fmu"))


def test_sources_shipped_in_the_fmu_rebuild_a_bit_identical_fmu(built, tmp_path):
    """The FMI 3 sources alone (no project code, no forced include) rebuild a working FMU."""
    step, path = built("test_pi", 3)
    unzip = tmp_path / "fmu"
    fmpy.extract(str(path), unzipdir=str(unzip))
    shutil.rmtree(unzip / "binaries")
    src = unzip / "sources"
    lib = unzip / "binaries" / fmpy.platform_tuple / f"{step.name}.so"
    lib.parent.mkdir(parents=True)
    cmd = ["gcc", "-O2", "-fPIC", "-shared", "-ffp-contract=off", f"-I{HEADERS}", f"-I{src}"]
    cmd += [str(src / f) for f in ("fmi3_cs.c", "afp_core.c", "afp_step.c")]
    cc = subprocess.run([*cmd, "-o", str(lib), "-lm"], capture_output=True, text=True)
    assert cc.returncode == 0, cc.stderr
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as zf:
        for f in sorted(unzip.rglob("*")):
            if f.is_file():
                zf.write(f, f.relative_to(unzip).as_posix())
    assert np.array_equal(closed_loop(step, rebuilt, 300), reference_run(step, 300))
