"""FmuUnit: any FMI 2.0 or 3.0 co-simulation FMU behind the unit contract (cosim.unit).

Scalar float variables map to vector ports by the structured naming convention: `tau[1]` ..
`tau[6]` form port `tau` of size 6 (`W[1,1]` .. `W[2,3]` form `W` of size 6, row-major);
a name without brackets is a port of size 1. Causality input / output / parameter gives the
port kind; units come from the modelDescription. Value references are resolved once, at
construction; the hot path (set inputs, doStep, get outputs) is one fmiSetReal / fmiDoStep /
fmiGetReal each, on preallocated ctypes arrays.

Lifecycle (see cosim.unit): construct (reads modelDescription only) -> setup (extract,
instantiate, set parameters and start values, enter initialization) -> set_inputs -> start
(exit initialization) -> {set_inputs, do_step, get_outputs}* -> end (terminate, free; never
raises). Every FMI call goes through `FmiApi.call`, which raises FmiCallError naming the
function and status; the master wraps it in UnitError. `reset()` returns to the state right
after start(). FMU states from save_state() stay valid until end().
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from ctypes import c_double, c_uint, c_void_p
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

from cosim.portnames import split_name
from cosim.time import to_s
from cosim.unit import Port, Unit, UnitDescription
from cosim.units import fmu_archive
from cosim.units.fmi_calls import Fmi2Api, Fmi3Api, FmiApi, FmiCallError
from cosim.units.fmu_archive import FmuFileError

__all__ = ["FmuUnit", "FmuState", "FmiCallError", "FmuFileError"]

_REAL_TYPES = {"Real", "Float64"}


@dataclass(frozen=True)
class _PortMap:
    """A vector port and the value references of its elements, in element order."""

    port: Port
    vrs: tuple[int, ...]


@dataclass
class FmuState:
    """An FMU state handle from save_state(); valid until the unit's end()."""

    pointer: c_void_p
    unit: str


def map_ports(variables, causality: str) -> list[_PortMap]:
    """Group float scalar variables of one causality into vector ports (structured names)."""
    groups: dict[str, list[tuple[tuple[int, ...], Any]]] = {}
    for v in variables:
        if v.causality != causality or v.type not in _REAL_TYPES:
            continue
        base, idx = split_name(v.name)
        groups.setdefault(base, []).append((idx, v))
    out = []
    for base, members in groups.items():
        members.sort(key=lambda item: item[0])
        first = members[0][1]
        unit = first.unit or (first.declaredType.unit if first.declaredType else None) or ""
        start = tuple(float(v.start) if v.start is not None else 0.0 for _, v in members)
        port = Port(base, len(members), unit, first.description or "", start)
        out.append(_PortMap(port, tuple(v.valueReference for _, v in members)))
    return out


class _Block:
    """Preallocated value references and values for a list of ports (one FMI call for all)."""

    def __init__(self, maps: list[_PortMap]):
        vrs = [vr for m in maps for vr in m.vrs]
        self.n = len(vrs)
        self.vrs = (c_uint * self.n)(*vrs)
        self.values = (c_double * self.n)()
        self.view = np.ctypeslib.as_array(self.values) if self.n else np.zeros(0)
        self.slices: dict[str, slice] = {}
        k = 0
        for m in maps:
            self.slices[m.port.name] = slice(k, k + m.port.size)
            k += m.port.size


