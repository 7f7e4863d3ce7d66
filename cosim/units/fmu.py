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

from collections.abc import Mapping
from ctypes import c_uint, c_void_p
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cosim.errors import PortError
from cosim.time import to_s
from cosim.unit import StopRequested, Unit, UnitDescription
from cosim.units import fmu_archive, tempdirs
from cosim.units.fmi_calls import (
    Fmi2Api,
    Fmi3Api,
    FmiApi,
    FmiCallError,
    LibraryLoadError,
    StepResult,
)
from cosim.units.fmu_archive import FmuFileError
from cosim.units.fmu_clocks import Clock, clocks_of
from cosim.units.fmu_variables import TEXT_TYPES, PortMap, map_ports, settable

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
        cs = md.coSimulation
        # event mode for time-based clocks (cosim.units.fmu_clocks); an FMU without event
        # mode handles its clocks itself. Early return when the FMU says it might (FMI 3.0 4.2.4)
        self.clocks: list[Clock] = clocks_of(self.path, md) if cs.hasEventMode else []
        self.event_mode = bool(self.clocks)
        self.early_return = self.fmi_version == 3 and bool(cs.mightReturnEarlyFromDoStep)
        self._plain = not (self.event_mode or self.early_return)  # one doStep per step
        self.feedthrough = feedthrough
        self.logging_on = logging_on
        # fmpy reports both FMI 2 and FMI 3 capability flags under the FMI 2 attribute names
        self.supports_state = bool(cs.canGetAndSetFMUstate)
        self.supports_serialize = bool(cs.canSerializeFMUstate)
        v = self.fmi_version
        self._in = map_ports(md, v, ("input",))
        self._out = map_ports(md, v, ("output",))
        self._par, self._unsettable = settable(md, v)
        api_cls = Fmi2Api if v == 2 else Fmi3Api
        self._api_cls: type[FmiApi] = api_cls
        self._inputs = _Block(_numeric(self._in), api_cls)
        direct = [m for m in self._out if feedthrough is None and m.feedthrough]
        after = [m for m in self._out if m not in direct]
        self._direct = _Block(_numeric(direct), api_cls)  # got before doStep (module docstring)
        self._after = _Block(_numeric(after), api_cls)
        where = {**self._direct.where, **self._after.where}
        self._reads = [(m.port.name, *where[m.port.name]) for m in _numeric(self._out)]
        # String / Binary ports: moved one call per port, outside the typed blocks
        self._text_in = {m.port.name: m for m in self._in if m.fmi_type in TEXT_TYPES}
        self._text_direct = [m for m in direct if m.fmi_type in TEXT_TYPES]
        self._text_after = [m for m in after if m.fmi_type in TEXT_TYPES]
        self._texts = bool(self._text_direct or self._text_after)
        self._text_pending: dict[str, np.ndarray] = {}
        self._text_values: dict[str, np.ndarray] = {}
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
        self._start_ns = 0
        self._fixed_step = not cs.canHandleVariableCommunicationStepSize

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
                "clocks": [c.name for c in self.clocks],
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
        self._start_ns = start_ns
        try:
            self._unzip = extraction_folder(self.name)
            fmu_archive.extract(self.path, self._unzip)
            cs = self.md.coSimulation
            lib = self._unzip / fmu_archive.binary_name(cs.modelIdentifier, self.fmi_version)
            try:
                self._api = api = self._api_cls(lib, self.name)
            except LibraryLoadError as e:
                raise FmuFileError(self.path, f"cannot load its binary: {str(e)[-200:]}") from None
            if isinstance(api, Fmi3Api):
                api.event_mode, api.early_return = self.event_mode, self.early_return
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
            if m.fmi_type in TEXT_TYPES:
                self._set_text(m, value)
            else:
                arr = api.array(m.fmi_type, m.port.size)
                np.ctypeslib.as_array(arr)[:] = value
                api.set(m.fmi_type, (c_uint * len(m.vrs))(*m.vrs), len(m.vrs), arr, m.port.size)
        api.enter_initialization(start_s)
        self._refresh_inputs()
        self._started = False
        self._stop_at = None
        self._direct_fresh = False

    def _set_text(self, m: PortMap, value: Any) -> None:
        if m.fmi_type == "String":
            self._fmi.set_strings(list(m.vrs), [str(x) for x in value])
        else:
            self._fmi.set_binaries(list(m.vrs), [bytes(x) for x in value])

    def _read_texts(self, maps: list[PortMap]) -> None:
        api = self._fmi
        for m in maps:
            get = api.get_strings if m.fmi_type == "String" else api.get_binaries
            value = np.empty(m.port.size, dtype=object)
            value[:] = get(list(m.vrs), m.port.size)
            self._text_values[m.port.name] = value

    def _refresh_inputs(self) -> None:
        self._inputs.get(self._fmi)
        self._text_pending.clear()
        self._dirty = False

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        where = self._inputs.where
        for name, value in values.items():
            w = where.get(name)
            if w is None:  # a String / Binary input
                self._text_pending[name] = value
                continue
            view, s, _ = w
            view[s] = value
        self._dirty = True
        self._direct_fresh = False

    def _flush(self) -> None:
        self._inputs.set(self._fmi)
        if self._text_pending:
            for name, value in self._text_pending.items():
                self._set_text(self._text_in[name], value)
            self._text_pending.clear()
        self._dirty = False

    def start(self) -> None:
        if self._dirty:
            self._flush()
        self._fmi.exit_initialization()
        if self.event_mode:  # exitInitializationMode left the FMU in event mode (FMI 3.0 4.3)
            self._handle_event(self._start_ns, self._ticking(self._start_ns), initial=True)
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
        if self._text_direct:
            self._read_texts(self._text_direct)
            self._direct_fresh = True
        if not self._plain:
            self._step_with_events(t_ns, dt_ns)
            return
        api = self._fmi
        api.time = t = t_ns / 1e9
        result = api.do_step(t, dt_ns / 1e9)
        if result is not None:
            self._request_stop(result, t_ns, dt_ns)

    # --- hooks of the native stepping kernel (cosim.units.fmu_kernel) ---
    def kernel_blocks(self) -> tuple[FmiApi | None, _Block, _Block, _Block]:
        """The API (None before setup, or when a step is more than one doStep: event mode,
        early return; or with String/Binary ports) and the input, direct-output and
        after-step blocks the kernel steps on."""
        plain = self._plain and not (self._text_in or self._texts)
        return self._api if plain else None, self._inputs, self._direct, self._after

    def kernel_stepped(
        self, status: int, flags: tuple[bool, bool, bool, float], t_ns: int, dt_ns: int
    ) -> None:
        """The kernel set the inputs, got the direct outputs (into this unit's arrays) and
        made doStep(t, dt) with this `status` (FMI 3: these doStep `flags`): what do_step
        does with its result."""
        self._dirty = False
        self._direct_fresh = True
        result = self._fmi.step_outcome(status, t_ns / 1e9, dt_ns / 1e9, flags)
        if result is not None:
            self._request_stop(result, t_ns, dt_ns)

    def _step_with_events(self, t_ns: int, dt_ns: int) -> None:
        """One communication step t -> t + dt as several doSteps where needed: up to each clock
        tick inside it (then event mode at the tick), and on from where an FMU that returned
        early stands (FMI 3.0 4.2.4: lastSuccessfulTime), handling the event it signals."""
        api, end, now = self._fmi, t_ns + dt_ns, t_ns
        now_s = t_ns / 1e9  # after an early return: exactly the FMU's lastSuccessfulTime
        while now < end:
            target = min([end] + [c.next_after(self._start_ns, now) for c in self.clocks])
            if target < end and self._fixed_step:
                raise RuntimeError(
                    f"a clock ticks at {target / 1e9:g} s inside the step {t_ns / 1e9:g} s + "
                    f"{dt_ns / 1e9:g} s and FMU {self.path.name} cannot shorten its steps: "
                    "choose a period that divides the clock interval"
                )
            api.time = now_s
            result = api.do_step(now_s, target / 1e9 - now_s)
            reached, event, reached_s = target, False, target / 1e9
            if result is not None:
                if result.terminate:
                    self._request_stop(result, t_ns, dt_ns)
                    return
                if result.early:
                    reached = min(max(round(result.last_time * 1e9), now), target)
                    reached_s = result.last_time if reached < target else reached_s
                    if reached == now and not result.event:
                        raise RuntimeError(
                            f"FMU {self.path.name} returned early at {now / 1e9:g} s without "
                            "advancing and without an event to handle"
                        )
                event = result.event
            ticking = self._ticking(reached) if reached == target else []
            if self.event_mode and (ticking or event):
                self._handle_event(reached, ticking)
            now, now_s = reached, reached_s

    def _ticking(self, t_ns: int) -> list[int]:
        return [c.vr for c in self.clocks if c.ticks_at(self._start_ns, t_ns)]

    def _handle_event(self, t_ns: int, clocks: list[int], initial: bool = False) -> None:
        """Event mode at t (FMI 3.0 4.3.2): activate the clocks that tick, update the
        discrete states until the FMU needs no more, back to step mode. A terminate request
        there ends the run at t."""
        api = self._fmi
        assert isinstance(api, Fmi3Api)  # event mode is FMI 3 only
        if not initial:
            api.enter_event_mode()
        if clocks:
            api.set_clocks(clocks)
        while True:
            update = api.update_discrete_states()
            if update.terminate:
                self._stop_reason = (
                    f"FMU {self.path.name} requested to terminate at {t_ns / 1e9:g} s (event mode)"
                )
                raise StopRequested(self._stop_reason, at_ns=t_ns)
            if not update.again:
                break
        api.enter_step_mode()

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
        out = {name: np.array(view[s], dtype=dt) for name, view, s, dt in self._reads}
        if self._texts:
            if not self._direct_fresh:
                self._read_texts(self._text_direct)
            self._read_texts(self._text_after)
            out.update((k, v.copy()) for k, v in self._text_values.items())
        return out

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


def _numeric(maps: list[PortMap]) -> list[PortMap]:
    return [m for m in maps if m.fmi_type not in TEXT_TYPES]


# --- extraction folders: removed by end(), at interpreter exit, or by the next process ---
_PREFIX = "afp-fmu-"
_remove_all = tempdirs.remove_all
remove_extraction = tempdirs.remove


def extraction_folder(unit: str) -> Path:
    """A fresh folder `afp-fmu-<pid>-<unit>-*` in TMPDIR (cosim.units.tempdirs)."""
    return tempdirs.owned_folder(_PREFIX, unit)


def _quietly(fn, *args) -> None:
    try:
        fn(*args)
    except Exception:  # noqa: BLE001 - end() must not raise
        pass
