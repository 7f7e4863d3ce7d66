"""The thin FMI layer under FmuUnit: our own ctypes binding of FMI 2.0 / 3.0 co-simulation.

The FMU's shared library is loaded with ctypes (RTLD_LOCAL: two extracted copies of one FMU
are two libraries with their own globals); each function is bound on first use with its
argument and result types declared here, from the standard's headers (fmi2FunctionTypes.h,
fmi3FunctionTypes.h). EVERY call goes through `FmiApi.call`, the one checked choke point,
which raises `FmiCallError` (function name, status, the FMU's logged messages) when the
status is Discard, Error or Fatal. The FMU's log messages go to the Python logger
`cosim.fmu.<instance>` with their category and status (the run log), and the last ones are
kept for the error text. camelCase appears only where it mirrors the C names.

Ownership: an FmiApi owns one FMU instance, its library handle and the ctypes callbacks it
handed to the FMU (kept alive until free_instance).
"""

from __future__ import annotations

import ctypes
import logging
import time
from collections import deque
from ctypes import (
    CFUNCTYPE,
    POINTER,
    Structure,
    byref,
    c_bool,
    c_char_p,
    c_double,
    c_float,
    c_int,
    c_int8,
    c_int16,
    c_int32,
    c_int64,
    c_size_t,
    c_uint,
    c_uint8,
    c_uint16,
    c_uint32,
    c_uint64,
    c_void_p,
)
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.errors import CosimError

LOGGER = "cosim.fmu"  # parent of every FMU instance's logger (`cosim.fmu.<instance>`)
_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
_LEVEL = (logging.INFO, logging.WARNING, logging.WARNING, logging.ERROR, logging.CRITICAL)
DISCARD, ERROR, PENDING = 2, 3, 5
_LIBC = ctypes.CDLL(None)
_LIBC.calloc.restype = c_void_p
_LIBC.calloc.argtypes = [c_size_t, c_size_t]
_LIBC.free.argtypes = [c_void_p]

# FMI type name (modelDescription) -> (ctypes element type, name in the get/set function)
FMI2_TYPES: dict[str, tuple[Any, str]] = {
    "Real": (c_double, "Real"),
    "Integer": (c_int, "Integer"),
    "Enumeration": (c_int, "Integer"),
    "Boolean": (c_int, "Boolean"),
}
FMI3_TYPES: dict[str, tuple[Any, str]] = {
    "Float64": (c_double, "Float64"),
    "Float32": (c_float, "Float32"),
    "Int8": (c_int8, "Int8"),
    "UInt8": (c_uint8, "UInt8"),
    "Int16": (c_int16, "Int16"),
    "UInt16": (c_uint16, "UInt16"),
    "Int32": (c_int32, "Int32"),
    "UInt32": (c_uint32, "UInt32"),
    "Int64": (c_int64, "Int64"),
    "UInt64": (c_uint64, "UInt64"),
    "Enumeration": (c_int64, "Int64"),
    "Boolean": (c_bool, "Boolean"),
}


class FmiCallError(CosimError):
    """An FMI function returned Discard, Error or Fatal (or instantiate returned NULL).

    `function` is the C name (`fmi2DoStep`), `status` the integer status, `status_name` its
    FMI name (`fmi2Error`), `messages` what the FMU logged just before.
    """

    def __init__(self, function: str, status: int, messages: list[str] | None = None):
        self.function = function
        self.status = status
        prefix = function[:4]
        name = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        self.status_name = f"{prefix}{name}"
        self.messages = list(messages or [])
        text = f"{function} returned {self.status_name}"
        if self.messages:
            text += ": " + "; ".join(self.messages)
        super().__init__(text)


@dataclass(frozen=True)
class StepResult:
    """What doStep said beyond "done": the FMU asks to end the simulation (`terminate`), or
    (FMI 3) it returned early (`early`) and/or needs event handling (`event`); `last_time`
    (s) is where it stands (fmi2LastSuccessfulTime, FMI 3 lastSuccessfulTime)."""

    terminate: bool = False
    last_time: float = 0.0
    early: bool = False
    event: bool = False


