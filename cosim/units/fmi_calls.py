"""The thin FMI layer under FmuUnit: raw FMI 2.0 / 3.0 co-simulation calls through one choke point.

fmpy loads the shared library and declares the C signatures; this module calls those ctypes
functions directly (no per-call Python wrappers) and routes EVERY call through `FmiApi.call`,
which raises `FmiCallError` (function name, status, the FMU's logged messages) when the status
is Discard, Error or Fatal. camelCase appears only where it mirrors the C names.

Ownership: an FmiApi owns one FMU instance and the ctypes callbacks it handed to the FMU.
"""

from __future__ import annotations

import ctypes
from collections import deque
from ctypes import byref, c_char, c_double, c_size_t, c_uint, c_void_p
from pathlib import Path
from typing import Any

from fmpy import calloc, free
from fmpy import fmi2 as f2
from fmpy import fmi3 as f3

from cosim.errors import CosimError

_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")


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


class FmiApi:
    """Version-independent calls on one FMU instance (subclasses bind FMI 2 or FMI 3)."""

    version = 0
    prefix = ""

    def __init__(self, slave: Any) -> None:
        self.slave = slave
        self.functions = slave._functions  # ctypes functions with argtypes set by fmpy
        self.c: c_void_p | int | None = None
        self.log: deque[str] = deque(maxlen=50)

    def call(self, name: str, *args) -> int:
        """The one checked choke point: call `name`, raise FmiCallError on status >= Discard."""
        status = self.functions[name](*args)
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
        self.log.append(f"[{cat}] {text}" if cat else text)

    # --- the calls FmuUnit uses (same names for FMI 2 and 3) ---
    def instantiate(self, name: str, token: str, unzip_dir: Path, logging_on: bool) -> None:
        raise NotImplementedError

    def enter_initialization(self, start_time: float) -> None:
        raise NotImplementedError

    def exit_initialization(self) -> None:
        raise NotImplementedError

    def do_step(self, t: float, h: float) -> None:
        raise NotImplementedError

    def set_real(self, vrs, n: int, values) -> None:
        raise NotImplementedError

    def get_real(self, vrs, n: int, values) -> None:
        raise NotImplementedError

    def get_state(self, state: c_void_p) -> c_void_p:
        self.call(f"{self.prefix}GetFMU{self._st}", self.c, byref(state))
        return state

    def set_state(self, state: c_void_p) -> None:
        self.call(f"{self.prefix}SetFMU{self._st}", self.c, state)

    def free_state(self, state: c_void_p) -> None:
        self.call(f"{self.prefix}FreeFMU{self._st}", self.c, byref(state))

    def serialize(self, state: c_void_p) -> bytes:
        size = c_size_t()
        self.call(f"{self.prefix}SerializedFMU{self._st}Size", self.c, state, byref(size))
        buf = self._byte_buffer(size.value)
        self.call(f"{self.prefix}SerializeFMU{self._st}", self.c, state, buf, size)
        return ctypes.string_at(buf, size.value)

    def deserialize(self, blob: bytes) -> c_void_p:
        state = c_void_p()
        buf = self._byte_buffer(len(blob))
        ctypes.memmove(buf, blob, len(blob))
        self.call(self._deserialize_name, self.c, buf, len(blob), byref(state))
        return state

    def reset(self) -> None:
        self.call(f"{self.prefix}Reset", self.c)

    def terminate(self) -> None:
        self.call(f"{self.prefix}Terminate", self.c)

    def free_instance(self) -> None:
        if self.c:
            self.functions[f"{self.prefix}FreeInstance"](self.c)
        self.c = None

    _st = "State"
    _deserialize_name = ""

    def _byte_buffer(self, n: int):
        raise NotImplementedError


