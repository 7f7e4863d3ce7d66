"""A disk that fills up, injected at the OS boundary (for tests; no filesystem of a fixed size is
needed).

`FullDisk(free_bytes, suffix)` replaces `os.write` (and `os.writev`, `os.pwrite`): a write to a
file whose path ends with `suffix` spends a budget of `free_bytes`. As the kernel does on a
nearly full disk, the write that crosses the budget writes what fits and returns the short
count, and every write after it raises OSError(ENOSPC). Writes to any other file (pytest's
output, the manifest) are untouched. `fired` says whether the disk ran full, so a test can
tell that the writer it targets really went through this boundary.
"""

from __future__ import annotations

import errno
import os
from typing import Any


class FullDisk:
    def __init__(self, free_bytes: int, suffix: str = "timeseries.csv"):
        self.free = free_bytes
        self.suffix = suffix
        self.fired = False
        self.written = 0
        self._real = {name: getattr(os, name) for name in ("write", "writev", "pwrite")}

    def install(self, patch: Any = None) -> FullDisk:
        """Replace the os functions (through pytest's monkeypatch if given, else for good)."""
        for name, fake in (
            ("write", self._write),
            ("writev", self._writev),
            ("pwrite", self._pwrite),
        ):
            if patch is not None:
                patch.setattr(os, name, fake)
            else:
                setattr(os, name, fake)
        return self

    def _target(self, fd: int) -> bool:
        try:
            return os.readlink(f"/proc/self/fd/{fd}").endswith(self.suffix)
        except OSError:
            return False

    def _spend(self, fd: int, size: int) -> int:
        """How many of `size` bytes may go to `fd` (raises ENOSPC when none may)."""
        if not self._target(fd):
            return size
        if self.free <= 0 and size > 0:
            self.fired = True
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        n = min(size, self.free)
        self.free -= n
        self.written += n
        return n

    def _write(self, fd: int, data: Any) -> int:
        n = self._spend(fd, len(memoryview(data).cast("B")))
        return self._real["write"](fd, memoryview(data).cast("B")[:n])

    def _writev(self, fd: int, buffers: Any) -> int:
        return self._write(fd, b"".join(bytes(b) for b in buffers))

    def _pwrite(self, fd: int, data: Any, offset: int) -> int:
        n = self._spend(fd, len(memoryview(data).cast("B")))
        return self._real["pwrite"](fd, memoryview(data).cast("B")[:n], offset)
