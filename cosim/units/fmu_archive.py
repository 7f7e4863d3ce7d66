"""Opening an FMU file safely: checks before anything is extracted or loaded.

An FMU is a zip archive holding modelDescription.xml and a native shared library. Loading the
library runs its code (SECURITY.md), so nothing here can make a hostile FMU safe; what it does
is refuse a broken or malformed one with one clear line BEFORE the process maps it, instead of a
SIGBUS, a traceback or a filled disk:

- the archive: a regular file of at most MAX_FMU_BYTES, a readable zip, at most MAX_ENTRIES
  entries, no entry with an absolute path, a `..` component, a backslash or a symlink mode,
  declared sizes summing to at most MAX_EXTRACT_BYTES (a zip bomb stops here, and extraction
  counts the bytes it really writes, so a lying header stops too);
- modelDescription.xml: at most MAX_XML_BYTES, no DOCTYPE/ENTITY (no entity expansion, no
  external entities), parsed by fmpy; errors give the XML line, never the XML text;
- the binary for this platform: present, an ELF shared object of this machine's class,
  byte order and architecture, whose header tables and every segment lie inside the file
  (a truncated library is what killed the process with SIGBUS when mapped).

Choice: the checks run in-process from the archive's bytes; the library is not test-loaded in
a child process (that would double the start-up cost of every FMU and still not make a
malicious one safe). A library that passes and then crashes takes the process down.
"""

from __future__ import annotations

import io
import os
import platform
import stat
import struct
import zipfile
from pathlib import Path, PurePosixPath
from typing import Any

from cosim.errors import CosimError

MAX_FMU_BYTES = 512 << 20
MAX_ENTRIES = 10_000
MAX_EXTRACT_BYTES = 1 << 30  # 1 GiB extracted at most
MAX_XML_BYTES = 32 << 20
_CHUNK = 1 << 20
_MACHINES = {"x86_64": 62, "amd64": 62, "aarch64": 183, "arm64": 183, "i686": 3, "i386": 3}


class FmuFileError(CosimError, ValueError):
    """An FMU file is unusable (not a zip, unsafe entries, bad modelDescription, bad binary).

    The message starts with the FMU's file name and says what is wrong in one line."""

    def __init__(self, path: Path | str, message: str):
        self.path = Path(path)
        super().__init__(f"FMU {self.path.name}: {message}")


def open_archive(path: Path) -> zipfile.ZipFile:
    """The FMU's zip, checked (see the module docstring); FmuFileError if refused."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise FmuFileError(path, f"cannot read: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise FmuFileError(path, "not a regular file")
    if st.st_size > MAX_FMU_BYTES:
        raise FmuFileError(path, f"larger than {MAX_FMU_BYTES >> 20} MiB")
    try:
        zf = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, EOFError, ValueError):
        raise FmuFileError(path, "not an FMU: not a readable zip archive") from None
    try:
        check_entries(path, zf.infolist())
    except BaseException:
        zf.close()
        raise
    return zf


def check_entries(path: Path, infos: list[zipfile.ZipInfo]) -> None:
    if len(infos) > MAX_ENTRIES:
        raise FmuFileError(path, f"more than {MAX_ENTRIES} entries")
    total = 0
    for info in infos:
        name = info.filename
        parts = PurePosixPath(name).parts
        if name.startswith("/") or "\\" in name or ".." in parts or (parts and ":" in parts[0]):
            raise FmuFileError(path, f"unsafe entry name {name[:80]!r} (absolute or with '..')")
        if stat.S_ISLNK(info.external_attr >> 16):
            raise FmuFileError(path, f"entry {name[:80]!r} is a symbolic link")
        total += info.file_size
    if total > MAX_EXTRACT_BYTES:
        raise FmuFileError(
            path, f"would extract {total >> 20} MiB (limit {MAX_EXTRACT_BYTES >> 20} MiB)"
        )


def read_member(path: Path, zf: zipfile.ZipFile, name: str, limit: int) -> bytes:
    """One entry's bytes, at most `limit` (counted while decompressing)."""
    try:
        info = zf.getinfo(name)
    except KeyError:
        raise FmuFileError(path, f"no {name} in the archive") from None
    if info.file_size > limit:
        raise FmuFileError(path, f"{name} is larger than {limit >> 20} MiB")
    out = io.BytesIO()
    _copy(path, zf, info, out, limit)
    return out.getvalue()


def _copy(path: Path, zf: zipfile.ZipFile, info: zipfile.ZipInfo, out: Any, limit: int) -> int:
    written = 0
    try:
        with zf.open(info) as src:
            while chunk := src.read(_CHUNK):
                written += len(chunk)
                if written > min(limit, info.file_size):
                    raise FmuFileError(path, f"{info.filename[:80]!r} is larger than it declares")
                out.write(chunk)
    except FmuFileError:
        raise
    except Exception as e:  # noqa: BLE001 - BadZipFile, zlib.error, EOFError: a corrupt stream
        name = info.filename[:80]
        raise FmuFileError(path, f"damaged archive entry {name!r} ({type(e).__name__})") from None
    return written