@dataclass(frozen=True)
class DiscreteUpdate:
    """fmi3UpdateDiscreteStates' answer: update again, end the run, the next time event."""

    again: bool
    terminate: bool
    next_time: float | None


class LibraryLoadError(CosimError):
    """The FMU's shared library cannot be loaded (the loader's reason in the message)."""


# --- FMI 2 C types ------------------------------------------------------------------------
_F2_LOGGER = CFUNCTYPE(None, c_void_p, c_char_p, c_int, c_char_p, c_char_p)
_F2_ALLOC = CFUNCTYPE(c_void_p, c_size_t, c_size_t)
_F2_FREE = CFUNCTYPE(None, c_void_p)
_F2_STEP_FINISHED = CFUNCTYPE(None, c_void_p, c_int)


class _Fmi2Callbacks(Structure):
    _fields_ = [
        ("logger", _F2_LOGGER),
        ("allocateMemory", _F2_ALLOC),
        ("freeMemory", _F2_FREE),
        ("stepFinished", _F2_STEP_FINISHED),
        ("componentEnvironment", c_void_p),
    ]


_VR2 = POINTER(c_uint)
_VR3 = POINTER(c_uint32)
_P = c_void_p
_SIGNATURES: dict[str, tuple[Any, list[Any]]] = {
    "fmi2Instantiate": (
        c_void_p,
        [c_char_p, c_int, c_char_p, c_char_p, POINTER(_Fmi2Callbacks), c_int, c_int],
    ),
    "fmi2FreeInstance": (None, [_P]),
    "fmi2SetupExperiment": (c_int, [_P, c_int, c_double, c_double, c_int, c_double]),
    "fmi2EnterInitializationMode": (c_int, [_P]),
    "fmi2ExitInitializationMode": (c_int, [_P]),
    "fmi2Terminate": (c_int, [_P]),
    "fmi2Reset": (c_int, [_P]),
    "fmi2DoStep": (c_int, [_P, c_double, c_double, c_int]),
    "fmi2GetStatus": (c_int, [_P, c_int, POINTER(c_int)]),
    "fmi2GetStringStatus": (c_int, [_P, c_int, POINTER(c_char_p)]),
    "fmi2GetBooleanStatus": (c_int, [_P, c_int, POINTER(c_int)]),
    "fmi2GetRealStatus": (c_int, [_P, c_int, POINTER(c_double)]),
    "fmi2SetString": (c_int, [_P, _VR2, c_size_t, POINTER(c_char_p)]),
    "fmi2GetString": (c_int, [_P, _VR2, c_size_t, POINTER(c_char_p)]),
    "fmi2GetFMUstate": (c_int, [_P, POINTER(c_void_p)]),
    "fmi2SetFMUstate": (c_int, [_P, c_void_p]),
    "fmi2FreeFMUstate": (c_int, [_P, POINTER(c_void_p)]),
    "fmi2SerializedFMUstateSize": (c_int, [_P, c_void_p, POINTER(c_size_t)]),
    "fmi2SerializeFMUstate": (c_int, [_P, c_void_p, POINTER(c_uint8), c_size_t]),
    "fmi2DeSerializeFMUstate": (c_int, [_P, POINTER(c_uint8), c_size_t, POINTER(c_void_p)]),
    # --- FMI 3 ---
    "fmi3InstantiateCoSimulation": (
        c_void_p,
        [
            c_char_p,
            c_char_p,
            c_char_p,
            c_bool,
            c_bool,
            c_bool,
            c_bool,
            _VR3,
            c_size_t,
            c_void_p,
            c_void_p,
            c_void_p,
        ],
    ),  # fmt: skip
    "fmi3FreeInstance": (None, [_P]),
    "fmi3EnterInitializationMode": (c_int, [_P, c_bool, c_double, c_double, c_bool, c_double]),
    "fmi3ExitInitializationMode": (c_int, [_P]),
    "fmi3Terminate": (c_int, [_P]),
    "fmi3Reset": (c_int, [_P]),
    "fmi3DoStep": (
        c_int,
        [
            _P,
            c_double,
            c_double,
            c_bool,
            POINTER(c_bool),
            POINTER(c_bool),
            POINTER(c_bool),
            POINTER(c_double),
        ],
    ),  # fmt: skip
    "fmi3SetString": (c_int, [_P, _VR3, c_size_t, POINTER(c_char_p), c_size_t]),
    "fmi3GetString": (c_int, [_P, _VR3, c_size_t, POINTER(c_char_p), c_size_t]),
    "fmi3SetBinary": (c_int, [_P, _VR3, c_size_t, POINTER(c_size_t), POINTER(c_void_p), c_size_t]),
    "fmi3GetBinary": (c_int, [_P, _VR3, c_size_t, POINTER(c_size_t), POINTER(c_void_p), c_size_t]),
    "fmi3EnterEventMode": (c_int, [_P]),
    "fmi3EnterStepMode": (c_int, [_P]),
    "fmi3SetClock": (c_int, [_P, _VR3, c_size_t, POINTER(c_bool)]),
    "fmi3UpdateDiscreteStates": (c_int, [_P, *[POINTER(c_bool)] * 5, POINTER(c_double)]),
    "fmi3GetFMUState": (c_int, [_P, POINTER(c_void_p)]),
    "fmi3SetFMUState": (c_int, [_P, c_void_p]),
    "fmi3FreeFMUState": (c_int, [_P, POINTER(c_void_p)]),
    "fmi3SerializedFMUStateSize": (c_int, [_P, c_void_p, POINTER(c_size_t)]),
    "fmi3SerializeFMUState": (c_int, [_P, c_void_p, POINTER(c_uint8), c_size_t]),
    "fmi3DeserializeFMUState": (c_int, [_P, POINTER(c_uint8), c_size_t, POINTER(c_void_p)]),
}
for _ctype, _name in FMI2_TYPES.values():
    for _op in ("Get", "Set"):
        _SIGNATURES[f"fmi2{_op}{_name}"] = (c_int, [_P, _VR2, c_size_t, POINTER(_ctype)])
