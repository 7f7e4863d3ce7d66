"""Mutual TLS and Zenoh access control for the link, from the scenario's `link.zenoh` section.

TLS: every partition presents its own certificate (`cert`, `key`, "{part}" replaced by its
name) signed by the scenario's CA (`root_ca`), on both the listening and the connecting side
(`enable_mtls`): a peer without a certificate, or with one from another CA, fails the
handshake and never gets a session. The connecting side also checks that the listener's
certificate names the host it dials (`verify_name`, on unless the scenario turns it off).
The scenario holds only paths; nothing secret.

Access control (`access_control: true`): peers are named by the common name (CN) of their
certificate, which must be the partition's name. Each partition then accepts from a peer only
what that peer owns: samples of the units the scenario places in it, requests signed with its
name, its own control key and liveliness token. Anything else is denied by default, so a peer
with a valid certificate cannot publish another partition's values (a trigger, say) and a
certificate with an unknown CN can do nothing at all.
"""

from __future__ import annotations

from typing import Any

from cosim.links import wire
from cosim.scenario.partitions import Layout

_ALL = [
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
]


def tls_config(layout: Layout, part: str) -> dict[str, Any]:
    """`transport.link.tls` of partition `part` (paths resolved against the scenario)."""
    files, tls = layout.tls_files(part), layout.link.zenoh.tls
    assert files is not None and tls is not None
    ca, cert, key = (str(files[k]) for k in ("root_ca", "cert", "key"))
    return {
        "root_ca_certificate": ca,
        "listen_certificate": cert,
        "listen_private_key": key,
        "connect_certificate": cert,
        "connect_private_key": key,
        "enable_mtls": True,
        # Access control names peers by their certificate's CN; the host name check binds the
        # listener's certificate to the address dialled (a stolen certificate of another host
        # does not pass).
        "verify_name_on_connect": tls.verify_name,
    }


def owned_keys(layout: Layout, run: str, peer: str) -> list[str]:
    """The keys partition `peer` may publish on."""
    keys = [wire.sample_key(run, u) for u, p in layout.owner.items() if p == peer]
    keys += [wire.request_key(run, u, peer) for u, p in layout.owner.items() if p != peer]
    keys.append(wire.control_key(run, peer))
    return keys


def access_control(layout: Layout, run: str) -> dict[str, Any]:
    """`access_control` of every partition (the same rules on each side)."""
    everything = wire.run_prefix(run)
    rules: list[dict[str, Any]] = [
        {
            "id": "to-peers",
            "permission": "allow",
            "flows": ["egress"],
            "messages": _ALL,
            "key_exprs": [everything],
        },
        {
            "id": "peers-listen",
            "permission": "allow",
            "flows": ["ingress"],
            "messages": ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"],
            "key_exprs": [everything],
        },
    ]
    subjects, policies = [], []
    for peer in layout.partitions:
        rules.append(
            {
                "id": f"from-{peer}",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["put"],
                "key_exprs": owned_keys(layout, run, peer),
            }
        )
        rules.append(
            {
                "id": f"alive-{peer}",
                "permission": "allow",
                "flows": ["ingress"],
                "messages": ["liveliness_token"],
                "key_exprs": [wire.alive_key(run, peer)],
            }
        )
        subjects.append({"id": peer, "cert_common_names": [peer]})
        policies.append(
            {
                "rules": ["to-peers", "peers-listen", f"from-{peer}", f"alive-{peer}"],
                "subjects": [peer],
            }
        )
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }
