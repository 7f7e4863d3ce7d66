"""Link security with a throw-away CA (generated here, never kept): mutual TLS and access
control from the scenario's link section.

- authorised partitions (certificates of the scenario's CA, CN = partition name) run, and the
  result is byte-identical to one process;
- a peer without a certificate, or with one from another CA, gets no session;
- a peer with a valid certificate whose CN is no partition floods forged `rise` triggers
  during the run; the consumer never sees them (the CSV is still the one-process CSV).
"""

from __future__ import annotations

import json
import time

import yaml
from link_testlib import cosim, finish, free_port
from test_partitions_split import one_process, topology
from tls_testlib import Authority

from cosim.links import wire
from cosim.links.wire import Kind


def secure(tmp, port, acl=True):
    ca = Authority(tmp / "pki")
    for part in ("left", "right"):
        ca.issue(part)
    base = topology(tmp)
    zenoh = {
        "listen": {"right": [f"tls/127.0.0.1:{port}"]},
        "connect": {"left": [f"tls/127.0.0.1:{port}"]},
        "lease": "1 s",
        "wait": "30 s",
        "tls": {"root_ca": "pki/ca.pem", "cert": "pki/{part}.pem", "key": "pki/{part}.key"},
        "access_control": acl,
    }
    path = tmp / "secure.yaml"
    path.write_text(yaml.safe_dump({"extends": str(base), "link": {"zenoh": zenoh}}))
    return path, ca, base


def client(port, tls: dict | None):
    """A bare Zenoh peer connecting to the listener, as an outsider would."""
    import zenoh

    cfg: dict = {
        "mode": "peer",
        "listen": {"endpoints": []},
        "connect": {"endpoints": [f"tls/127.0.0.1:{port}"], "timeout_ms": 100},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }
    if tls is not None:
        cfg["transport"] = {"link": {"tls": tls}}
    return zenoh.open(zenoh.Config.from_json5(json.dumps(cfg)))


