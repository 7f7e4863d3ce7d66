"""Bounded reading of the files a scenario names (the scenario, its `extends`, tables, FMUs).

Every such read goes through here so that a hostile or clumsy path cannot hang the loader, eat
the memory or leak a file's content into an error message: `read_text` opens without blocking
(a FIFO cannot stall it), refuses anything but a regular file (no FIFO, no device such as
/dev/zero, no folder), reads at most `limit` bytes and decodes strict UTF-8 with a clear
message for other encodings. Messages name the file and say what is wrong, never what the file
contains. Where a scenario may read at all is cosim.scenario.files (PathPolicy).
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from cosim.errors import CosimError

MAX_SCENARIO_BYTES = 1 << 20  # 1 MiB: the largest shipped scenario is ~10 kB
MAX_TABLE_BYTES = 64 << 20  # 64 MiB of CSV
MAX_PATH_CHARS = 4096  # PATH_MAX on Linux
MAX_NAME_CHARS = 255  # NAME_MAX: one path component


class InputFileError(CosimError, ValueError):
    """A file a scenario names cannot be used; the message names the path, never its content."""


def shown(text: str, limit: int = 80) -> str:
    """`repr` of user-given text, cut to `limit` characters (messages stay one short line)."""
    r = repr(text)
    return r if len(r) <= limit else r[: limit - 4] + "...'"


def check_regular(path: Path, given: str | None = None) -> os.stat_result:
    """stat() of `path`; InputFileError unless it is an existing regular file."""
    name = shown(given if given is not None else str(path))
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputFileError(f"file not found: {name}") from None
    except OSError as e:
        raise InputFileError(f"cannot read {name}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"not a regular file: {name}")
    return st


def read_bytes(path: Path, limit: int) -> bytes:
    """At most `limit` bytes of a regular file; InputFileError if larger or not regular.

    O_NONBLOCK makes opening a FIFO return at once (then refused as not regular)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputFileError("file not found") from None
    except OSError as e:
        raise InputFileError(f"cannot read: {e.strerror}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise InputFileError("not a regular file")
        if st.st_size > limit:
            raise InputFileError(f"file too large: {st.st_size} bytes (limit {limit})")
        chunks, total = [], 0
        while total <= limit:
            chunk = os.read(fd, min(1 << 16, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
        if total > limit:
            raise InputFileError(f"file too large: more than {limit} bytes")
        return b"".join(chunks)
    except OSError as e:
        raise InputFileError(f"cannot read: {e.strerror}") from None
    finally:
        os.close(fd)


_BOMS = (
    (b"\xff\xfe\x00\x00", "UTF-32"),
    (b"\x00\x00\xfe\xff", "UTF-32"),
    (b"\xff\xfe", "UTF-16"),
    (b"\xfe\xff", "UTF-16"),
)


def decode_text(raw: bytes) -> str:
    """Strict UTF-8 (a UTF-8 BOM is dropped); InputFileError with the line of a bad byte."""
    for bom, name in _BOMS:
        if raw.startswith(bom):
            raise InputFileError(f"the file is {name} encoded; save it as UTF-8")
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    if b"\0" in raw:
        line = raw.count(b"\n", 0, raw.index(b"\0")) + 1
        raise InputFileError(f"line {line}: a NUL byte (binary or UTF-16 file?); expected UTF-8")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        line = raw.count(b"\n", 0, e.start) + 1
        column = e.start - (raw.rfind(b"\n", 0, e.start) + 1) + 1
        raise InputFileError(
            f"line {line}, column {column}: not UTF-8 text (Latin-1 or another encoding?); "
            "save it as UTF-8"
        ) from None


def read_text(path: Path, limit: int) -> str:
    """Bounded, non-blocking, strict-UTF-8 read of a regular file (see the module docstring)."""
    return decode_text(read_bytes(path, limit))
