"""FmuUnit: any FMI 2.0 or 3.0 co-simulation FMU behind the unit contract (cosim.unit).

Variables map to typed vector ports (cosim.units.fmu_variables): every FMI 2 / FMI 3 numeric
and Boolean type keeps its own dtype through set/get (an Int64 is never rounded through a
float); FMI 3 arrays and structured names (`tau[1]` ..) are vector ports. Value references
are resolved once, at construction; the hot path (set inputs, doStep, get outputs) is one
fmiSet<Type> / fmiDoStep / fmiGet<Type> per FMI type used, on preallocated ctypes arrays.

Output timing, per port, from ModelStructure (cosim.unit):
- an output that depends on no input is a state port: read after doStep(t, dt), valid at t + dt;
- an output that depends on inputs is direct feedthrough: read at t after the inputs of t are
  set and BEFORE doStep(t, dt), so it is y(t) = f(x(t), u(t)) as the standard defines it.
`feedthrough=True` overrides this with the discrete-controller convention of our exported
FMUs (every output read after doStep(t, dt) is the sample computed from the inputs at t, the
value AT t); `feedthrough=False` makes every output a state port.

Lifecycle (see cosim.unit): construct (reads modelDescription only; refuses start values
the standard does not allow to be set, naming the rule) -> setup (extract, instantiate, set
parameters and start values while instantiated, enter initialization) -> set_inputs ->
start (exit initialization) -> {set_inputs, do_step, get_outputs}* -> end (terminate, free;
never raises). Every FMI call goes through `FmiApi.call`, which raises FmiCallError naming
the function and status; the master wraps it in UnitError. An FMU that asks to end the
simulation (fmi2Discard + fmi2Terminated, FMI 3 terminateSimulation) raises StopRequested:
a requested stop, not a failure. `reset()` returns to the state right after start(). FMU
states from save_state() stay valid until end().
"""

from __future__ import annotations

import atexit
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from ctypes import c_uint, c_void_p
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import PortError
from cosim.time import to_s
from cosim.unit import StopRequested, Unit, UnitDescription
from cosim.units import fmu_archive
from cosim.units.fmi_calls import (
    Fmi2Api,
    Fmi3Api,
    FmiApi,
    FmiCallError,
    LibraryLoadError,
    StepResult,
)
from cosim.units.fmu_archive import FmuFileError
from cosim.units.fmu_variables import PortMap, map_ports, settable

__all__ = ["FmuUnit", "FmuState", "FmiCallError", "FmuFileError"]


@dataclass
class FmuState:
    """An FMU state handle from save_state(); valid until the unit's end()."""

    pointer: c_void_p
    unit: str


class _Block:
    """Preallocated value references and values for a list of ports: one array per FMI type,
    so one get or set call per type moves every port (the C names and arguments are made
    once, here, for the hot path)."""

    def __init__(self, maps: list[PortMap], api: type[FmiApi]):
        types = api.types
        self.groups: list[tuple[str, str, tuple[Any, ...]]] = []  # get name, set name, args
        self.where: dict[str, tuple[np.ndarray, slice, str]] = {}
        by_type: dict[str, list[PortMap]] = {}
        for m in maps:
            by_type.setdefault(m.fmi_type, []).append(m)
        for fmi_type, ms in by_type.items():
            vrs = [vr for m in ms for vr in m.vrs]
            n = sum(m.port.size for m in ms)
            values = (types[fmi_type][0] * n)()
            view = np.ctypeslib.as_array(values)
            c_name = types[fmi_type][1]
            args = ((c_uint * len(vrs))(*vrs), len(vrs), values) + (
                (n,) if api.version == 3 else ()
            )
            self.groups.append((f"{api.prefix}Get{c_name}", f"{api.prefix}Set{c_name}", args))
            k = 0
            for m in ms:
                self.where[m.port.name] = (view, slice(k, k + m.port.size), m.port.dtype)
                k += m.port.size

    def get(self, api: FmiApi) -> None:
        for name, _, args in self.groups:
            api.call(name, *args)

    def set(self, api: FmiApi) -> None:
        for _, name, args in self.groups:
            api.call(name, *args)


