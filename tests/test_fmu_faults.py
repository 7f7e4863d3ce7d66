"""Broken FMUs are refused with one line naming the file before anything is loaded, or fail at
setup with one line naming the unit; extraction is bounded and its folders never stay behind.

Every broken FMU is made here from the good test controller FMU (no binary in git):

    good.fmu --(rewrite one zip entry)--> broken.fmu --> FmuUnit(...) / cosim validate
"""

from __future__ import annotations

import os
import re
import subprocess
import tempfile
import zipfile
from pathlib import Path

import pytest

from cosim.errors import ScenarioError
from cosim.scenario.apply import plan_scenario
from cosim.units import fmu as fmu_module
from cosim.units import fmu_archive
from cosim.units.fmi_calls import FmiCallError
from cosim.units.fmu import FmuFileError, FmuUnit


@pytest.fixture(scope="module")
def good(tmp_path_factory, request):
    built = request.getfixturevalue("built")
    _, path = built("test_pi", 2)
    return Path(path)


def rezip(src: Path, dst: Path, change=None, add=None) -> Path:
    """A copy of zip `src` with entries replaced (`change`: name -> bytes or None) or added."""
    change, add = change or {}, add or {}
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename in change:
                data = change[info.filename]
                if data is None:
                    continue
            zout.writestr(info.filename, data)
        for name, data in add.items():
            zout.writestr(name, data)
    return dst


def so_name(path: Path) -> str:
    with zipfile.ZipFile(path) as zf:
        return next(n for n in zf.namelist() if n.endswith(".so"))


def md_text(path: Path) -> str:
    with zipfile.ZipFile(path) as zf:
        return zf.read("modelDescription.xml").decode()


def refused(path: Path) -> str:
    with pytest.raises(FmuFileError) as err:
        FmuUnit("ctrl", path)
    message = str(err.value)
    assert message.startswith(f"FMU {path.name}: ") and "\n" not in message
    return message


def test_not_a_zip_and_truncated_zip_are_refused(good, tmp_path):
    junk = tmp_path / "junk.fmu"
    junk.write_bytes(b"PK\x03\x04" + os.urandom(512))
    assert "not a readable zip" in refused(junk)
    cut = tmp_path / "cut.fmu"
    cut.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    assert "not a readable zip" in refused(cut)


@pytest.mark.parametrize("name", ["../../evil.txt", "/tmp/evil.txt", "a/../../evil.txt"])
def test_entries_escaping_the_extraction_folder_are_refused(good, tmp_path, name):
    bad = rezip(good, tmp_path / "slip.fmu", add={name: b"x"})
    assert "unsafe entry name" in refused(bad)


def test_a_zip_bomb_stops_at_the_extraction_limit(good, tmp_path, monkeypatch):
    bomb = rezip(good, tmp_path / "bomb.fmu", add={"resources/zeros.bin": bytes(8 << 20)})
    assert bomb.stat().st_size < 1 << 20  # 8 MiB of zeros pack into a few kB
    monkeypatch.setattr(fmu_archive, "MAX_EXTRACT_BYTES", 4 << 20)
    assert "would extract 8 MiB (limit 4 MiB)" in refused(bomb)


def test_a_header_that_lies_about_its_size_stops_while_extracting(good, tmp_path):
    bomb = rezip(good, tmp_path / "liar.fmu", add={"resources/zeros.bin": bytes(1 << 20)})
    raw = bytearray(bomb.read_bytes())
    # shrink the declared size (local header and central directory) of the zeros entry to 1 kB
    for sig, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        for m in re.finditer(re.escape(sig), bytes(raw)):
            name_at = m.start() + (30 if sig == b"PK\x03\x04" else 46)
            if raw[name_at : name_at + 19] == b"resources/zeros.bin":
                raw[m.start() + offset : m.start() + offset + 4] = (1024).to_bytes(4, "little")
    bomb.write_bytes(bytes(raw))
    unit = FmuUnit("ctrl", bomb)
    before = _my_folders()
    # zipfile stops at the declared size, then the CRC fails; the byte counter is a second guard
    with pytest.raises(FmuFileError, match="damaged archive entry|larger than it declares"):
        unit.setup({}, 0)
    assert _my_folders() <= before  # folder removed