class FmuUnit(Unit):
    """An FMI 2.0 / 3.0 co-simulation FMU as a unit; see the module docstring."""

    def __init__(
        self,
        name: str,
        path: str | Path,
        feedthrough: bool = True,
        start_values: Mapping[str, np.ndarray | float] | None = None,
        logging_on: bool = False,
    ):
        super().__init__(name)
        self.path = Path(path)
        self.md = fmu_archive.read_model_description(self.path)  # FmuFileError if unusable
        if self.md.coSimulation is None:
            raise FmuFileError(self.path, "not a co-simulation FMU")
        if str(self.md.fmiVersion)[:1] not in ("2", "3"):
            raise FmuFileError(self.path, f"FMI version {self.md.fmiVersion!r} (need 2.0 or 3.0)")
        self.fmi_version = int(self.md.fmiVersion[0])
        fmu_archive.check_model(self.path, self.md)
        fmu_archive.check_binary(self.path, self.md.coSimulation.modelIdentifier, self.fmi_version)
        self.feedthrough = feedthrough
        self.start_values = dict(start_values or {})
        self.logging_on = logging_on
        cs = self.md.coSimulation
        # fmpy reports both FMI 2 and FMI 3 capability flags under the FMI 2 attribute names
        self.supports_state = bool(cs.canGetAndSetFMUstate)
        self.supports_serialize = bool(cs.canSerializeFMUstate)
        mv = self.md.modelVariables
        self._in = map_ports(mv, "input")
        self._out = map_ports(mv, "output")
        self._par = map_ports(mv, "parameter")
        self._inputs, self._outputs = _Block(self._in), _Block(self._out)
        self._par_maps = {m.port.name: m for m in self._par}
        self._api: FmiApi | None = None
        self._unzip: Path | None = None
        self._states: list[FmuState] = []
        self._dirty = False
        self._started = False
        self._setup_args: tuple[dict[str, np.ndarray], float] = ({}, 0.0)

    def describe(self) -> UnitDescription:
        return UnitDescription(
            inputs=tuple(m.port for m in self._in),
            outputs=tuple(m.port for m in self._out),
            parameters=tuple(m.port for m in self._par),
            feedthrough=self.feedthrough,
            kind="fmu",
            info={
                "path": str(self.path),
                "fmi_version": self.md.fmiVersion,
                "guid": self.md.guid,
                "model_name": self.md.modelName,
            },
        )

    # --- lifecycle ---
    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        values = {**self.start_values, **parameters}
        known = {m.port.name: m for m in (*self._in, *self._par)}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise KeyError(f"{self.name}: no input or parameter {unknown} (known: {sorted(known)})")
        self._setup_args = ({k: np.asarray(v, float) for k, v in values.items()}, to_s(start_ns))
        try:
            self._unzip = extraction_folder(self.name)
            fmu_archive.extract(self.path, self._unzip)
            cs = self.md.coSimulation
            cls, api_cls = (FMU2Slave, Fmi2Api) if self.fmi_version == 2 else (FMU3Slave, Fmi3Api)
            cwd = os.getcwd()
            try:  # fmpy changes into the library's folder to load it, and may not change back
                slave = cls(
                    guid=self.md.guid,
                    unzipDirectory=str(self._unzip),
                    modelIdentifier=cs.modelIdentifier,
                    instanceName=self.name,
                )
            except Exception as e:  # noqa: BLE001 - fmpy raises bare Exception on a failed load
                raise FmuFileError(self.path, f"cannot load its binary: {str(e)[-200:]}") from None
            finally:
                os.chdir(cwd)
            self._api = api = api_cls(slave)
            api.instantiate(self.name, self.md.guid, self._unzip, self.logging_on)
            self._initialize()
        except BaseException:
            self.end()  # the extraction folder goes, whatever failed
            raise

    @property
    def _fmi(self) -> FmiApi:
        if self._api is None:
            raise RuntimeError(f"unit {self.name!r} is not set up (or has ended)")
        return self._api

    def _initialize(self) -> None:
        """Apply setup values and enter initialization mode (after instantiate or reset)."""
        api = self._fmi
        values, start_s = self._setup_args
        for name, value in values.items():
            m = self._par_maps.get(name) or next(x for x in self._in if x.port.name == name)
            vrs = (c_uint * m.port.size)(*m.vrs)
            vals = (c_double * m.port.size)(*np.broadcast_to(value, (m.port.size,)))
            api.set_real(vrs, m.port.size, vals)
        api.enter_initialization(start_s)
        self._refresh_inputs()
        self._started = False

    def _refresh_inputs(self) -> None:
        if self._inputs.n:
            self._fmi.get_real(self._inputs.vrs, self._inputs.n, self._inputs.values)
        self._dirty = False

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        view, slices = self._inputs.view, self._inputs.slices
        for name, value in values.items():
            view[slices[name]] = value
        self._dirty = True

    def _flush(self) -> None:
        self._fmi.set_real(self._inputs.vrs, self._inputs.n, self._inputs.values)
        self._dirty = False

    def start(self) -> None:
        if self._dirty:
            self._flush()
        self._fmi.exit_initialization()
        self._started = True

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        if self._dirty:
            self._flush()
        self._fmi.do_step(t_ns / 1e9, dt_ns / 1e9)

    def get_outputs(self) -> dict[str, np.ndarray]:
        if self._dirty:
            self._flush()
        out = self._outputs
        if out.n:
            self._fmi.get_real(out.vrs, out.n, out.values)
        return {name: out.view[s].copy() for name, s in out.slices.items()}

    def reset(self) -> None:
        """Back to the state right after start() (or after setup() if not started)."""
        started = self._started
        self._fmi.reset()
        self._initialize()
        if started:
            self.start()

    def end(self) -> None:
        api, self._api = self._api, None
        if api is not None:
            for s in self._states:
                _quietly(api.free_state, s.pointer)
            self._states.clear()
            if api.c:
                _quietly(api.terminate)
            _quietly(api.free_instance)
            _quietly(api.slave.freeLibrary)
        if self._unzip is not None:
            remove_extraction(self._unzip)
            self._unzip = None

    # --- state ---
    def save_state(self) -> FmuState:
        self._require_state()
        if self._dirty:
            self._flush()
        state = FmuState(self._fmi.get_state(c_void_p()), self.name)
        self._states.append(state)
        return state

    def restore_state(self, state: FmuState) -> None:
        self._require_state()
        self._fmi.set_state(state.pointer)
        self._refresh_inputs()

    def serialize_state(self, state: FmuState) -> bytes:
        self._require_state()
        return self._fmi.serialize(state.pointer)

    def deserialize_state(self, blob: bytes) -> FmuState:
        self._require_state()
        state = FmuState(self._fmi.deserialize(blob), self.name)
        self._states.append(state)
        return state

    def _require_state(self) -> None:
        if not self.supports_state:
            raise NotImplementedError(f"FMU {self.path.name} cannot get and set its state")


