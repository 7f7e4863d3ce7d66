"""The native stepping kernel: one C call steps a run of FMU units at an instant.

Through the Python binding an FMU step costs ~8 us of which the FMU's own doStep is often
below 1 us: the rest is ctypes and dict work per call (set inputs, doStep, get outputs,
copies between units). `fmu_kernel.c` makes the same FMI calls, in the same order, on the
same arrays as FmuUnit (cosim/units/fmu.py), and copies the connections between the units of
the run itself; the scheduler (cosim.algorithms.native_runs) decides which runs of units it steps
and which buffer each connection reads, and keeps its bookkeeping in Python.

Eligible: an FmuUnit (or a unit delegating to one, `fmu_of`) whose every input and output
is a Float64 (FMI 2 Real) port. The results are the same bits as the Python path: the same
doubles go through the same calls. Without a C compiler `load()` gives None and the
scheduler uses the Python path only.
"""

from __future__ import annotations

import ctypes
from ctypes import POINTER, Structure, c_bool, c_double, c_long, c_uint, c_void_p
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from cosim import native
from cosim.unit import Unit
from cosim.units.fmi_calls import FmiCallError
from cosim.units.fmu import FmuUnit

SOURCE = Path(__file__).with_name("fmu_kernel.c")
# phases of a call that did not return OK or Warning (fmu_kernel.c)
SET, GET_DIRECT, STEP, GET_AFTER = 1, 2, 3, 4
_FLOAT = ("Real", "Float64")


class Copy(Structure):
    """`len` values from a unit's output buffer (current or previous) into an input array."""

    _fields_ = [
        ("src", c_long), ("which", c_long), ("src_off", c_long), ("dst_off", c_long),
        ("len", c_long),
    ]  # fmt: skip


class _UnitC(Structure):
    _fields_ = [
        ("c", c_void_p), ("version", c_long),
        ("set", c_void_p), ("get", c_void_p), ("step", c_void_p),
        ("in_vr", POINTER(c_uint)), ("n_in", c_long), ("nv_in", c_long), ("in_val", c_void_p),
        ("do_set", c_long),
        ("d_vr", POINTER(c_uint)), ("n_d", c_long), ("nv_d", c_long), ("d_val", c_void_p),
        ("a_vr", POINTER(c_uint)), ("n_a", c_long), ("nv_a", c_long),
        ("buf0", c_void_p), ("buf1", c_void_p), ("cur", c_long),
        ("copies", POINTER(Copy)), ("n_copies", c_long),
        ("event", c_bool), ("terminate", c_bool), ("early", c_bool), ("last", c_double),
    ]  # fmt: skip


class RunArgs(Structure):
    """The arguments of step_run: the units, their number, t, h; the failed call's phase
    and status come back in it."""

    _fields_ = [
        ("units", c_void_p), ("n", c_long), ("t", c_double), ("h", c_double),
        ("phase", c_long), ("status", c_long),
    ]  # fmt: skip


_LIB: list[Any] = []  # [ctypes.CDLL | None] once tried


def load() -> Any:
    """The compiled kernel (cosim.native), or None without a C compiler."""
    if not _LIB:
        lib = native.load(SOURCE)
        if lib is not None:
            lib.step_units.argtypes = [c_void_p, c_long, c_double, c_double, c_void_p, c_void_p]
            lib.step_units.restype = c_long
            lib.step_run.argtypes = [c_void_p]
            lib.step_run.restype = c_long
        _LIB.append(lib)
    return _LIB[0]


def fmu_of(unit: Unit) -> FmuUnit | None:
    """The FmuUnit that `unit` is, or delegates every call to (a class with an `fmu`
    property, as the registry controllers), else None. Looked up on the class: a wrapper
    that adds a duty (cosim.units.forward: serving outputs, event actions) forwards
    attribute reads to the unit it wraps, and must itself be stepped from Python."""
    if isinstance(unit, FmuUnit):
        return unit
    if not isinstance(getattr(type(unit), "fmu", None), property):
        return None
    inner = unit.fmu  # type: ignore[attr-defined]
    return inner if isinstance(inner, FmuUnit) else None


