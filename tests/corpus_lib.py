"""A seeded generator of malformed scenarios, mutated from the shipped ones, and its judge.

Each case is a folder holding copies of the shipped scenarios (so `extends` works) plus the
mutated file and whatever files the mutation needs (a FIFO, a ragged table, a broken FMU, a
secret file it must not echo). `judge` validates it in-process, the way `cosim validate`
does, and sorts the outcome into the rows of the table in issue 14:

  rejected      ScenarioError; every problem names its file and a key path (or a line, or is
                about the whole file: encoding, size, not a regular file)
  unlocated     rejected, but a problem lacks its file or key path
  traceback     any other exception escaped
  hang          the case took longer than the guard (SIGALRM)
  accepted      validation passed although the mutation is known to be invalid
  kind_gap      the same, for a range only a unit kind's own schema can know (substeps: 1e9)
  leaked        a message quoted the content of a file the scenario pointed at
  valid         validation passed, and the mutation may well be valid

`expect` says what a mutation makes: "invalid" (known bad) or "any" (may be valid).
Used by tests/test_bad_input_corpus.py (small default) and bench/bench_bad_input_corpus.py.
"""

from __future__ import annotations

import copy
import os
import random
import shutil
import signal
import struct
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SECRET = "SECRET-7d41c2"  # written into files a case points at; must never appear in messages
FILE_LEVEL = (
    "line ",
    "the file is ",
    "file too large",
    "not a regular file",
    "cannot read",
    "file not found",
    "expected a mapping at the top level",
)

BAD_DURATIONS = [1e308, float("inf"), float("-inf"), float("nan"), "1e999 s", "\uff11 ms",
                 "1 parsec", -1, "-5 ms", "1e30", 1e30, True, [], {}, "0.1 ns", "", "ms",
                 "1" * 200 + " s", 10**400]  # fmt: skip
BAD_NUMBERS = [float("nan"), float("inf"), float("-inf"), "1", True, [], {}, 10**30]
BAD_NAMES = ["../../x", "/abs/path", "..", ".", "a/b", " x", "x" * 100, "\u540d\u524d",
             "a\\b", "a\0b", "-x"]  # fmt: skip
BAD_UNIT_NAMES = ["../u", "a.b", "1abc", "\u00fc", "a b", "", "x" * 80]
SCALARS = [0, -1, 1.5, "text", True, None, [], {}, [1, "a"], {"k": 1}, 1e308, "1 ms"]


@dataclass
class Case:
    category: str
    expect: str  # "invalid" or "any"
    text: bytes | None = None  # the mutated scenario file (None: made by `setup`)
    entry: str = "case.yaml"
    setup: Callable[[Path], None] | None = None  # adds files to the case folder
    notes: str = ""


@dataclass
class Outcome:
    case: Case
    row: str
    detail: str = ""


@dataclass
class Corpus:
    seed: int
    sources: dict[str, dict] = field(default_factory=dict)  # shipped name -> parsed mapping
    texts: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for p in sorted(SCENARIOS.glob("*.yaml")):
            self.texts[p.name] = p.read_text()
            self.sources[p.name] = yaml.safe_load(self.texts[p.name])


def dump(data) -> bytes:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True).encode()


def _leaves(data, path=()):
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(data, list) and data and not all(isinstance(v, int | float) for v in data):
        for i, v in enumerate(data):
            yield from _leaves(v, path + (i,))
    else:
        yield path, data


def _set(data, path, value):
    for k in path[:-1]:
        data = data[k]
    data[path[-1]] = value


def _get(data, path):
    for k in path:
        data = data[k]
    return data


def _durations(data) -> list[tuple]:
    out = [("time", k) for k in ("start", "stop", "step") if k in data.get("time", {})]
    units = data.get("units") or {}
    out += [("units", u, "period") for u, c in units.items() if "period" in (c or {})]
    if "period" in (data.get("record") or {}):
        out.append(("record", "period"))
    for m, c in (data.get("metrics") or {}).items():
        if isinstance(c, dict):
            out += [("metrics", m, "window", i) for i in range(len(c.get("window", [])))]
    return out