def read_model_description(path: Path) -> Any:
    """fmpy's ModelDescription of a checked FMU (FmuFileError if anything is wrong)."""
    from fmpy import read_model_description as fmpy_read

    with open_archive(path) as zf:
        xml = read_member(path, zf, "modelDescription.xml", MAX_XML_BYTES)
    head = xml[:4096].lower()
    if b"<!doctype" in head or b"<!entity" in xml.lower():
        raise FmuFileError(path, "modelDescription.xml declares a DOCTYPE or entities")
    only = io.BytesIO()
    with zipfile.ZipFile(only, "w") as z:
        z.writestr("modelDescription.xml", xml)
    only.seek(0)
    try:
        return fmpy_read(only)
    except Exception as e:  # noqa: BLE001 - lxml, fmpy validation: name the kind, not the text
        line = getattr(e, "lineno", None)
        where = f" at line {line}" if isinstance(line, int) else ""
        found = getattr(e, "problems", None)  # fmpy's schema validation: say what it found
        why = f": {str(found[0])[:150]}" if found else f" ({type(e).__name__})"
        raise FmuFileError(path, f"invalid modelDescription.xml{where}{why}") from None


def check_model(path: Path, md: Any) -> None:
    """Value references that would make two ports write one variable are refused.

    FMI 3 forbids any duplicate; FMI 2 allows aliases, but not between the variables the unit
    maps to ports (inputs, outputs, parameters), where one would silently overwrite another."""
    fmi3 = str(md.fmiVersion).startswith("3")
    seen: dict[tuple[str, int], str] = {}
    for v in md.modelVariables:
        if not fmi3 and v.causality not in ("input", "output", "parameter"):
            continue
        key = ("" if fmi3 else v.type, int(v.valueReference))
        if key in seen:
            raise FmuFileError(
                path,
                f"value reference {key[1]} is used by both {seen[key][:60]!r} and {v.name[:60]!r}",
            )
        seen[key] = v.name


def binary_name(model_identifier: str, fmi_version: int) -> str:
    """The archive path of the shared library for this platform (FMI 2.0 2.4, FMI 3.0 2.5)."""
    import fmpy

    plat = fmpy.platform if fmi_version == 2 else fmpy.platform_tuple
    return f"binaries/{plat}/{model_identifier}{fmpy.sharedLibraryExtension}"


def check_binary(path: Path, model_identifier: str, fmi_version: int) -> None:
    """The FMU's shared library for this platform exists and is a sane ELF object."""
    import fmpy

    name = binary_name(model_identifier, fmi_version)
    with open_archive(path) as zf:
        if name not in zf.namelist():
            raise FmuFileError(path, f"no binary for this platform ({name})")
        blob = read_member(path, zf, name, MAX_EXTRACT_BYTES)
    if fmpy.sharedLibraryExtension == ".so":
        problem = elf_problem(blob)
        if problem:
            raise FmuFileError(path, f"{name}: {problem}")


def elf_problem(blob: bytes) -> str | None:
    """Why `blob` is not a loadable ELF shared object for this machine (None if it looks so)."""
    if len(blob) < 64 or blob[:4] != b"\x7fELF":
        return "not an ELF shared library"
    ei_class, ei_data = blob[4], blob[5]
    is64 = struct.calcsize("P") == 8
    if ei_class != (2 if is64 else 1):
        return "built for another word size (32/64 bit)"
    if ei_data != (1 if struct.pack("=H", 1) == b"\x01\x00" else 2):
        return "built for another byte order"
    end = "<" if ei_data == 1 else ">"
    if is64:
        fields = struct.unpack_from(end + "HHIQQQIHHHHHH", blob, 16)
    else:
        fields = struct.unpack_from(end + "HHIIIIIHHHHHH", blob, 16)
    e_type, e_machine, _, _, e_phoff, e_shoff, _, _, phentsize, phnum, shentsize, shnum, _ = fields
    if e_type != 3:
        return "not a shared object (ELF type is not ET_DYN)"
    wanted = _MACHINES.get(platform.machine().lower())
    if wanted is not None and e_machine != wanted:
        return f"built for another architecture (ELF machine {e_machine})"
    size = len(blob)
    if phnum == 0 or e_phoff + phnum * phentsize > size:
        return "truncated or damaged (program headers beyond the end of the file)"
    if shnum and e_shoff + shnum * shentsize > size:
        return "truncated (section headers beyond the end of the file)"
    ph = end + ("IIQQQQQQ" if is64 else "IIIIIIII")
    for i in range(phnum):
        entry = struct.unpack_from(ph, blob, e_phoff + i * phentsize)
        p_type = entry[0]
        offset, filesz = (entry[2], entry[5]) if is64 else (entry[1], entry[4])
        if p_type == 1 and offset + filesz > size:  # PT_LOAD
            return "truncated (a loadable segment lies beyond the end of the file)"
    return None


def extract(path: Path, dest: Path) -> None:
    """Extract a checked FMU into the empty folder `dest`, counting every byte written."""
    with open_archive(path) as zf:
        total = 0
        root = dest.resolve()
        for info in zf.infolist():
            target = (root / info.filename).resolve()
            if not target.is_relative_to(root):
                raise FmuFileError(path, f"unsafe entry name {info.filename[:80]!r}")
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            with open(target, "wb") as out:
                total += _copy(path, zf, info, out, MAX_EXTRACT_BYTES - total)
