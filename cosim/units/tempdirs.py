"""Temporary folders tagged with the process that owns them (`<prefix><pid>-...`).

A process killed by SIGKILL cannot remove its folders; the next process that makes one sweeps
the folders of processes that no longer exist, by the liveness check the FMU build cache uses
for its build folders (fmus.cache.pid_alive).
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from pathlib import Path

from fmus.cache import pid_alive

_live: set[Path] = set()


def owned_folder(prefix: str, label: str) -> Path:
    """A fresh folder `<prefix><pid>-<label>-*` in TMPDIR, removed at exit if still there;
    folders of this prefix left by processes that are gone are removed first."""
    sweep(prefix)
    safe = re.sub(r"[^A-Za-z0-9_]", "_", label)[:40]
    folder = Path(tempfile.mkdtemp(prefix=f"{prefix}{os.getpid()}-{safe}-"))
    _live.add(folder)
    return folder


def remove(folder: Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)
    _live.discard(folder)


@atexit.register
def remove_all() -> None:
    """Every folder this process still owns (what happens at interpreter exit)."""
    for folder in list(_live):
        remove(folder)


def sweep(prefix: str) -> None:
    root = Path(tempfile.gettempdir())
    try:
        entries = list(root.glob(f"{prefix}*"))
    except OSError:
        return
    for folder in entries:
        pid = folder.name[len(prefix) :].split("-", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not pid_alive(int(pid)):
            shutil.rmtree(folder, ignore_errors=True)
