"""Where a scenario may read files: the scenario's folder tree, plus `--allow-path` folders.

`PathPolicy.resolve` turns a path written in a scenario into an absolute path: relative to the
folder of the file that wrote it, symlinks resolved, inside one of the policy's roots, and a
regular file (cosim.units.reading does the bounded reading itself).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from cosim.units.reading import (
    MAX_NAME_CHARS,
    MAX_PATH_CHARS,
    InputFileError,
    check_regular,
    shown,
)


@dataclass(frozen=True)
class PathPolicy:
    """Where a scenario may read files: `roots` (absolute, resolved folders).

    The roots are the folder of the scenario file given to the command plus every
    `--allow-path` folder. A path outside all of them is refused."""

    roots: tuple[Path, ...]

    @classmethod
    def for_scenario(cls, scenario: Path, allow: Iterable[str | Path] = ()) -> PathPolicy:
        roots = [Path(scenario).parent.resolve()]
        roots += [Path(a).expanduser().resolve() for a in allow]
        return cls(tuple(dict.fromkeys(roots)))

    def resolve(self, given: object, base: Path, what: str = "file") -> Path:
        """The absolute path of `given` (relative to folder `base`); InputFileError if refused."""
        if not isinstance(given, str) or not given.strip():
            raise InputFileError(f"expected a {what} path (a string), got {shown(str(given))}")
        if "\0" in given or len(given) > MAX_PATH_CHARS:
            raise InputFileError(f"not a usable path: {shown(given)}")
        if any(len(part) > MAX_NAME_CHARS for part in Path(given).parts):
            raise InputFileError(f"a path component is longer than {MAX_NAME_CHARS} characters")
        try:
            path = (Path(base) / Path(given).expanduser()).resolve()
        except (OSError, RuntimeError) as e:  # a symlink loop
            raise InputFileError(f"cannot resolve {shown(given)}: {e}") from e
        if not any(path.is_relative_to(root) for root in self.roots):
            raise InputFileError(
                f"{shown(given)} is outside the scenario's folder; "
                "pass --allow-path DIR to allow reading from DIR"
            )
        check_regular(path, given)
        return path