def connected(session, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if list(session.info.peers_zid()):
            return True
        time.sleep(0.05)
    return False


def _tls(ca, cert=None, key=None) -> dict:
    out = {"root_ca_certificate": str(ca), "verify_name_on_connect": False}
    if cert is not None:
        out.update(connect_certificate=str(cert), connect_private_key=str(key), enable_mtls=True)
    return out


def test_peers_without_a_certificate_of_the_ca_get_no_session(tmp_path):
    port = free_port()
    scenario, ca, _ = secure(tmp_path, port)
    other = Authority(tmp_path / "other", "another-ca")
    stranger = other.issue("left")  # the right name, the wrong CA
    visitor = ca.issue("visitor")  # the right CA: this one connects (the control)
    right = cosim("run", str(scenario), "--part", "right", "-q", "-o", str(tmp_path / "r"))
    sessions = []
    try:
        time.sleep(1.5)  # the listener is up; it waits for `left`
        for tls in (_tls(ca.ca), _tls(ca.ca, *stranger), _tls(ca.ca, *visitor)):
            sessions.append(client(port, tls))
        results = [connected(s, 3.0) for s in sessions]
    finally:
        for s in sessions:
            s.close()
        finish([right], timeout=1)
    assert results == [False, False, True]


def test_a_valid_certificate_not_allowed_on_the_trigger_key_cannot_trigger(tmp_path):
    port = free_port()
    scenario, ca, base = secure(tmp_path, port)
    ref = one_process(base, tmp_path / "one", "--stop", "2 s")
    visitor = ca.issue("visitor")
    folder = tmp_path / "split"
    args = ("--stop", "2 s", "-q", "-o", str(folder))
    key = wire.sample_key(wire.run_id("multirate"), "rise")
    procs, session = [], None
    try:
        # The listener first; the forger connects and floods forged triggers (raised = 1 for
        # every sample number) before the other partition even starts.
        procs.append(cosim("run", str(scenario), "--part", "right", *args))
        session = client(port, _tls(ca.ca, *visitor))
        assert connected(session, 20.0), "the forger must have a session, or this proves nothing"
        forged = [wire.encode(Kind.SAMPLE, m, 0, [1.0, float(time.time_ns())]) for m in range(100)]
        for data in forged:
            session.put(key, data)
        procs.append(cosim("run", str(scenario), "--part", "left", *args))
        while procs[1].poll() is None and procs[0].poll() is None:
            for data in forged:
                session.put(key, data)
            time.sleep(0.005)
        outs = finish(procs, timeout=90)
    finally:
        if session is not None:
            session.close()
        finish(procs, timeout=5)
    assert [p.returncode for p in procs] == [0, 0], outs
    assert (folder / "timeseries.csv").read_bytes() == ref.read_bytes()
    right = json.loads((folder / "right" / "manifest.json").read_text())
    assert right["link"]["latency_by_unit"]["rise"]["n"] < 100  # only the real samples came


def test_plain_tcp_is_for_loopback_a_warning_elsewhere(tmp_path):
    from cosim.links.zenoh_session import plain_tcp_warnings, session_config
    from cosim.scenario.partitions import Layout, LinkConfig, ZenohConfig

    def layout(endpoint):
        z = ZenohConfig(listen={"b": [endpoint]}, connect={"a": [endpoint]})
        return Layout({"a": [], "b": []}, {}, LinkConfig(z), tmp_path)

    assert plain_tcp_warnings(layout("tcp/127.0.0.1:7447")) == []
    assert plain_tcp_warnings(layout("tcp/[::1]:7447")) == []
    warned = plain_tcp_warnings(layout("tcp/192.168.10.2:7447"))
    assert len(warned) == 2 and "unencrypted and unauthenticated" in warned[0]
    cfg = session_config(layout("tcp/127.0.0.1:7447"), "a", "run")
    assert cfg["mode"] == "peer" and cfg["listen"]["endpoints"] == []
    assert cfg["scouting"] == {"multicast": {"enabled": False}, "gossip": {"enabled": False}}
    assert cfg["transport"]["link"]["tx"]["lease"] == 1000


def _named_elsewhere(tmp, port, verify: bool):
    """`secure` with the listener's certificate naming other hosts than the one dialled."""
    scenario, ca, base = secure(tmp, port, acl=False)
    ca.issue("right", hosts=("elsewhere.example", "10.9.8.7"))
    data = yaml.safe_load(scenario.read_text())
    data["link"]["zenoh"]["wait"] = "4 s"
    data["link"]["zenoh"]["tls"]["verify_name"] = verify
    scenario.write_text(yaml.safe_dump(data))
    return scenario, base


def test_a_listener_whose_certificate_names_another_host_gets_no_session(tmp_path):
    """The host name check (on by default): the certificate is of the scenario's CA and has the
    right CN, but names other hosts than 127.0.0.1: `left` never gets a session and gives up
    after `wait`; with `verify_name: false` the same certificates run, byte-identical to one
    process (the control)."""
    scenario, base = _named_elsewhere(tmp_path / "a", free_port(), verify=True)
    procs = [
        cosim("run", str(scenario), "--part", p, "-q", "-o", str(tmp_path / "a" / "split"))
        for p in ("right", "left")
    ]
    outs = finish(procs, timeout=60)
    assert procs[1].returncode != 0, outs
    assert "left" in outs[1] and "right" in outs[1] and "4 s" in outs[1], outs[1]

    scenario, base = _named_elsewhere(tmp_path / "b", free_port(), verify=False)
    ref = one_process(base, tmp_path / "b" / "one", "--stop", "0.2 s")
    folder = tmp_path / "b" / "split"
    args = ("--stop", "0.2 s", "-q", "-o", str(folder))
    procs = [cosim("run", str(scenario), "--part", p, *args) for p in ("right", "left")]
    outs = finish(procs, timeout=60)
    assert [p.returncode for p in procs] == [0, 0], outs
    assert (folder / "timeseries.csv").read_bytes() == ref.read_bytes()