def test_garbage_and_truncated_binaries_are_refused_before_loading(good, tmp_path):
    so = so_name(good)
    with zipfile.ZipFile(good) as zf:
        lib = zf.read(so)
    garbage = rezip(good, tmp_path / "garbage.fmu", change={so: os.urandom(len(lib))})
    assert "not an ELF shared library" in refused(garbage)
    truncated = rezip(good, tmp_path / "truncated.fmu", change={so: lib[: len(lib) // 2]})
    assert "truncated" in refused(truncated)
    missing = rezip(good, tmp_path / "nobinary.fmu", change={so: None})
    assert "no binary for this platform" in refused(missing)


def test_duplicate_value_references_are_refused(good, tmp_path):
    xml = md_text(good)
    refs = re.findall(r'valueReference="(\d+)"', xml)
    twice = xml.replace(f'valueReference="{refs[1]}"', f'valueReference="{refs[0]}"', 1)
    bad = rezip(good, tmp_path / "dup.fmu", change={"modelDescription.xml": twice.encode()})
    assert f"value reference {refs[0]} is used by both" in refused(bad)


def test_entities_in_the_model_description_are_refused(good, tmp_path):
    xml = md_text(good).replace(
        "<fmiModelDescription",
        '<!DOCTYPE x [<!ENTITY e SYSTEM "file:///etc/passwd">]>\n<fmiModelDescription',
        1,
    )
    bad = rezip(good, tmp_path / "xxe.fmu", change={"modelDescription.xml": xml.encode()})
    assert "DOCTYPE or entities" in refused(bad)
    broken = rezip(good, tmp_path / "xml.fmu", change={"modelDescription.xml": b"<a><b></a>"})
    message = refused(broken)
    assert "invalid modelDescription.xml at line 1" in message and "<b>" not in message


def test_guid_mismatch_fails_at_setup_naming_the_call_and_leaves_no_folder(good, tmp_path):
    xml = md_text(good)
    token = re.search(r'guid="([^"]+)"', xml)[1]
    other = xml.replace(token, "{00000000-0000-0000-0000-000000000000}")
    bad = rezip(good, tmp_path / "guid.fmu", change={"modelDescription.xml": other.encode()})
    unit = FmuUnit("ctrl", bad)  # the description alone is consistent
    before = _my_folders()
    with pytest.raises(FmiCallError, match="fmi2Instantiate.*GUID mismatch"):
        unit.setup({}, 0)
    assert _my_folders() <= before


def test_a_binary_that_cannot_be_loaded_is_refused_at_setup(good, tmp_path):
    """A real ELF shared library with an unresolved symbol passes the archive checks but
    fails in the loader: the loader's reason, the file's name, the folder removed."""
    src = tmp_path / "lib.c"
    src.write_text(
        "extern double afp_missing_symbol(double);\n"
        "double fmi2GetVersion(double x) { return afp_missing_symbol(x); }\n"
    )
    lib = tmp_path / "lib.so"
    subprocess.run(["gcc", "-shared", "-fPIC", str(src), "-o", str(lib)], check=True)
    bad = rezip(good, tmp_path / "unloadable.fmu", change={so_name(good): lib.read_bytes()})
    unit = FmuUnit("ctrl", bad)
    cwd = os.getcwd()
    mine = _my_folders()
    with pytest.raises(FmuFileError, match="cannot load its binary: .*afp_missing_symbol"):
        unit.setup({}, 0)
    assert os.getcwd() == cwd and _my_folders() <= mine


def test_extraction_folders_go_after_end_and_stale_ones_are_swept(good, tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    stale = tmp_path / "afp-fmu-4194999-ctrl-abc"  # a pid above Linux's pid_max: long gone
    (stale / "binaries").mkdir(parents=True)
    mine = tmp_path / f"afp-fmu-{os.getpid()}-other-xyz"
    mine.mkdir()
    unit = FmuUnit("ctrl", good)
    unit.setup({}, 0)
    folders = sorted(p.name for p in tmp_path.glob("afp-fmu-*"))
    assert not stale.exists() and mine.exists() and len(folders) == 2
    unit.start()
    unit.end()
    assert [p.name for p in tmp_path.glob("afp-fmu-*")] == [mine.name]
    fmu_module._remove_all()  # what atexit does: only this process's live folders
    assert mine.exists()


def test_validate_names_the_unit_path_and_the_file(good, tmp_path):
    (tmp_path / "junk.fmu").write_bytes(b"not a zip at all")
    scenario = tmp_path / "s.yaml"
    scenario.write_text(
        "time: {stop: 1 s}\nunits:\n  ext: {kind: fmu, path: junk.fmu}\n"
        f"  ok: {{kind: fmu, path: {good}}}\n"
    )
    found = {p.path: p.message for p in _problems(scenario, [])}  # both at once
    assert "outside the scenario's folder" in found["units.ok.path"]
    assert found["units.ext.path"].startswith("FMU junk.fmu: ")
    assert "not a readable zip" in found["units.ext.path"]
    (broken,) = _problems(scenario, [good.parent])
    assert broken.path == "units.ext.path"


def _problems(path, allow):
    with pytest.raises(ScenarioError) as err:
        plan_scenario(path, allow)
    return err.value.problems


def _my_folders() -> set[Path]:
    """This process's extraction folders: other processes create theirs meanwhile."""
    return set(Path(tempfile.gettempdir()).glob(f"afp-fmu-{os.getpid()}-*"))