class FmuUnit(Unit):
    """An FMI 2.0 / 3.0 co-simulation FMU as a unit; see the module docstring."""

    def __init__(
        self,
        name: str,
        path: str | Path,
        feedthrough: bool | None = None,
        start_values: Mapping[str, Any] | None = None,
        logging_on: bool = False,
    ):
        super().__init__(name)
        self.path = Path(path)
        self.md = md = fmu_archive.read_model_description(self.path)  # FmuFileError if unusable
        if md.coSimulation is None:
            raise FmuFileError(self.path, "not a co-simulation FMU")
        if str(md.fmiVersion)[:1] not in ("2", "3"):
            raise FmuFileError(self.path, f"FMI version {md.fmiVersion!r} (need 2.0 or 3.0)")
        self.fmi_version = int(md.fmiVersion[0])
        fmu_archive.check_model(self.path, md)
        fmu_archive.check_binary(self.path, md.coSimulation.modelIdentifier, self.fmi_version)
        _refuse_clocks(self.path, md)
        self.feedthrough = feedthrough
        self.logging_on = logging_on
        cs = md.coSimulation
        # fmpy reports both FMI 2 and FMI 3 capability flags under the FMI 2 attribute names
        self.supports_state = bool(cs.canGetAndSetFMUstate)
        self.supports_serialize = bool(cs.canSerializeFMUstate)
        v = self.fmi_version
        self._in = map_ports(md, v, ("input",))
        self._out = map_ports(md, v, ("output",))
        self._par, self._unsettable = settable(md, v)
        api_cls = Fmi2Api if v == 2 else Fmi3Api
        self._api_cls: type[FmiApi] = api_cls
        self._inputs = _Block(self._in, api_cls)
        direct = [m for m in self._out if feedthrough is None and m.feedthrough]
        self._direct = _Block(direct, api_cls)  # got before doStep (module docstring)
        self._after = _Block([m for m in self._out if m not in direct], api_cls)
        where = {**self._direct.where, **self._after.where}
        self._reads = [(m.port.name, *where[m.port.name]) for m in self._out]
        self._direct_fresh = False  # the direct ports hold the values read before the step
        self._maps = {m.port.name: m for m in (*self._in, *self._par)}
        self.start_values = self._checked(dict(start_values or {}))
        self._api: FmiApi | None = None
        self._unzip: Path | None = None
        self._states: list[FmuState] = []
        self._dirty = False
        self._started = False
        self._stop_at: int | None = None  # the FMU asked to end the run at this time (ns)
        self._stop_reason = ""
        self._setup_args: tuple[dict[str, np.ndarray], float] = ({}, 0.0)

    def describe(self) -> UnitDescription:
        state = tuple(m.port.name for m in self._out if not m.feedthrough)
        if self.feedthrough is None:
            ft = any(m.feedthrough for m in self._out)
        else:
            ft, state = self.feedthrough, ()
        return UnitDescription(
            inputs=tuple(m.port for m in self._in),
            outputs=tuple(m.port for m in self._out),
            parameters=tuple(m.port for m in self._par),
            feedthrough=ft,
            state_outputs=state if ft else (),
            unsettable=dict(self._unsettable),
            fixed_step=not self.md.coSimulation.canHandleVariableCommunicationStepSize,
            kind="fmu",
            may_stop=True,
            info={
                "path": str(self.path),
                "fmi_version": self.md.fmiVersion,
                "guid": self.md.guid,
                "model_name": self.md.modelName,
                "output_timing": "override" if self.feedthrough is not None else "ModelStructure",
            },
        )

    def _checked(self, values: Mapping[str, Any]) -> dict[str, np.ndarray]:
        """Values by name, typed; PortError naming the rule for what cannot be set."""
        out = {}
        for name, value in values.items():
            m = self._maps.get(name)
            if m is None:
                if name in self._unsettable:
                    raise PortError(
                        f"{self.name}: {name!r} cannot be set: {self._unsettable[name]}"
                    )
                known = ", ".join(sorted(self._maps)) or "none"
                raise PortError(
                    f"{self.name}: no input or settable variable {name!r} (known: {known})"
                )
            try:
                out[name] = m.port.coerce(value)
            except ValueError as e:
                raise PortError(f"{self.name}: {name}: {e}") from None
        return out

    # --- lifecycle ---
    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        values = self._checked({**self.start_values, **parameters})
        self._setup_args = (values, to_s(start_ns))
        try:
            self._unzip = extraction_folder(self.name)
            fmu_archive.extract(self.path, self._unzip)
            cs = self.md.coSimulation
            lib = self._unzip / fmu_archive.binary_name(cs.modelIdentifier, self.fmi_version)
            try:
                self._api = api = self._api_cls(lib, self.name)
            except LibraryLoadError as e:
                raise FmuFileError(self.path, f"cannot load its binary: {str(e)[-200:]}") from None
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
        """Set start values and parameters (instantiated: FMI 2.0 2.2.7, FMI 3.0 2.4.7.5),
        then enter initialization mode (after instantiate or reset)."""
        api = self._fmi
        values, start_s = self._setup_args
        for name, value in values.items():
            m = self._maps[name]
            if m.fmi_type == "String":
                api.set_strings(list(m.vrs), [str(x) for x in value])
            elif m.fmi_type == "Binary":
                api.set_binaries(list(m.vrs), [bytes(x) for x in value])
            else:
                arr = api.array(m.fmi_type, m.port.size)
                np.ctypeslib.as_array(arr)[:] = value
                api.set(m.fmi_type, (c_uint * len(m.vrs))(*m.vrs), len(m.vrs), arr, m.port.size)
        api.enter_initialization(start_s)
        self._refresh_inputs()
        self._started = False
        self._stop_at = None
        self._direct_fresh = False

    def _refresh_inputs(self) -> None:
        self._inputs.get(self._fmi)
        self._dirty = False

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        where = self._inputs.where
        for name, value in values.items():
            view, s, _ = where[name]
            view[s] = value
        self._dirty = True
        self._direct_fresh = False

    def _flush(self) -> None:
        self._inputs.set(self._fmi)
        self._dirty = False

    def start(self) -> None:
        if self._dirty:
            self._flush()
        self._fmi.exit_initialization()
        self._started = True
        self._direct_fresh = False

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        if self._stop_at is not None:  # asked to end when its last step completed: end here
            raise StopRequested(self._stop_reason, at_ns=t_ns)
        if self._dirty:
            self._flush()
        if self._direct.groups:  # y(t) from the inputs of t, before the step
            self._direct.get(self._fmi)
            self._direct_fresh = True
        api = self._fmi
        api.time = t = t_ns / 1e9
        result = api.do_step(t, dt_ns / 1e9)
        if result is not None:
            self._request_stop(result, t_ns, dt_ns)

    def _request_stop(self, result: StepResult, t_ns: int, dt_ns: int) -> None:
        """The FMU asks to end the simulation (FMI 2.0 4.2.3 fmi2Terminated, FMI 3.0 4.2.4
        terminateSimulation). It is not stepped again. A step that completed ends the run at
        its end, the next instant (where the FMU's outputs are valid, the time fmpy's and
        the reference results end on); one that stopped short ends it now, at last_time."""
        at = min(max(round(result.last_time * 1e9), t_ns), t_ns + dt_ns)
        messages = "; ".join(self._fmi.log)
        self._stop_reason = (
            f"FMU {self.path.name} requested to terminate at {result.last_time:g} s"
            + (f" ({messages})" if messages else "")
        )
        self._fmi.log.clear()
        if at < t_ns + dt_ns:
            raise StopRequested(self._stop_reason, at_ns=at)
        self._stop_at = at

    def get_outputs(self) -> dict[str, np.ndarray]:
        if self._dirty:
            self._flush()
        if not self._direct_fresh:  # at start, after a restore: read them now
            self._direct.get(self._fmi)
        self._after.get(self._fmi)
        return {name: np.array(view[s], dtype=dt) for name, view, s, dt in self._reads}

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
            api.unload()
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
        self._stop_at = None
        self._direct_fresh = False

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


def _refuse_clocks(path: Path, md: Any) -> None:
    """Clocked co-simulation needs event mode, which this importer does not use (FMI 3.0 5.2)."""
    clocks = [v for v in md.modelVariables if v.type == "Clock"]
    if clocks:
        c = clocks[0]
        kind = c.intervalVariability or "triggered"
        raise FmuFileError(
            path,
            f"clock {c.name!r} ({c.causality}, intervalVariability={kind}"
            + (f", interval {c.intervalDecimal} s" if c.intervalDecimal else "")
            + f"), {len(clocks)} clock(s) in all: clocked co-simulation (event mode) is not "
            "supported; only FMUs without clocks can be imported",
        )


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