def _parameters(rng: random.Random, data) -> list[tuple]:
    out = []
    for u, c in (data.get("units") or {}).items():
        for p, v in ((c or {}).get("parameters") or {}).items():
            index = (rng.randrange(len(v)),) if isinstance(v, list) and v else ()
            out.append(("units", u, "parameters", p) + index)
    return out


def _mutate_data(rng: random.Random, name: str, data: dict) -> Case:
    kind = rng.choice(["duration", "parameter", "name", "unit_name", "unknown_key", "swap",
                       "zero_period", "int", "float_field", "connection", "nesting",
                       "metric_name", "variant_name", "delete", "kind_range"])  # fmt: skip
    d = copy.deepcopy(data)
    if kind == "kind_range":
        return _kind_range(rng, d)
    if kind == "duration" and _durations(d):
        _set(d, rng.choice(_durations(d)), rng.choice(BAD_DURATIONS))
        return Case("duration", "invalid", dump(d))
    if kind == "parameter" and _parameters(rng, d):
        _set(d, rng.choice(_parameters(rng, d)), rng.choice(BAD_NUMBERS))
        return Case("parameter", "invalid", dump(d))
    if kind == "name":
        d["name"] = rng.choice(BAD_NAMES)
        return Case("name", "invalid", dump(d))
    if kind == "unit_name" and d.get("units"):
        old = rng.choice(list(d["units"]))
        d["units"] = {(rng.choice(BAD_UNIT_NAMES) if k == old else k): v
                      for k, v in d["units"].items()}  # fmt: skip
        return Case("unit_name", "invalid", dump(d))
    if kind == "metric_name" and d.get("plots"):
        section = rng.choice(["plots", "metrics"])
        if d.get(section):
            d[section][rng.choice(BAD_NAMES)] = next(iter(d[section].values()))
            return Case("metric_name", "invalid", dump(d))
    if kind == "variant_name" and d.get("compare"):
        variants = d["compare"]["variants"]
        variants[rng.choice(BAD_NAMES)] = next(iter(variants.values()))
        return Case("variant_name", "invalid", dump(d))
    if kind == "unknown_key":
        targets = [()] + [(s,) for s in ("time", "record") if isinstance(d.get(s), dict)]
        targets += [("units", u) for u in d.get("units", {})]
        targets += [("metrics", m) for m in d.get("metrics") or {}]
        target = rng.choice([t for t in targets if isinstance(_get(d, t), dict)])
        _get(d, target)[rng.choice(["omegaa", "solvr", "tme", "unitz", "x"])] = 1
        return Case("unknown_key", "invalid", dump(d))
    if kind == "zero_period":
        units = d.get("units") or {}
        where = rng.choice([("time", "step")] + [("units", u, "period") for u in units])
        if where[0] == "time":
            d.setdefault("time", {})["step"] = rng.choice([0, "0 ms", "0 s"])
        else:
            d["units"][where[1]]["period"] = rng.choice([0, "0 ms", 1e7, "1e5 min"])
        return Case("zero_period", "invalid", dump(d))
    if kind == "int":
        d["seed"] = rng.choice([2**64, 1.5, "1", True, [1], -(2**70)])
        return Case("int", "invalid", dump(d))
    metrics = [m for m, c in (d.get("metrics") or {}).items() if isinstance(c, dict)]
    if kind == "float_field" and metrics:
        m = rng.choice(metrics)
        d["metrics"][m]["scale"] = rng.choice([float("nan"), float("inf"), "big", True])
        return Case("float_field", "invalid", dump(d))
    if kind == "connection" and not d.get("extends"):
        d.setdefault("connections", []).append(
            rng.choice(["a.b -> ", "->", "x" * 5000, "robot.q -> robot.q", 5, {"src": 1}])
        )
        return Case("connection", "invalid", dump(d))
    if kind == "nesting":
        path, _ = rng.choice(list(_leaves(d)))
        if path:
            _set(d, path, "NEST-HERE")
            n = rng.choice([40, 200, 600, 5000])
            text = dump(d).replace(b"NEST-HERE", b"[" * n + b"1" + b"]" * n)
            return Case("nesting", "invalid", text)
    if kind == "delete" and d.get("units") and not d.get("extends"):
        unit = rng.choice(list(d["units"]))
        del d["units"][unit]["kind"]
        return Case("delete", "invalid", dump(d))
    # random type swap of a leaf: may be valid (a duration 5 for '5 ms'), judged loosely
    path, _ = rng.choice(list(_leaves(d)))
    if path:
        _set(d, path, copy.deepcopy(rng.choice(SCALARS)))
    return Case("swap", "any", dump(d))


