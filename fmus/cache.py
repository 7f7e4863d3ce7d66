"""The FMU cache: verified entries, atomic commits, no leftovers.

    <cache>/<key>/<name>.fmu          the built FMU (key: hash of everything that went into it)
    <cache>/<key>/<name>.fmu.sha256   the FMU's SHA-256, written with it
    <cache>/build-<pid>-*/            a build in progress (removed when its process is gone)

A hit is used only if the FMU still has the hash stored beside it and holds exactly the
modelDescription.xml the build would write: a truncated or swapped file, or a
modelDescription edited by hand (even with the hash recomputed), is reported with a
FmuCacheWarning naming the entry and rebuilt. A build happens in a `build-*` folder and
reaches the cache by one rename of the whole entry folder, so a killed build never leaves a
half-written entry; build folders of processes that no longer exist are removed.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
import time
import warnings
import zipfile
from pathlib import Path

HASH_SUFFIX = ".sha256"
STALE_AFTER_S = 24 * 3600  # a build folder without a readable pid is stale after a day


class FmuCacheWarning(UserWarning):
    """A cache entry was unusable (named in the message) and is being rebuilt."""


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def entry_problem(target: Path, expected_xml: str) -> str | None:
    """Why the cached FMU `target` cannot be used (None if it is intact)."""
    if not target.is_file():
        return "has no FMU file"
    try:
        stored = (target.parent / (target.name + HASH_SUFFIX)).read_text().split()[0]
    except (OSError, IndexError, UnicodeDecodeError):
        return "has no stored content hash"
    if sha256(target) != stored:
        return "does not match its stored content hash (truncated or replaced)"
    try:
        with zipfile.ZipFile(target) as zf:
            xml = zf.read("modelDescription.xml").decode()
    except Exception:  # noqa: BLE001 - any damage means: rebuild
        return "is not a readable FMU"
    if xml != expected_xml:
        return "holds a modelDescription.xml that differs from the one the build writes"
    return None


def lookup(target: Path, expected_xml: str) -> Path | None:
    """`target` if its entry is intact; None if absent, or corrupt (then warned and removed)."""
    if not target.parent.exists():
        return None
    why = entry_problem(target, expected_xml)
    if why is None:
        return target
    warnings.warn(f"FMU cache entry {target.parent} {why}; rebuilding it", FmuCacheWarning, 3)
    remove_entry(target.parent)
    return None


def new_build_folder(root: Path) -> Path:
    """A fresh `build-<pid>-*` folder in the cache root (stale ones removed first)."""
    root.mkdir(parents=True, exist_ok=True)
    sweep(root)
    return Path(tempfile.mkdtemp(prefix=f"build-{os.getpid()}-", dir=root))


def commit(entry: Path, target: Path) -> None:
    """Move the finished entry folder `entry` (holding `target.name`) to `target.parent`.

    Writes the content hash first; one rename publishes the entry. If another process
    published the same key meanwhile, its entry is kept when intact."""
    fmu = entry / target.name
    (entry / (target.name + HASH_SUFFIX)).write_text(f"{sha256(fmu)}  {target.name}\n")
    try:
        os.rename(entry, target.parent)
    except OSError:  # the key exists: a concurrent build won, or a broken entry is in the way
        if target.is_file() and (target.parent / (target.name + HASH_SUFFIX)).is_file():
            return
        remove_entry(target.parent)
        os.rename(entry, target.parent)


def remove_entry(folder: Path) -> None:
    """Take a cache entry out of use at once (rename), then delete it."""
    trash = folder.parent / f"build-{os.getpid()}-trash-{time.monotonic_ns()}"
    try:
        os.rename(folder, trash)
    except OSError:
        return
    shutil.rmtree(trash, ignore_errors=True)


def sweep(root: Path) -> list[Path]:
    """Remove `build-*` folders whose process is gone (or, without a pid, older than a day)."""
    removed = []
    for folder in root.glob("build-*"):
        pid = folder.name.split("-")[1] if folder.name.count("-") >= 2 else ""
        if pid.isdigit():
            stale = int(pid) != os.getpid() and not pid_alive(int(pid))
        else:
            try:
                stale = time.time() - folder.stat().st_mtime > STALE_AFTER_S
            except OSError:
                continue
        if stale:
            shutil.rmtree(folder, ignore_errors=True)
            removed.append(folder)
    return removed


def pid_alive(pid: int) -> bool:
    """True if a process with this id exists (also one owned by another user): the one
    liveness check of folders tagged with their owner's pid (here, cosim.units.tempdirs)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # exists, owned by someone else
    return True
