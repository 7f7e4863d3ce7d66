"""The time-based clocks of an FMI 3 co-simulation FMU run in event mode: which are supported,
and when they tick.

Supported (FMI 3.0 2.2.9 clocks, 4.3 co-simulation with event mode): input clocks that are
periodic with intervalVariability `constant` or `fixed` and an `intervalDecimal` (a `fixed`
clock keeps the interval its modelDescription gives), shifted by `shiftDecimal` (default 0).
They tick at t_start + shift + k interval, k = 0, 1, ... (the shift is the delay to the first
tick, relative to the start), in integer nanoseconds like every instant of the master. At a
tick the importer activates the clock (fmi3SetClock in event mode) and updates the discrete
states (cosim.units.fmu). Everything else is refused before running, naming the clock and
what is unsupported: triggered (aperiodic) and output clocks, tunable, changing and countdown
intervals, and intervals given only as fractions or only by the FMU at run time.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cosim.units import fmu_archive
from cosim.units.fmu_archive import FmuFileError

SUPPORTED = ("constant", "fixed")


@dataclass(frozen=True)
class Clock:
    name: str
    vr: int
    interval_ns: int
    shift_ns: int

    def ticks_at(self, start_ns: int, t_ns: int) -> bool:
        k, rest = divmod(t_ns - start_ns - self.shift_ns, self.interval_ns)
        return k >= 0 and rest == 0

    def next_after(self, start_ns: int, t_ns: int) -> int:
        """The first tick strictly after t_ns."""
        first = start_ns + self.shift_ns
        if t_ns < first:
            return first
        return first + ((t_ns - first) // self.interval_ns + 1) * self.interval_ns


def clocks_of(path: Path, md: Any) -> list[Clock]:
    """The FMU's clocks (empty without any); FmuFileError for one that is not supported."""
    variables = [v for v in md.modelVariables if v.type == "Clock"]
    if not variables:
        return []
    attributes = _clock_attributes(path)
    out = []
    for v in variables:
        a = attributes.get(v.valueReference, {})
        kind = a.get("intervalVariability", "")
        what = f"clock {v.name!r} ({v.causality}, intervalVariability={kind or 'missing'})"
        why = ""
        if v.causality != "input":
            why = f"{v.causality} clocks (the FMU decides when they tick) are not supported"
        elif kind not in SUPPORTED:
            why = (
                f"{kind or 'triggered'} clocks are not supported"
                if kind != "countdown"
                else "countdown clocks (the FMU announces each next tick) are not supported"
            )
        elif "intervalDecimal" not in a:
            why = "an interval that is not given as intervalDecimal is not supported"
        if why:
            raise FmuFileError(
                path,
                f"{what}: {why}; clocked co-simulation supports input clocks with "
                "intervalVariability constant or fixed and an intervalDecimal",
            )
        interval = _ns(path, what, a["intervalDecimal"])
        shift = _ns(path, what, a.get("shiftDecimal", "0"))
        if interval <= 0 or shift < 0:
            raise FmuFileError(path, f"{what}: interval must be > 0 and shift >= 0")
        out.append(Clock(v.name, v.valueReference, interval, shift))
    return out


def _ns(path: Path, what: str, text: str) -> int:
    try:
        return round(float(text) * 1e9)
    except ValueError:
        raise FmuFileError(path, f"{what}: {text!r} is not a number of seconds") from None


def _clock_attributes(path: Path) -> dict[int, dict[str, str]]:
    """The attributes of every <Clock> element (fmpy does not keep the interval ones)."""
    with fmu_archive.open_archive(path) as zf:
        xml = fmu_archive.read_member(path, zf, "modelDescription.xml", fmu_archive.MAX_XML_BYTES)
    root = ET.fromstring(xml)  # noqa: S314 - read_model_description refused DOCTYPE/entities
    out = {}
    for element in root.iter("Clock"):
        if "valueReference" in element.attrib:
            out[int(element.attrib["valueReference"])] = dict(element.attrib)
    return out
