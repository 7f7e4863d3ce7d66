"""An in-process link backend: the partitions of one system as threads of one process.

Each partition's Exchange sends through `LoopbackBus.sender(part)`; messages are delivered on
one receive thread per partition, as Zenoh delivers them on its own threads, so the exchange
sees the same concurrency it sees over the network. For tests of the partition logic without
a network (python-can's VirtualBus plays the same role for CAN).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable

from cosim.links.exchange import Exchange


class LoopbackBus:
    """Routes messages between the Exchanges attached to it by their subscriptions."""

    def __init__(self) -> None:
        self._exchanges: dict[str, Exchange] = {}
        self._queues: dict[str, queue.Queue] = {}
        self._threads: list[threading.Thread] = []

    def attach(self, exchange: Exchange) -> None:
        q: queue.Queue = queue.Queue()
        self._exchanges[exchange.part] = exchange
        self._queues[exchange.part] = q
        exchange.send_raw = self.sender(exchange.part)
        t = threading.Thread(target=self._deliver, args=(exchange, q), daemon=True)
        t.start()
        self._threads.append(t)

    def sender(self, part: str) -> Callable[[str, bytes], None]:
        def send(key: str, data: bytes) -> None:
            for other, ex in self._exchanges.items():
                if other != part and key in ex.subscriptions():
                    self._queues[other].put((key, data))

        return send

    def _deliver(self, exchange: Exchange, q: queue.Queue) -> None:
        while True:
            item = q.get()
            if item is None:
                return
            exchange.on_message(*item)

    def close(self) -> None:
        for q in self._queues.values():
            q.put(None)
        for t in self._threads:
            t.join(timeout=5)
