"""Test double of a remote partition: half a system stepped in a worker thread behind queues.

The master sees one proxy Unit (no feedthrough, one step per link period); behind the two
queues the partition runs its own algorithm, exactly as a partition on another computer would
behind a link. Nothing in the scheduler knows. Messages carry plain data only (numbers, dicts),
as a wire would.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Mapping
from typing import Any

import numpy as np

from cosim.algorithms.gauss_seidel import GaussSeidel
from cosim.system import Connection, SystemStructure
from cosim.unit import Port, Unit, UnitDescription


class Inlet(Unit):
    """Inside the partition: holds the values that arrived from outside (feedthrough)."""

    def __init__(self, name: str, ports: Mapping[str, int]):
        super().__init__(name)
        self.ports = dict(ports)
        self.values = {k: np.zeros(n) for k, n in self.ports.items()}

    def describe(self) -> UnitDescription:
        return UnitDescription(outputs=tuple(Port(k, n) for k, n in self.ports.items()))

    def setup(self, parameters, start_ns: int) -> None:
        pass

    def set_inputs(self, values) -> None:
        pass

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        pass

    def get_outputs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self.values.items()}


def _serve(system: SystemStructure, inlet: Inlet, exports, requests, replies) -> None:
    algo = GaussSeidel()
    for name, entry in system.units.items():
        algo.add_unit(name, entry)
    for c in system.connections:
        algo.connect(c)
    while True:
        op, arg = requests.get()
        try:
            if op == "setup":
                algo.setup_units(arg)
                t_out = arg
            elif op == "start":
                algo.start_units()
                t_out = algo.start_ns
            elif op == "inputs":
                inlet.values.update({k: np.asarray(v, float) for k, v in arg.items()})
                replies.put(("ok", None))
                continue
            elif op == "step":
                t, dt = arg
                while algo.next_time() < t + dt:
                    algo.step(algo.next_time())
                t_out = t + dt
            elif op == "end":
                algo.end()
                replies.put(("ok", None))
                return
            out = {k: algo.value(u, p, t_out).tolist() for k, (u, p) in exports.items()}
            replies.put(("ok", out))
        except Exception as e:  # noqa: BLE001 - sent back like a remote error
            replies.put(("error", e))


class QueuePartition(Unit):
    """Proxy for `system` (units without feedthrough export the outputs) behind two queues.

    `inputs`: exported input -> [(unit, port)] inside; `outputs`: exported -> (unit, port)."""

    def __init__(
        self,
        name: str,
        system: SystemStructure,
        inputs: Mapping[str, list[tuple[str, str]]],
        outputs: Mapping[str, tuple[str, str]],
    ):
        super().__init__(name)
        sizes = {}
        for key, targets in inputs.items():
            unit, port = targets[0]
            sizes[key] = system.units[unit].description.input(port).size
        self.inlet = Inlet("_inlet", sizes)
        system.add(self.inlet, min(e.period_ns for e in system.units.values()))
        for key, targets in inputs.items():
            for unit, port in targets:
                system.connections.append(Connection("_inlet", key, unit, port))
        self.system, self.exports = system, dict(outputs)
        self.requests: queue.Queue = queue.Queue()
        self.replies: queue.Queue = queue.Queue()
        self.messages = 0
        self._outputs: dict[str, np.ndarray] = {}
        self._thread: threading.Thread | None = None

    def describe(self) -> UnitDescription:
        outs = tuple(
            Port(k, self.system.units[u].description.output(p).size)
            for k, (u, p) in self.exports.items()
        )
        ins = tuple(Port(k, n) for k, n in self.inlet.ports.items())
        return UnitDescription(inputs=ins, outputs=outs, feedthrough=False, kind="partition")

    def _call(self, op: str, arg: Any) -> Any:
        self.messages += 1
        self.requests.put((op, arg))
        status, value = self.replies.get()
        if status == "error":
            raise value
        return value

    def _keep(self, out: dict) -> None:
        self._outputs = {k: np.asarray(v, float) for k, v in out.items()}

    def setup(self, parameters, start_ns: int) -> None:
        args = (self.system, self.inlet, self.exports, self.requests, self.replies)
        self._thread = threading.Thread(target=_serve, args=args, daemon=True)
        self._thread.start()
        self._keep(self._call("setup", start_ns))

    def set_inputs(self, values) -> None:
        self._call("inputs", {k: np.asarray(v).tolist() for k, v in values.items()})

    def start(self) -> None:
        self._keep(self._call("start", None))

    def do_step(self, t_ns: int, dt_ns: int) -> None:
        self._keep(self._call("step", (t_ns, dt_ns)))

    def get_outputs(self) -> dict[str, np.ndarray]:
        return {k: v.copy() for k, v in self._outputs.items()}

    def end(self) -> None:
        if self._thread is not None:
            self._call("end", None)
            self._thread.join()
            self._thread = None