class Fmi2Api(FmiApi):
    """FMI 2.0 co-simulation."""

    version = 2
    prefix = "fmi2"
    _st = "state"
    _deserialize_name = "fmi2DeSerializeFMUstate"

    def __init__(self, slave: Any) -> None:
        super().__init__(slave)
        self._logger = f2.fmi2CallbackLoggerTYPE(
            lambda env, inst, status, cat, msg: self._on_log(status, cat, msg)
        )
        self._callbacks = f2.fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = f2.fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = f2.fmi2CallbackFreeMemoryTYPE(free)

    def instantiate(self, name: str, token: str, unzip_dir: Path, logging_on: bool) -> None:
        location = (Path(unzip_dir) / "resources").as_uri().encode()
        self.c = self.functions["fmi2Instantiate"](
            name.encode(), f2.fmi2CoSimulation, token.encode(), location,
            byref(self._callbacks), 0, int(logging_on),
        )  # fmt: skip
        if not self.c:
            raise self.error("fmi2Instantiate", f2.fmi2Error)

    def enter_initialization(self, start_time: float) -> None:
        self.call("fmi2SetupExperiment", self.c, 0, 0.0, start_time, 0, 0.0)
        self.call("fmi2EnterInitializationMode", self.c)

    def exit_initialization(self) -> None:
        self.call("fmi2ExitInitializationMode", self.c)

    def set_real(self, vrs, n: int, values) -> None:
        self.call("fmi2SetReal", self.c, vrs, n, values)

    def get_real(self, vrs, n: int, values) -> None:
        self.call("fmi2GetReal", self.c, vrs, n, values)

    def do_step(self, t: float, h: float) -> None:
        self.call("fmi2DoStep", self.c, t, h, 0)

    def _byte_buffer(self, n: int):
        return (c_char * n)()


class Fmi3Api(FmiApi):
    """FMI 3.0 co-simulation (no event mode, no early return)."""

    version = 3
    prefix = "fmi3"
    _deserialize_name = "fmi3DeserializeFMUState"

    def __init__(self, slave: Any) -> None:
        super().__init__(slave)
        self._logger = f3.fmi3LogMessageCallback(
            lambda env, status, cat, msg: self._on_log(status, cat, msg)
        )
        self._no_update = f3.fmi3IntermediateUpdateCallback()
        self._event = f3.fmi3Boolean()
        self._terminate = f3.fmi3Boolean()
        self._early = f3.fmi3Boolean()
        self._last = c_double()
        self._refs = (
            byref(self._event), byref(self._terminate), byref(self._early), byref(self._last)
        )  # fmt: skip

    def instantiate(self, name: str, token: str, unzip_dir: Path, logging_on: bool) -> None:
        resources = (str(Path(unzip_dir) / "resources") + "/").encode()
        self.c = self.functions["fmi3InstantiateCoSimulation"](
            name.encode(), token.encode(), resources, False, bool(logging_on), False, False,
            (c_uint * 0)(), 0, None, self._logger, self._no_update,
        )  # fmt: skip
        if not self.c:
            raise self.error("fmi3InstantiateCoSimulation", f3.fmi3Error)

    def enter_initialization(self, start_time: float) -> None:
        self.call("fmi3EnterInitializationMode", self.c, False, 0.0, start_time, False, 0.0)

    def exit_initialization(self) -> None:
        self.call("fmi3ExitInitializationMode", self.c)

    def set_real(self, vrs, n: int, values) -> None:
        self.call("fmi3SetFloat64", self.c, vrs, n, values, n)

    def get_real(self, vrs, n: int, values) -> None:
        self.call("fmi3GetFloat64", self.c, vrs, n, values, n)

    def do_step(self, t: float, h: float) -> None:
        ev, term, early, last = self._refs
        self.call("fmi3DoStep", self.c, t, h, False, ev, term, early, last)
        if self._terminate.value:
            raise FmiCallError("fmi3DoStep", 0, ["the FMU requested to terminate"])

    def _byte_buffer(self, n: int):
        return (f3.fmi3Byte * n)()