for _ctype, _name in FMI3_TYPES.values():
    for _op in ("Get", "Set"):
        _SIGNATURES[f"fmi3{_op}{_name}"] = (c_int, [_P, _VR3, c_size_t, POINTER(_ctype), c_size_t])
_F3_LOGGER = CFUNCTYPE(None, c_void_p, c_int, c_char_p, c_char_p)


def load_library(path: Path) -> ctypes.CDLL:
    """dlopen the FMU's binary privately; LibraryLoadError with the loader's reason."""
    try:
        return ctypes.CDLL(str(path), mode=getattr(ctypes, "RTLD_LOCAL", 0))
    except OSError as e:
        raise LibraryLoadError(str(e)) from None


class FmiApi:
    """Version-independent calls on one FMU instance (subclasses bind FMI 2 or FMI 3)."""

    version = 0
    prefix = ""
    types: dict[str, tuple[Any, str]] = {}

    def __init__(self, library: Path, instance_name: str) -> None:
        self.library_path = Path(library)
        self.lib: ctypes.CDLL | None = load_library(self.library_path)
        self.functions: dict[str, Any] = {}
        self.c: int | None = None
        self.log: deque[str] = deque(maxlen=50)
        self.logger = logging.getLogger(f"{LOGGER}.{instance_name}")
        self.time = 0.0  # the communication point of the call under way, for log records
        self.pending_polls = 0  # FMI 2: status polls that answered fmi2Pending, in all

    def function(self, name: str) -> Any:
        """The C function `name` with its declared signature (bound once)."""
        f = self.functions.get(name)
        if f is None:
            if self.lib is None:
                raise RuntimeError(f"{name}: the FMU's library is unloaded")
            try:
                f = getattr(self.lib, name)
            except AttributeError:
                raise FmiCallError(name, ERROR, ["the FMU's binary does not export it"]) from None
            f.restype, f.argtypes = _SIGNATURES[name]
            self.functions[name] = f
        return f

    def call(self, name: str, *args: Any) -> int:
        """The one checked choke point: call `name`, raise FmiCallError on status >= Discard."""
        status = self.function(name)(self.c, *args)
        if status > 1:
            raise self.error(name, status)
        return status

    def error(self, name: str, status: int) -> FmiCallError:
        messages = list(self.log)
        self.log.clear()
        return FmiCallError(name, status, messages)

    def _on_log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        text = (message or b"").decode("utf-8", "replace")
        cat = (category or b"").decode("utf-8", "replace")
        name = _STATUS[status] if 0 <= status < len(_STATUS) else str(status)
        level = _LEVEL[status] if 0 <= status < len(_LEVEL) else logging.ERROR
        self.logger.log(level, "[%s] %s: %s", cat, name, text, extra={"sim_time": self.time})
        self.log.append(f"[{cat}] {text}" if cat else text)

    # --- typed values ---
    def array(self, fmi_type: str, n: int) -> Any:
        """A ctypes array of n elements of the C type of `fmi_type`."""
        return (self.types[fmi_type][0] * n)()

    def get(self, fmi_type: str, vrs: Any, n_vr: int, values: Any, n_values: int) -> None:
        raise NotImplementedError

    def set(self, fmi_type: str, vrs: Any, n_vr: int, values: Any, n_values: int) -> None:
        raise NotImplementedError

    def set_strings(self, vrs: list[int], values: list[str]) -> None:
        raise NotImplementedError

    def get_strings(self, vrs: list[int], n: int) -> list[str]:
        """n String values (UTF-8, FMI 2.0 2.1.6 / FMI 3.0 2.2.6.1) of the variables vrs."""
        raise NotImplementedError

    def set_binaries(self, vrs: list[int], values: list[bytes]) -> None:
        raise NotImplementedError(f"FMI {self.version} has no Binary variables")

    def get_binaries(self, vrs: list[int], n: int) -> list[bytes]:
        raise NotImplementedError(f"FMI {self.version} has no Binary variables")

    # --- the calls FmuUnit uses (same names for FMI 2 and 3) ---
    def instantiate(self, name: str, token: str, unzip_dir: Path, logging_on: bool) -> None:
        raise NotImplementedError

    def enter_initialization(self, start_time: float) -> None:
        raise NotImplementedError

    def exit_initialization(self) -> None:
        self.call(f"{self.prefix}ExitInitializationMode")

    def do_step(self, t: float, h: float) -> StepResult | None:
        raise NotImplementedError

    def step_outcome(
        self, status: int, t: float, h: float, flags: tuple[bool, bool, bool, float] | None = None
    ) -> StepResult | None:
        """What a doStep(t, h) that returned `status` means (do_step's result); FMI 3: with
        `flags` (eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime)
        of a doStep made elsewhere (the native kernel); FmiCallError for a failure."""
        raise NotImplementedError

    def get_state(self, state: c_void_p) -> c_void_p:
        self.call(f"{self.prefix}GetFMU{self._st}", byref(state))
        return state

    def set_state(self, state: c_void_p) -> None:
        self.call(f"{self.prefix}SetFMU{self._st}", state)

    def free_state(self, state: c_void_p) -> None:
        self.call(f"{self.prefix}FreeFMU{self._st}", byref(state))

    def serialize(self, state: c_void_p) -> bytes:
        size = c_size_t()
        self.call(f"{self.prefix}SerializedFMU{self._st}Size", state, byref(size))
        buf = (c_uint8 * size.value)()
        self.call(f"{self.prefix}SerializeFMU{self._st}", state, buf, size)
        return bytes(buf)

    def deserialize(self, blob: bytes) -> c_void_p:
        state = c_void_p()
        buf = (c_uint8 * len(blob)).from_buffer_copy(blob)
        self.call(self._deserialize_name, buf, len(blob), byref(state))
        return state

    def reset(self) -> None:
        self.call(f"{self.prefix}Reset")

    def terminate(self) -> None:
        self.call(f"{self.prefix}Terminate")

    def free_instance(self) -> None:
        if self.c:
            self.function(f"{self.prefix}FreeInstance")(self.c)
        self.c = None

    def unload(self) -> None:
        """Forget the library (ctypes has no dlclose; the handle goes with the last reference)."""
        self.functions.clear()
        self.lib = None

    _st = "State"
    _deserialize_name = ""


