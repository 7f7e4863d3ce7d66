"""Small C kernels built with the system C compiler on first use, kept in a cache folder.

The recorder's row formatter (cosim/observers/csvfmt.c) and the FMU stepping kernel
(cosim/units/fmu_kernel.c) are plain C files next to their Python modules. Each is compiled
once per source version (the file name carries a hash of the source, compiler and flags) and
loaded with ctypes; a caller that gets None runs its pure Python path, which gives the same
results, slower.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

FLAGS = ("-O2", "-shared", "-fPIC", "-std=c11")


def cache_dir() -> Path:
    """`$AFP_COSIM_NATIVE_CACHE`, else `afp-cosim/` in the user's cache folder."""
    env = os.environ.get("AFP_COSIM_NATIVE_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "afp-cosim"


def build(source: Path, extra: tuple[str, ...] = ()) -> Path:
    """The shared library of `source` (built now unless cached); OSError without a compiler,
    subprocess.SubprocessError if it does not compile."""
    text = source.read_bytes()
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise OSError("no C compiler")
    flags = [*FLAGS, *extra]
    key = hashlib.sha256(text + " ".join([cc, *flags]).encode()).hexdigest()[:16]
    target = cache_dir() / f"{source.stem}-{key}.so"
    if target.is_file():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        built = Path(tmp) / target.name
        subprocess.run(
            [cc, *flags, "-o", str(built), str(source), "-lm"],
            check=True, capture_output=True, timeout=120,
        )  # fmt: skip
        os.replace(built, target)  # atomic: a concurrent build leaves one whole file
    return target


def load(source: Path) -> ctypes.CDLL | None:
    """The built and loaded library of `source`, or None (no compiler, does not build)."""
    try:
        return ctypes.CDLL(str(build(source)))
    except (OSError, subprocess.SubprocessError):
        return None
