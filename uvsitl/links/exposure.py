"""Which listen endpoints face other hosts: the operator is warned, since anyone who reaches such a port
can command the vehicle (MAVLink, unless signing is on) or read its telemetry (Zenoh, Foxglove)."""

from __future__ import annotations

import ipaddress


def endpoint_host(endpoint: str) -> str:
    """The host of 'udp:HOST:PORT' (uvsitl's MAVLink form) or 'tcp/HOST:PORT' (Zenoh's locators)."""
    rest = endpoint.split("/", 1)[1] if "/" in endpoint.split(":", 1)[0] else endpoint.split(":", 1)[-1]
    host = rest.split("#", 1)[0].rpartition(":")[0] or rest
    return host.strip("[]")


def faces_other_hosts(host: str) -> bool:
    """False only for loopback addresses and 'localhost'; 0.0.0.0, [::], any other address or name: True."""
    if host == "localhost":
        return False
    try:
        return not ipaddress.ip_address(host).is_loopback
    except ValueError:
        return True


def exposure_warnings(kind: str, endpoints: list[str], signed: bool = False, verb: str = "listens on") -> list[str]:
    """One warning per endpoint of kind ('MAVLink', 'Zenoh', 'Zenoh MAVLink', 'Foxglove') that other hosts can
    reach (verb: 'connects to' for a router: whoever reaches it reaches the vehicle)."""
    command = "other hosts can command this vehicle" + (" if they hold the signing key" if signed else
                                                        " (no MAVLink signing key set)")
    what = {"MAVLink": command,
            "Zenoh MAVLink": command + " through mavlink/in and mavlink_raw/in (docs/security.md)",
            "Zenoh": "other hosts can read this vehicle's telemetry (see docs/security.md for TLS and access control)",
            "Foxglove": "other hosts can watch this vehicle's telemetry (the server asks for no credentials)"}
    return [f"{kind} {verb} {e}: {what[kind]}" for e in endpoints if faces_other_hosts(endpoint_host(e))]