KIND_RANGES = {  # kind -> (where under the unit, bad values): checked by each kind's schema
    "serial_robot": (("options", "substeps"), [10**9, 0, -1, "2"]),
    "parallel_robot": (("options", "newton_tolerance"), [-1, 0, float("nan")]),
    "fourier": (("parameters", "omega0"), [0, -0.0]),
    "controller": (("parameters", "dt"), [0, -1e-3, 1e-12]),
}


def _kind_range(rng: random.Random, d: dict) -> Case:
    """A value of the right type that a unit kind cannot use (substeps: 1e9, dt: 0, ...)."""
    units = [(n, u) for n, u in d.get("units", {}).items() if u.get("kind") in KIND_RANGES]
    if not units or d.get("extends"):
        d["units"] = {"src": {"kind": "fourier", "parameters": {"omega0": 0}}}
        return Case("kind_range", "invalid-kind", dump(d))
    name, unit = rng.choice(units)
    (section, key), values = KIND_RANGES[unit["kind"]]
    unit.setdefault(section, {})[key] = rng.choice(values)
    return Case("kind_range", "invalid-kind", dump(d))


def _mutate_text(rng: random.Random, name: str, text: str) -> Case:
    kind = rng.choice(["dup", "latin1", "utf16", "nul", "truncate", "bracket", "big",
                       "alias_self", "laughs", "bom", "tab"])  # fmt: skip
    if kind == "dup":
        first = next(line for line in text.splitlines() if line and line[0].isalpha())
        return Case("duplicate_key", "invalid", (text + "\n" + first + "\n").encode())
    if kind == "latin1":
        return Case("encoding", "invalid", ("# caf\u00e9\n" + text).encode("latin-1", "replace"))
    if kind == "utf16":
        return Case("encoding", "invalid", text.encode(rng.choice(["utf-16", "utf-32"])))
    if kind == "nul":
        k = rng.randrange(len(text))
        return Case("encoding", "invalid", (text[:k] + "\0" + text[k:]).encode())
    if kind == "truncate":
        return Case("syntax", "any", text[: rng.randrange(len(text))].encode())
    if kind == "bracket":
        return Case("syntax", "invalid", (text + "\nunits: [1, 2\n").encode())
    if kind == "big":
        return Case("size", "invalid", (text + "#" + "x" * (2 << 20) + "\n").encode())
    if kind == "alias_self":
        return Case("alias", "invalid", (text + "\nrecord: &r {signals: [*r]}\n").encode())
    if kind == "laughs":
        lines = ["lol0: &l0 [x, x, x, x, x, x, x, x, x, x]"]
        lines += [f"lol{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 10) + "]" for i in range(1, 9)]
        return Case("alias", "invalid", (text + "\n" + "\n".join(lines) + "\n").encode())
    if kind == "bom":
        return Case("encoding", "any", b"\xef\xbb\xbf" + text.encode())
    return Case("syntax", "any", text.replace("  ", "\t", 1).encode())