class Fmi2Api(FmiApi):
    """FMI 2.0 co-simulation."""

    version = 2
    prefix = "fmi2"
    types = FMI2_TYPES
    _st = "state"
    _deserialize_name = "fmi2DeSerializeFMUstate"

    def __init__(self, library: Path, instance_name: str) -> None:
        super().__init__(library, instance_name)
        self._logger = _F2_LOGGER(
            lambda env, inst, status, cat, msg: self._on_log(status, cat, msg)
        )
        self._callbacks = _Fmi2Callbacks()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = _F2_ALLOC(_LIBC.calloc)
        self._callbacks.freeMemory = _F2_FREE(_LIBC.free)

    def _on_log(self, status: int, category: bytes | None, message: bytes | None) -> None:
        # the message is a printf format; without its arguments only "%%" can be rendered
        text = (message or b"").replace(b"%%", b"%")
        super()._on_log(status, category, text)

    def instantiate(self, name: str, token: str, unzip_dir: Path, logging_on: bool) -> None:
        location = (Path(unzip_dir) / "resources").as_uri().encode()
        self.c = self.function("fmi2Instantiate")(
            name.encode(), 1, token.encode(), location, byref(self._callbacks), 0, int(logging_on)
        )  # 1 = fmi2CoSimulation
        if not self.c:
            raise self.error("fmi2Instantiate", ERROR)

    def enter_initialization(self, start_time: float) -> None:
        self.call("fmi2SetupExperiment", 0, 0.0, start_time, 0, 0.0)
        self.call("fmi2EnterInitializationMode")

    def get(self, fmi_type: str, vrs: Any, n_vr: int, values: Any, n_values: int) -> None:
        self.call(f"fmi2Get{self.types[fmi_type][1]}", vrs, n_vr, values)

    def set(self, fmi_type: str, vrs: Any, n_vr: int, values: Any, n_values: int) -> None:
        self.call(f"fmi2Set{self.types[fmi_type][1]}", vrs, n_vr, values)

    def set_strings(self, vrs: list[int], values: list[str]) -> None:
        n = len(vrs)
        self.call(
            "fmi2SetString", (c_uint * n)(*vrs), n, (c_char_p * n)(*(s.encode() for s in values))
        )

    def get_strings(self, vrs: list[int], n: int) -> list[str]:
        out = (c_char_p * n)()
        self.call("fmi2GetString", (c_uint * n)(*vrs), n, out)
        return [(x or b"").decode("utf-8", "replace") for x in out]

    def do_step(self, t: float, h: float) -> StepResult | None:
        """None when the step completed; a StepResult when the FMU asks to end (FMI 2.0
        4.2.3: fmi2Discard, then fmi2GetBooleanStatus(fmi2Terminated) true; where it stopped
        from fmi2GetRealStatus(fmi2LastSuccessfulTime)). fmi2Pending (an FMU that runs
        asynchronously, canRunAsynchronuously; we pass no stepFinished callback) is waited
        for by polling fmi2GetStatus(fmi2DoStepStatus), as 4.2.3 prescribes for that case.
        A Discard that is not a stop request is an error: this importer does not retry a
        step with a smaller size (FMI 2.0 2.1.3 allows treating it as fmi2Error)."""
        return self.step_outcome(self.function("fmi2DoStep")(self.c, t, h, 1), t, h)

    def step_outcome(
        self, status: int, t: float, h: float, flags: tuple[bool, bool, bool, float] | None = None
    ) -> StepResult | None:
        if status <= 1:
            return None
        if status == PENDING:
            status = self._wait_for_step()
            if status <= 1:
                return None
        if status == DISCARD:
            flag, last = c_int(), c_double()
            if self.function("fmi2GetBooleanStatus")(self.c, 3, byref(flag)) <= 1 and flag.value:
                self.call("fmi2GetRealStatus", 2, byref(last))  # fmi2LastSuccessfulTime
                return StepResult(True, last.value)
            known = self.function("fmi2GetRealStatus")(self.c, 2, byref(last)) <= 1
            self.log.append(
                f"the FMU discarded the step {t:g} s + {h:g} s without asking to end "
                "(fmi2Terminated false"
                + (f", last successful time {last.value:g} s" if known else "")
                + "); this importer does not retry with a smaller step"
            )
        raise self.error("fmi2DoStep", status)

    def _wait_for_step(self) -> int:
        """The final status of an asynchronous doStep (fmi2GetStatus(fmi2DoStepStatus))."""
        value, pause = c_int(PENDING), 0.0
        get_status = self.function("fmi2GetStatus")
        while True:
            status = get_status(self.c, 0, byref(value))  # 0 = fmi2DoStepStatus
            if status > 1:
                raise self.error("fmi2GetStatus", status)
            if value.value != PENDING:
                return value.value
            self.pending_polls += 1
            time.sleep(pause)
            pause = min(1e-3, pause * 2 or 1e-6)