def ineligible(unit: Unit) -> str | None:
    """Why the kernel cannot step `unit` (None: it can)."""
    fmu = fmu_of(unit)
    if fmu is None:
        return "not an FMU"
    unit = fmu
    api, *blocks = unit.kernel_blocks()
    if api is None:
        return "not set up, or its step is not one doStep of numbers (events, early return, text)"
    for block in blocks:
        if len(block.groups) > 1 or any(not g[0].endswith(_FLOAT) for g in block.groups):
            return "has ports other than Float64"
        if any(np.dtype(dt) != np.float64 for _, _, dt in block.where.values()):
            return "has ports other than Float64"
    return None


class KernelUnit:
    """One FMU unit's arrays for the kernel: its two output buffers (views per port) and
    the offsets of its input ports in the input array it sets."""

    def __init__(self, unit: FmuUnit):
        self.unit = unit
        api, inputs, direct, after = unit.kernel_blocks()
        assert api is not None, "set up before planning"
        self.api = api
        self.inputs: dict[str, tuple[np.ndarray, slice]] = {
            name: (view, s) for name, (view, s, _) in inputs.where.items()
        }
        nv_d = sum(s.stop - s.start for _, s, _ in direct.where.values())
        nv_a = sum(s.stop - s.start for _, s, _ in after.where.values())
        self.offsets: dict[str, slice] = {n: s for n, (_, s, _) in direct.where.items()}
        for n, (_, s, _) in after.where.items():
            self.offsets[n] = slice(nv_d + s.start, nv_d + s.stop)
        self.buffers = (np.zeros(nv_d + nv_a), np.zeros(nv_d + nv_a))
        self.views = tuple({n: b[s] for n, s in self.offsets.items()} for b in self.buffers)
        self.struct = st = _UnitC()
        st.c, st.version = api.c, api.version
        st.step = _address(api.function(f"{api.prefix}DoStep"))
        self._keep: list[Any] = []
        if inputs.groups:
            get_name, set_name, args = inputs.groups[0]
            st.set = _address(api.function(set_name))
            st.in_vr, st.n_in, st.in_val = args[0], args[1], ctypes.addressof(args[2])
            st.nv_in = len(args[2])
        for block, prefix in ((direct, "d"), (after, "a")):
            if block.groups:
                get_name, _, args = block.groups[0]
                st.get = _address(api.function(get_name))
                setattr(st, f"{prefix}_vr", args[0])
                setattr(st, f"n_{prefix}", args[1])
                setattr(st, f"nv_{prefix}", len(args[2]))
                if prefix == "d":
                    st.d_val = ctypes.addressof(args[2])
        st.buf0, st.buf1 = (b.ctypes.data for b in self.buffers)

    def set_copies(self, copies: list[Copy], do_set: bool) -> None:
        array = (Copy * len(copies))(*copies)
        self._keep = [array]
        self.struct.copies, self.struct.n_copies = array, len(copies)
        self.struct.do_set = int(do_set)

    def error(self, phase: int, status: int) -> FmiCallError:
        """The FmiCallError the Python path raises for that call (with the FMU's log)."""
        api = self.api
        if phase == STEP:
            return api.error(f"{api.prefix}DoStep", status)
        _, inputs, direct, after = self.unit.kernel_blocks()
        if phase == SET:
            return api.error(inputs.groups[0][1], status)
        return api.error((direct if phase == GET_DIRECT else after).groups[0][0], status)


class Kernel:
    """Steps a run of KernelUnits at an instant: set `args.t`, call `step()` (one C call);
    it returns -1 when every unit stepped, else the index of the unit whose call did not
    return OK or Warning (the units before it stepped; `args.phase`, `args.status`)."""

    def __init__(self, lib: Any, units: list[KernelUnit], h: float):
        self.units = units
        self.array = (_UnitC * len(units))(*(u.struct for u in units))
        # the structs were copied into the array: the units address their own element
        for k, u in enumerate(units):
            u.struct = self.array[k]
        self.args = RunArgs(ctypes.addressof(self.array), len(units), 0.0, h, 0, 0)
        self.step = partial(lib.step_run, ctypes.addressof(self.args))

    def reset(self) -> None:
        """Buffer 0 current, buffer 1 previous (after the scheduler wrote both)."""
        for k in range(len(self.units)):
            self.array[k].cur = 0

    def step_flags(self, k: int) -> tuple[bool, bool, bool, float]:
        """FMI 3: eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime
        of unit k's last doStep."""
        s = self.array[k]
        return bool(s.event), bool(s.terminate), bool(s.early), float(s.last)


def _address(function: Any) -> int:
    return int(ctypes.cast(function, c_void_p).value or 0)
