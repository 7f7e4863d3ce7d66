"""Hub, bridge and ECU as child processes on free loopback ports: one launcher for the
`hil_drive` kind's `launch: true`, the end-to-end test and the benchmark.

    python -m can_remote (hub on 127.0.0.1, virtual bus)  <- the CAN bus both ends share
    cosim bridge  bridge.yaml --stats stats.json          <- Zenoh listener on 127.0.0.1
    cosim ecu-sim ecu.yaml                                <- the simulated drive (optional)

The bridge and ECU files are the caller's dicts with `can:` (and the bridge's `zenoh:`) pointed
at the chosen ports, written into `folder`; the children's output goes to
`folder/children.log`. Why one class: where a child starts, how the hub is awaited and how
the children are stopped (hub last, terminate then kill, every wait bounded) must be the same
for the demo, the tests and the numbers of the benchmark.
"""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from cosim.hil.errors import HilError


def free_port() -> int:
    """A TCP port free right now on 127.0.0.1."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def port_open(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


class HilProcesses:
    """The three processes (see the module docstring). `start()` brings them up; `close()`
    (or leaving the `with` block) stops every child it started, also after a failure."""

    def __init__(
        self,
        folder: Path,
        bridge: dict[str, Any],
        ecu: dict[str, Any] | None,
        hub_timeout_s: float = 60.0,
    ):
        self.folder = Path(folder)
        self.hub_port = free_port()
        self.endpoint = f"tcp/127.0.0.1:{free_port()}"
        channel = f"ws://127.0.0.1:{self.hub_port}/"
        self.bus = {"interface": "remote", "channel": channel, "fd": True}
        self.bridge_cfg = {**bridge, "can": self.bus, "zenoh": {"listen": [self.endpoint]}}
        self.ecu_cfg = None if ecu is None else {**ecu, "can": self.bus}
        self.bridge_file = self.folder / "bridge.yaml"
        self.ecu_file = self.folder / "ecu.yaml"
        self.stats_path = self.folder / "stats.json"
        self.hub_timeout_s = hub_timeout_s
        self.procs: list[subprocess.Popen] = []
        self.ecu: subprocess.Popen | None = None
        self._log: Any = None

    def __enter__(self) -> HilProcesses:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        """Hub (awaited on its port: a hang is bounded by hub_timeout_s), bridge, ECU."""
        self.folder.mkdir(parents=True, exist_ok=True)
        self.bridge_file.write_text(yaml.safe_dump(self.bridge_cfg))
        self._log = (self.folder / "children.log").open("w")
        try:
            hub = ["-m", "can_remote", "-i", "virtual", "-c", "hub", "-H", "127.0.0.1"]
            self._start(*hub, "-p", str(self.hub_port))
            self._wait_hub()
            self._start(
                "-m", "cosim.cli", "bridge", str(self.bridge_file), "-q",
                "--stats", str(self.stats_path),
            )  # fmt: skip
            if self.ecu_cfg is not None:
                self.start_ecu()
        except BaseException:
            self.close()
            raise

    def start_ecu(self) -> subprocess.Popen:
        """(Re)start the simulated ECU; `ecu` is its process."""
        if self.ecu_cfg is None:
            raise HilError("no ECU file to start")
        self.ecu_file.write_text(yaml.safe_dump(self.ecu_cfg))
        self.ecu = self._start("-m", "cosim.cli", "ecu-sim", str(self.ecu_file), "-q")
        return self.ecu

    def log_tail(self, chars: int = 3000) -> str:
        path = self.folder / "children.log"
        return path.read_text()[-chars:] if path.exists() else ""

    def _start(self, *args: str) -> subprocess.Popen:
        p = subprocess.Popen([sys.executable, *args], stdout=self._log, stderr=subprocess.STDOUT)
        self.procs.append(p)
        return p

    def _wait_hub(self) -> None:
        deadline = time.monotonic() + self.hub_timeout_s
        while not port_open(self.hub_port):
            if time.monotonic() > deadline or self.procs[0].poll() is not None:
                raise HilError(f"the CAN hub did not start on port {self.hub_port}")
            time.sleep(0.05)

    def close(self) -> None:
        """Terminate the children (the hub last), kill any that does not end within 5 s."""
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
        for p in reversed(self.procs):
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)
        self.procs.clear()
        if self._log is not None:
            self._log.close()
            self._log = None