class Fmi3Api(FmiApi):
    """FMI 3.0 co-simulation; event mode and early return when the unit asks for them."""

    version = 3
    prefix = "fmi3"
    types = FMI3_TYPES
    _deserialize_name = "fmi3DeserializeFMUState"

    def __init__(self, library: Path, instance_name: str) -> None:
        super().__init__(library, instance_name)
        self._logger = _F3_LOGGER(lambda env, status, cat, msg: self._on_log(status, cat, msg))
        self._event, self._terminate, self._early = c_bool(), c_bool(), c_bool()
        self._last = c_double()
        self._refs = (
            byref(self._event), byref(self._terminate), byref(self._early), byref(self._last)
        )  # fmt: skip
        self.event_mode = False  # eventModeUsed at instantiation
        self.early_return = False  # earlyReturnAllowed at instantiation
        self._flags = [c_bool() for _ in range(5)]
        self._next = c_double()

    def instantiate(self, name: str, token: str, unzip_dir: Path, logging_on: bool) -> None:
        resources = (str(Path(unzip_dir) / "resources") + "/").encode()
        self.c = self.function("fmi3InstantiateCoSimulation")(
            name.encode(), token.encode(), resources, False, bool(logging_on),
            self.event_mode, self.early_return, None, 0, None,
            ctypes.cast(self._logger, c_void_p), None,
        )  # fmt: skip
        if not self.c:
            raise self.error("fmi3InstantiateCoSimulation", ERROR)

    def enter_initialization(self, start_time: float) -> None:
        self.call("fmi3EnterInitializationMode", False, 0.0, start_time, False, 0.0)

    def get(self, fmi_type: str, vrs: Any, n_vr: int, values: Any, n_values: int) -> None:
        self.call(f"fmi3Get{self.types[fmi_type][1]}", vrs, n_vr, values, n_values)

    def set(self, fmi_type: str, vrs: Any, n_vr: int, values: Any, n_values: int) -> None:
        self.call(f"fmi3Set{self.types[fmi_type][1]}", vrs, n_vr, values, n_values)

    def set_strings(self, vrs: list[int], values: list[str]) -> None:
        n = len(values)
        texts = (c_char_p * n)(*(s.encode() for s in values))
        self.call("fmi3SetString", (c_uint32 * len(vrs))(*vrs), len(vrs), texts, n)

    def get_strings(self, vrs: list[int], n: int) -> list[str]:
        out = (c_char_p * n)()
        self.call("fmi3GetString", (c_uint32 * len(vrs))(*vrs), len(vrs), out, n)
        return [(x or b"").decode("utf-8", "replace") for x in out]

    def set_binaries(self, vrs: list[int], values: list[bytes]) -> None:
        n = len(values)
        buffers = [ctypes.create_string_buffer(bytes(v), max(1, len(v))) for v in values]
        sizes = (c_size_t * n)(*(len(v) for v in values))
        data = (c_void_p * n)(*(ctypes.cast(b, c_void_p).value for b in buffers))
        self.call("fmi3SetBinary", (c_uint32 * len(vrs))(*vrs), len(vrs), sizes, data, n)

    def get_binaries(self, vrs: list[int], n: int) -> list[bytes]:
        sizes, data = (c_size_t * n)(), (c_void_p * n)()
        self.call("fmi3GetBinary", (c_uint32 * len(vrs))(*vrs), len(vrs), sizes, data, n)
        return [ctypes.string_at(p, k) if k else b"" for p, k in zip(data, sizes, strict=True)]

    def do_step(self, t: float, h: float) -> StepResult | None:
        """None when the step completed; else a StepResult (FMI 3.0 4.2.4): terminateSimulation
        (the importer ends the run at lastSuccessfulTime), earlyReturn (only if allowed: the FMU
        stands at lastSuccessfulTime < t + h), eventHandlingNeeded (event mode). fmi3Discard
        with terminateSimulation is a stop request; without it an error (no smaller retry)."""
        ev, term, early, last = self._refs
        status = self.function("fmi3DoStep")(self.c, t, h, False, ev, term, early, last)
        return self.step_outcome(status, t, h)

    def step_outcome(
        self, status: int, t: float, h: float, flags: tuple[bool, bool, bool, float] | None = None
    ) -> StepResult | None:
        if flags is not None:
            self._event.value, self._terminate.value, self._early.value = flags[:3]
            self._last.value = flags[3]
        if status > 1:
            if status == DISCARD and self._terminate.value:
                return StepResult(True, self._last.value)
            if status == DISCARD:
                self.log.append(
                    f"the FMU discarded the step {t:g} s + {h:g} s without asking to end "
                    f"(terminateSimulation false); this importer does not retry with a smaller "
                    "step"
                )
            raise self.error("fmi3DoStep", status)
        if self._terminate.value or self._early.value or (self.event_mode and self._event.value):
            if self._early.value and not self.early_return:
                self.log.append(
                    f"the FMU returned early (at {self._last.value:g} s) although early return "
                    "was not allowed (earlyReturnAllowed = false)"
                )
                raise self.error("fmi3DoStep", ERROR)
            return StepResult(
                self._terminate.value, self._last.value, self._early.value, self._event.value
            )
        return None

    # --- event mode (FMI 3.0 4.3: co-simulation with event mode) ---
    def enter_event_mode(self) -> None:
        self.call("fmi3EnterEventMode")

    def enter_step_mode(self) -> None:
        self.call("fmi3EnterStepMode")

    def set_clocks(self, vrs: list[int]) -> None:
        """Activate these clocks (fmi3SetClock in event mode)."""
        n = len(vrs)
        self.call("fmi3SetClock", (c_uint32 * n)(*vrs), n, (c_bool * n)(*([True] * n)))

    def update_discrete_states(self) -> DiscreteUpdate:
        again, term, nominals, values, defined = self._flags
        self.call(
            "fmi3UpdateDiscreteStates",
            byref(again), byref(term), byref(nominals), byref(values), byref(defined),
            byref(self._next),
        )  # fmt: skip
        return DiscreteUpdate(again.value, term.value, self._next.value if defined.value else None)
