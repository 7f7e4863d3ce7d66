"""A run's results folder: fresh per run, swapped in when the run ends, locked while it runs.

A run into `X` writes into `X.partial/` (created empty), and when it ends, in any final state,
renames the folder it replaces to `X.prev/` (one generation kept, the older one removed) and
`X.partial/` to `X/`. So `X/` never mixes files of two runs, and the previous result survives a
failed or interrupted run as `X.prev/`. A run killed outright (SIGKILL, power loss) leaves
`X.partial/` with a manifest saying `running`: the next run into `X` marks it `killed`, keeps
it as `X.killed/` and says so.

`X.lock` beside the folder (an flock, released by the kernel even after SIGKILL) keeps two
runs from writing one folder. A comparison's variants run into `InsideFolder`s within the
comparison's own folder: its one lock and its one `.prev` cover them all. No path of the
folder may be a symlink, and every file name is one plain component inside it (`child`), so
nothing is written outside the folder.
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cosim.errors import ResultsError

_BAD_NAMES = {"", ".", ".."}


def child(folder: Path, name: str, suffix: str = "") -> Path:
    """`folder/name+suffix`, refusing a name that is not one plain component (no '/', no '..',
    no NUL): a result, plot or variant name cannot point outside its folder."""
    if name in _BAD_NAMES or "/" in name or "\\" in name or "\0" in name or name.startswith("."):
        raise ResultsError(f"name {name!r} cannot be a file in the results folder")
    return folder / f"{name}{suffix}"


def _refuse_link(path: Path) -> None:
    if path.is_symlink():
        raise ResultsError(f"{path} is a symbolic link; refusing to write through it")


def write_json(path: Path, data: dict[str, Any]) -> None:
    """Write `path` atomically (a temporary beside it, then rename); never through a link."""
    _refuse_link(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    text = json.dumps(data, indent=2, default=str) + "\n"
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    try:
        fd = os.open(tmp, flags, 0o644)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                f.write(text)
            os.replace(tmp, path)
        except BaseException:
            tmp.unlink(missing_ok=True)
            raise
    except OSError as e:
        raise ResultsError(f"cannot write {path}: {_reason(e)}") from e


def _reason(e: OSError) -> str:
    return {errno.ENOSPC: "disk full", errno.EFBIG: "file size limit reached"}.get(
        e.errno or 0, e.strerror or str(e)
    )


class ResultsFolder:
    """The lifecycle of one run's folder (see the module docstring). Use as a context:
    `with ResultsFolder(X) as rf:` writes go to `rf.path`; `rf.publish()` swaps it in."""

    def __init__(self, final: Path, note: Callable[[str], None] | None = None):
        # absolute from the start: a library that changes the working directory mid-run
        # (fmpy after a failed load) cannot move where the results go
        self.shown = Path(final)
        try:
            child(self.shown.parent, self.shown.name)  # a plain name: not '.', '..' or hidden
        except ResultsError:
            raise ResultsError(
                f"results folder {str(final)!r} must end in a plain folder name "
                "(not '.', '..' or a hidden name): it is replaced as a whole"
            ) from None
        self.final = Path(os.path.abspath(final))
        parent, name = self.final.parent, self.final.name
        self.path = parent / f"{name}.partial"
        self.prev = parent / f"{name}.prev"
        self.killed = parent / f"{name}.killed"
        self.lock_path = parent / f"{name}.lock"
        self.note = note or (lambda text: None)
        self._lock_fd: int | None = None

    def __enter__(self) -> ResultsFolder:
        try:
            self.final.parent.mkdir(parents=True, exist_ok=True)
            for p in (self.final, self.path, self.prev, self.killed, self.lock_path):
                _refuse_link(p)
            self._lock()
        except OSError as e:
            raise ResultsError(f"cannot use results folder {self.shown}: {_reason(e)}") from e
        try:
            self._clear_stale()
            self.path.mkdir()
        except OSError as e:
            self._unlock()
            raise ResultsError(f"cannot use results folder {self.shown}: {_reason(e)}") from e
        except BaseException:
            self._unlock()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self._unlock()

    def _lock(self) -> None:
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0)
        fd = os.open(self.lock_path, flags, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise ResultsError(
                f"results folder {self.shown} is in use by another run (pid {holder}); "
                "wait for it to end or choose another folder with -o"
            ) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self._lock_fd = fd

    def _unlock(self) -> None:
        fd, self._lock_fd = self._lock_fd, None
        if fd is not None:
            os.close(fd)  # closing releases the flock; the file stays (harmless, reused)

    def _clear_stale(self) -> None:
        """A leftover X.partial: a run that was killed (manifest `running`) or never swapped."""
        if not self.path.exists():
            return
        manifest = self.path / "manifest.json"
        status = None
        try:
            data = json.loads(manifest.read_text(encoding="utf-8"))
            status = data.get("status")
        except (OSError, ValueError, AttributeError):
            data = None
        if data is not None and status == "running":
            data["status"] = "killed"
            data["error"] = "the process ended without a word (SIGKILL, power loss, OOM)"
            write_json(manifest, data)
            if self.killed.exists():
                shutil.rmtree(self.killed)
            self.path.rename(self.killed)
            self.note(
                f"note: an earlier run into {self.shown} was killed before it ended; its partial "
                f"results are in {self.shown.with_name(self.killed.name)}/ (status killed)"
            )
        else:
            shutil.rmtree(self.path)

    def publish(self) -> Path:
        """Swap the run's folder in as X; the folder it replaces becomes X.prev."""
        try:
            if self.final.exists():
                if self.prev.exists():
                    shutil.rmtree(self.prev)
                self.final.rename(self.prev)
            self.path.rename(self.final)
        except OSError as e:
            raise ResultsError(
                f"cannot swap {self.path.name} in as {self.shown}: {_reason(e)}; "
                f"the run's results stay in {self.shown.with_name(self.path.name)}"
            ) from e
        return self.final


class InsideFolder:
    """A run's folder inside one a ResultsFolder owns (a comparison's variant): created empty,
    with no lock, partial folder or `.prev` of its own (the owner's cover it); same interface."""

    def __init__(self, final: Path, note: Callable[[str], None] | None = None):
        self.shown = Path(final)
        child(self.shown.parent, self.shown.name)
        self.final = self.path = Path(os.path.abspath(final))

    def __enter__(self) -> InsideFolder:
        try:
            _refuse_link(self.final)
            self.final.mkdir(parents=True)
        except OSError as e:
            raise ResultsError(f"cannot use results folder {self.shown}: {_reason(e)}") from e
        return self

    def __exit__(self, *exc: object) -> None:
        pass

    def publish(self) -> Path:
        return self.final
