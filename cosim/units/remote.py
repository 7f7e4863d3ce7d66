"""Units that stand for the link in a partition: a proxy for a unit that runs elsewhere, and a
wrapper that serves a local unit's crossing outputs to the peers.

Both keep the Unit contract (cosim.unit) and the real unit's period and output timing, so the
master of a partition steps them exactly where it would step the real unit and never knows a
link exists (libcosim: "a remote unit is just another unit implementation").

ProxyUnit
    Lifecycle as any unit; owns nothing but a reference to the partition's Exchange. Its m-th
    `get_outputs()` returns a LazyOutputs for call m: the values are fetched from the owner the
    first time the master reads one of them, and the master waits there (the same Gauss-Seidel
    position as in one process, so the numbers are the same bit for bit). Outputs the master
    never reads never cross. The proxy of a unit that may ask the run to stop (`may_stop`)
    fetches its stop channel (STOP_PORT: raised, the instant asked) after each step and raises
    the stop where the real unit raised it (cosim.unit, early stop), so every partition ends
    at that instant. A proxy with no ports (a remote unit nothing
    here reads) only keeps the instants of the whole system, so that every partition records
    at the same instants.

ServedUnit
    Wraps a local unit; forwards every call; after each `get_outputs()` hands the crossing
    ports to the Exchange (which answers pending and future requests), and fails the step if a
    peer was lost. A stop the unit asks for (StopRequested from do_step) is passed on as it
    is and goes out on the stop channel with the outputs of that step. Attribute reads fall
    through to the wrapped unit (cosim.units.forward).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Protocol

import numpy as np

from cosim.unit import StopRequested, Unit, UnitDescription
from cosim.units.events import stop_reason
from cosim.units.forward import Forwarding

# the stop channel of a unit that may stop: [1 if it asked to stop at this step, the instant
# asked in ns] (float64 carries ns exactly up to 2^53 ns, 104 days)
STOP_PORT = ("@stop", 2)


class Exchange(Protocol):
    """What these units need of a partition's exchange (cosim.links.exchange.Exchange)."""

    def fetch(self, unit: str, m: int) -> np.ndarray: ...

    def note_time(self, t_ns: int) -> None: ...

    def produced(self, unit: str, m: int, t_ns: int, outputs: dict[str, np.ndarray]) -> None: ...


class LazyOutputs(dict):
    """The outputs of call m of a proxy: a dict filled from the link on first read.

    Every way of reading a dict (item, get, in, iteration, len, copy) fetches first, so a
    caller can never see it empty."""

    def __init__(self, proxy: ProxyUnit, m: int):
        super().__init__()
        self._proxy = proxy
        self._m = m
        self._filled = not proxy.ports

    def _fill(self) -> None:
        if not self._filled:
            values = self._proxy.exchange.fetch(self._proxy.name, self._m)
            k = 0
            for port, size in self._proxy.ports:
                if port != STOP_PORT[0]:
                    super().__setitem__(port, values[k : k + size].copy())
                k += size
            self._filled = True

    def __missing__(self, port: str) -> np.ndarray:
        self._fill()
        if not dict.__contains__(self, port):
            raise KeyError(port)
        return dict.__getitem__(self, port)

    def __getitem__(self, port: str) -> np.ndarray:
        if not self._filled:
            self._fill()
        return dict.__getitem__(self, port)

    def get(self, port, default=None):  # type: ignore[override]
        self._fill()
        return dict.get(self, port, default)

    def __contains__(self, port: object) -> bool:
        self._fill()
        return dict.__contains__(self, port)

    def __iter__(self):
        self._fill()
        return dict.__iter__(self)

    def __len__(self) -> int:
        self._fill()
        return dict.__len__(self)

    def keys(self):  # type: ignore[override]
        self._fill()
        return dict.keys(self)

    def values(self):  # type: ignore[override]
        self._fill()
        return dict.values(self)

    def items(self):  # type: ignore[override]
        self._fill()
        return dict.items(self)

    def copy(self) -> dict:  # type: ignore[override]
        self._fill()
        return dict(dict.items(self))


class ProxyUnit(Unit):
    """Stands for unit `name` of partition `owner`; `ports` [(port, size)] are those read here."""

    def __init__(
        self,
        name: str,
        real: UnitDescription,
        owner: str,
        ports: list[tuple[str, int]],
        exchange: Exchange,
    ):
        super().__init__(name)
        self.owner = owner
        self.ports = ports
        self.exchange = exchange
        wanted = {p for p, _ in ports}
        self._description = UnitDescription(
            outputs=tuple(p for p in real.outputs if p.name in wanted),
            feedthrough=real.feedthrough,
            state_outputs=tuple(p for p in real.state_outputs if p in wanted),
            kind="remote",
            info={"partition": owner, "kind": real.kind},
        )
        self._calls = 0
        names = [p for p, _ in ports]
        self._stop_at = (  # offset of the stop channel in the fetched values
            sum(n for _, n in ports[: names.index(STOP_PORT[0])]) if STOP_PORT[0] in names else None
        )
        if real.kind == "event":
            self._reason = stop_reason(name, real.info.get("when"), real.info.get("at_ns"))
        else:
            self._reason = f"{name} (partition {owner}) asked to stop"
        self._raised = False

    def describe(self) -> UnitDescription:
        return self._description

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        self._calls = 0
        self._raised = False

    def set_inputs(self, values: Mapping[str, np.ndarray]) -> None:
        pass  # the real unit gets its inputs in its own partition

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self.exchange.note_time(t_ns)
        if self._stop_at is not None:  # the stop channel of this step: raised, at
            raised, at = self.exchange.fetch(self.name, self._calls)[self._stop_at :][:2]
            if raised > 0.5 and not self._raised:  # the unit is not stepped after its stop
                self._raised = True
                raise StopRequested(self._reason, at_ns=int(at))

    def get_outputs(self) -> dict[str, np.ndarray]:
        out = LazyOutputs(self, self._calls)
        self._calls += 1
        return out


class ServedUnit(Forwarding):
    """A local unit whose outputs `ports` are read by other partitions."""

    def __init__(self, inner: Unit, ports: list[tuple[str, int]], exchange: Exchange):
        super().__init__(inner)
        self.ports = ports
        self.exchange = exchange
        self._calls = 0
        self._t = 0
        self._channel = any(p == STOP_PORT[0] for p, _ in ports)
        self._stop = _NO_STOP

    def setup(self, parameters: Mapping[str, np.ndarray], start_ns: int) -> None:
        self._calls, self._t, self._stop = 0, start_ns, _NO_STOP
        self.inner.setup(parameters, start_ns)

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self._t = t_ns
        try:
            self.inner.do_step(t_ns, dt_ns)
        except StopRequested as request:
            end = t_ns + dt_ns if request.at_ns is None else request.at_ns
            self._stop = np.array([1.0, float(end)])
            raise

    def get_outputs(self) -> dict[str, np.ndarray]:
        out = self.inner.get_outputs()
        served = {**out, STOP_PORT[0]: self._stop} if self._channel else out
        self.exchange.produced(self.name, self._calls, self._t, served)
        self._calls += 1
        return out

    def save_state(self) -> Any:
        return self.inner.save_state(), self._calls, self._t, self._stop

    def restore_state(self, state: Any) -> None:
        inner, self._calls, self._t, self._stop = state
        self.inner.restore_state(inner)


_NO_STOP = np.zeros(2)