# --- extraction folders: removed by end(), at interpreter exit, or by the next process ---
_PREFIX = "afp-fmu-"
_live: set[Path] = set()


def extraction_folder(unit: str) -> Path:
    """A fresh folder `afp-fmu-<pid>-<unit>-*` in TMPDIR, removed at exit if still there.

    Folders left by a process that no longer exists (killed by SIGKILL) are removed first."""
    _sweep_stale()
    safe = re.sub(r"[^A-Za-z0-9_]", "_", unit)[:40]
    folder = Path(tempfile.mkdtemp(prefix=f"{_PREFIX}{os.getpid()}-{safe}-"))
    _live.add(folder)
    return folder


def remove_extraction(folder: Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)
    _live.discard(folder)


@atexit.register
def _remove_all() -> None:
    for folder in list(_live):
        remove_extraction(folder)


def _sweep_stale() -> None:
    root = Path(tempfile.gettempdir())
    try:
        entries = list(root.glob(f"{_PREFIX}*"))
    except OSError:
        return
    for folder in entries:
        pid = folder.name[len(_PREFIX) :].split("-", 1)[0]
        if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
            shutil.rmtree(folder, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # exists, owned by someone else
    return True


def _quietly(fn, *args) -> None:
    try:
        fn(*args)
    except Exception:  # noqa: BLE001 - end() must not raise
        pass
