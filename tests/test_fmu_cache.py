"""The FMU cache verifies what it returns: a damaged, swapped or hand-edited entry is named in
a warning and rebuilt; builds reach the cache by one rename; dead builds' folders are removed.

    build_fmu(step) --key--> <cache>/<key>/test_pi.fmu + test_pi.fmu.sha256
"""

from __future__ import annotations

import hashlib
import os
import time
import zipfile

import fmpy
import pytest
from fmu_testlib import make_test_pi

from fmus import build as fb
from fmus import cache


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty cache in tmp_path and one FMU built into it: (step, path)."""
    monkeypatch.setenv("AFP_COSIM_FMU_CACHE", str(tmp_path / "cache"))
    step = make_test_pi()
    return step, fb.build_fmu(step, 2)


def rebuilt(step, reason: str):
    before = fb.compile_count()
    with pytest.warns(cache.FmuCacheWarning, match=reason) as record:
        path = fb.build_fmu(step, 2)
    assert fb.compile_count() == before + 1
    assert str(path.parent) in str(record[0].message)  # the entry is named
    assert cache.entry_problem(path, fb.model_description_xml(step, 2, SOURCES)) is None
    fmpy.read_model_description(str(path))  # usable again
    return path


SOURCES = [fb.WRAPPER[2], "afp_core.c", "afp_step.c"]


def test_entry_carries_its_content_hash_and_a_hit_compiles_nothing(fresh):
    step, path = fresh
    stored = (path.parent / "test_pi.fmu.sha256").read_text().split()[0]
    assert stored == hashlib.sha256(path.read_bytes()).hexdigest()
    before = fb.compile_count()
    assert fb.build_fmu(step, 2) == path and fb.compile_count() == before
    assert sorted(p.name for p in path.parent.parent.iterdir()) == [path.parent.name]


def test_truncated_entry_is_rebuilt_with_a_warning(fresh):
    step, path = fresh
    path.write_bytes(path.read_bytes()[:1000])
    rebuilt(step, "does not match its stored content hash")


def test_swapped_entry_is_rebuilt(fresh):
    step, path = fresh
    original = fmpy.read_model_description(str(path)).guid
    other = fb.build_fmu(make_test_pi(kp=9.0), 2)  # another controller's FMU in its place
    path.write_bytes(other.read_bytes())
    assert fmpy.read_model_description(str(path)).guid != original
    assert fmpy.read_model_description(str(rebuilt(step, "content hash"))).guid == original


def test_hand_edited_model_description_is_detected_even_with_a_new_hash(fresh, tmp_path):
    step, path = fresh
    edited = tmp_path / "edited.fmu"
    with zipfile.ZipFile(path) as zin, zipfile.ZipFile(edited, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'description="', b'description="edited ', 1)
            zout.writestr(info, data)
    path.write_bytes(edited.read_bytes())
    (path.parent / "test_pi.fmu.sha256").write_text(cache.sha256(path) + "  test_pi.fmu\n")
    rebuilt(step, "modelDescription.xml that differs")


def test_missing_hash_is_rebuilt(fresh):
    step, path = fresh
    (path.parent / "test_pi.fmu.sha256").unlink()
    rebuilt(step, "no stored content hash")


def test_stale_build_folders_are_removed_and_live_ones_kept(fresh):
    step, path = fresh
    root = path.parent.parent
    dead = root / "build-4194999-abcdef"  # a pid above Linux's pid_max
    old = root / "build-k3j4x9a2"  # written by an older version: no pid, two days old
    live = root / "build-1-abcdef"  # pid 1 always exists
    for folder in (dead, old, live):
        (folder / "sources").mkdir(parents=True)
    two_days_ago = time.time() - 2 * 86400
    os.utime(old, (two_days_ago, two_days_ago))
    fb.build_fmu(make_test_pi(kp=7.0), 2)  # any build sweeps
    assert not dead.exists() and not old.exists() and live.exists()


def test_an_interrupted_build_leaves_no_entry_and_no_build_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("AFP_COSIM_FMU_CACHE", str(tmp_path / "cache"))

    def interrupted(root, out):
        out.write_bytes(b"PK half an FMU")
        raise KeyboardInterrupt

    monkeypatch.setattr(fb, "_zip", interrupted)
    with pytest.raises(KeyboardInterrupt):
        fb.build_fmu(make_test_pi(), 2)
    assert list((tmp_path / "cache").iterdir()) == []