def _file_case(rng: random.Random, name: str, data: dict) -> Case:
    """A scenario that reads a file: extends, a table or an FMU, pointing somewhere bad."""
    target, maker, expect = rng.choice(FILE_TARGETS)
    d = copy.deepcopy(data)
    how = rng.choice(["extends", "table", "fmu"])
    if how == "extends":
        d = {"extends": target, "name": "child"}
    elif how == "table":
        d.setdefault("units", {})["tab"] = {"kind": "table", "options": {"file": target}}
    else:
        d.setdefault("units", {})["ext"] = {"kind": "fmu", "path": target}
    if how != "extends" and target == "good.csv":
        expect = "any"
    if how == "fmu" and target == "good.csv":
        expect = "invalid"  # a CSV is no FMU
    if how == "extends" and target in ("good.csv",):
        expect = "invalid"

    def setup(folder: Path) -> None:
        if maker is not None:
            maker(folder / target if not target.startswith("/") else folder / "unused")

    return Case(f"file_{how}", expect, dump(d), setup=setup, notes=target)


def _fifo(path: Path) -> None:
    os.mkfifo(path)


def _write(content: bytes) -> Callable[[Path], None]:
    def make(path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content)

    return make


def _zip(entries: dict[str, bytes], truncate: int = 0) -> Callable[[Path], None]:
    def make(path: Path) -> None:
        with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
            for n, b in entries.items():
                zf.writestr(n, b)
        if truncate:
            raw = path.read_bytes()
            path.write_bytes(raw[: len(raw) // truncate])

    return make


def _chain(n: int) -> Callable[[Path], None]:
    def make(path: Path) -> None:
        for i in range(n):
            parent = f"chain{i + 1}.yaml" if i + 1 < n else "serial_smc.yaml"
            (path.parent / f"chain{i}.yaml").write_text(f"extends: {parent}\n")

    return make


def _cycle(path: Path) -> None:
    path.write_text("extends: cycle_b.yaml\n")
    (path.parent / "cycle_b.yaml").write_text("extends: cycle_a.yaml\n")


_SECRET_TEXT = f"{SECRET}: 1\nroot:x:0:0:{SECRET}:/root:/bin/sh\n".encode()
_MD = b'<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0"/>'
FILE_TARGETS: list[tuple[str, Callable[[Path], None] | None, str]] = [
    ("/dev/zero", None, "invalid"),
    ("/etc/passwd", None, "invalid"),
    ("../outside.yaml", None, "invalid"),
    ("fifo.yaml", _fifo, "invalid"),
    ("missing.yaml", None, "invalid"),
    (".", None, "invalid"),
    ("secret.txt", _write(_SECRET_TEXT), "invalid"),
    ("latin.csv", _write("time,a\n0,1\n1,\xe9\n".encode("latin-1")), "invalid"),
    ("ragged.csv", _write(b"time,a,b\n0,1,2\n1,2\n2,3,4\n"), "invalid"),
    ("nan.csv", _write(b"time,a\n0,1\n1,nan\n2,3\n"), "invalid"),
    ("empty.csv", _write(b""), "invalid"),
    ("secret.csv", _write(f"time,a\n0,{SECRET}\n1,2\n".encode()), "invalid"),
    ("good.csv", _write(b"time,a\n0,1\n1,2\n2,3\n"), "any"),
    ("notzip.fmu", _write(b"PK\x03\x04 this is not a zip " + bytes(64)), "invalid"),
    ("truncated.fmu", _zip({"modelDescription.xml": _MD * 50}, truncate=2), "invalid"),
    ("slip.fmu", _zip({"../../evil.txt": b"x", "modelDescription.xml": _MD}), "invalid"),
    ("bad_md.fmu", _zip({"modelDescription.xml": f"<{SECRET}".encode()}), "invalid"),
    ("chain0.yaml", _chain(10), "invalid"),
    ("cycle_a.yaml", _cycle, "invalid"),
    ("list.yaml", _write(b"- 1\n- 2\n"), "invalid"),
    (
        "elf.fmu",
        _zip(
            {
                "modelDescription.xml": _MD,
                "binaries/linux64/m.so": b"\x7fELF" + struct.pack("<B", 2) + bytes(11),
            }
        ),
        "invalid",
    ),  # fmt: skip
]


def generate(seed: int, n: int) -> list[Case]:
    """`n` cases, the same for the same seed."""
    rng = random.Random(seed)
    corpus = Corpus(seed)
    names = sorted(corpus.sources)
    cases = []
    for _ in range(n):
        name = rng.choice(names)
        for _attempt in range(10):  # a mutation that does not fit this scenario: draw again
            pick = rng.random()
            try:
                if pick < 0.55:
                    case = _mutate_data(rng, name, corpus.sources[name])
                elif pick < 0.8:
                    case = _mutate_text(rng, name, corpus.texts[name])
                else:
                    case = _file_case(rng, name, corpus.sources[name])
                break
            except (TypeError, KeyError, AttributeError, IndexError, StopIteration):
                continue
        else:
            case = _mutate_text(rng, name, corpus.texts[name])
        case.notes = f"{name}: {case.notes}"
        cases.append(case)
    return cases


class _Hang(Exception):
    pass


def _alarm(signum, frame):
    raise _Hang()


def judge(case: Case, folder: Path, guard_s: int = 30) -> Outcome:
    """Validate one case in `folder` (a fresh, empty folder) and sort the outcome."""
    from cosim.errors import ScenarioError
    from cosim.scenario.apply import plan_scenario

    cell = folder / "cell"
    cell.mkdir(parents=True)
    for src in SCENARIOS.glob("*.yaml"):
        shutil.copyfile(src, cell / src.name)
    (folder / "outside.yaml").write_text("name: outside\n")
    if case.setup is not None:
        case.setup(cell)
    if case.text is not None:
        (cell / case.entry).write_bytes(case.text)
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(guard_s)
    try:
        plan_scenario(cell / case.entry)
    except _Hang:
        return Outcome(case, "hang")
    except ScenarioError as e:
        signal.alarm(0)
        return _rejected(case, e, cell)
    except Exception as e:  # noqa: BLE001 - this is what the corpus looks for
        signal.alarm(0)
        return Outcome(case, "traceback", f"{type(e).__name__}: {e}"[:300])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    if case.expect == "invalid-kind":
        return Outcome(case, "kind_gap")
    return Outcome(case, "accepted" if case.expect == "invalid" else "valid")


def _rejected(case: Case, error, cell: Path) -> Outcome:
    text = str(error)
    if SECRET in text:
        return Outcome(case, "leaked", text[:300])
    for p in error.problems:
        named = bool(p.file) and Path(p.file).exists()
        located = bool(p.path) or p.message.startswith(FILE_LEVEL)
        if not (named and located):
            return Outcome(case, "unlocated", str(p)[:300])
    return Outcome(case, "rejected")


ROWS = {
    "rejected": "rejected before running, message names file and key path (or line)",
    "unlocated": "rejected, message without file or key path",
    "traceback": "Python traceback",
    "hang": "hang (longer than the guard)",
    "accepted": "accepted although invalid",
    "kind_gap": "accepted although invalid: a unit kind's option/parameter range",
    "leaked": "message quoted a file's content",
    "valid": "valid (the mutation may be valid)",
}


def run(seed: int, n: int, root: Path, guard_s: int = 30) -> list[Outcome]:
    """Generate and judge `n` cases under `root` (one subfolder each)."""
    outcomes = []
    for i, case in enumerate(generate(seed, n)):
        outcomes.append(judge(case, root / f"case{i:05d}", guard_s))
    return outcomes


def table(outcomes: list[Outcome]) -> str:
    counts = {row: sum(o.row == row for o in outcomes) for row in ROWS}
    lines = ["| outcome | count |", "|---|---:|"]
    lines += [f"| {label} | {counts[row]} |" for row, label in ROWS.items()]
    return "\n".join(lines)
