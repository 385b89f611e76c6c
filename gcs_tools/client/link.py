"""Opening MAVLink connections and logs with pymavlink (MAVLink 2), without listening wider than needed."""

from __future__ import annotations

import ipaddress
import os
import socket

os.environ.setdefault("MAVLINK20", "1")  # MISSION_ITEM_INT's mission_type and STATUSTEXT chunks need MAVLink 2

from pymavlink import mavutil  # noqa: E402


def _is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(socket.gethostbyname(host)).is_loopback
    except (OSError, ValueError):
        return False


RECEIVE_BUFFER_BYTES = 4 << 20  # asked of the kernel for UDP links (it caps the request at net.core.rmem_max)


def open_link(url: str, source_system: int, source_component: int) -> mavutil.mavfile:
    """A pymavlink connection (ardupilotmega dialect) to url: any pymavlink URL, or zenoh:ENDPOINT[?prefix=P]
    (MAVLink over Zenoh, gcs_tools.client.zenoh_link).

    UDP links get a large receive buffer: a vehicle running faster than real time streams in bursts,
    and a ground station stalled for a moment (a busy host) must not lose the COMMAND_ACK in them.
    A `udpout:` socket is bound by the kernel to 0.0.0.0 on its first send, so it would accept datagrams
    from any host; towards a loopback vehicle it is bound to 127.0.0.1 first, before anything is sent.
    """
    if url.startswith("zenoh:"):
        from gcs_tools.client.zenoh_link import open_zenoh_link  # zenoh is loaded only by those who use it

        return open_zenoh_link(url, source_system, source_component)
    conn = mavutil.mavlink_connection(url, source_system=source_system, source_component=source_component,
                                      dialect="ardupilotmega")
    kind, _, rest = url.partition(":")
    if kind in ("udpout", "udpin", "udp"):
        conn.port.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
    if kind == "udpout" and _is_loopback(rest.rpartition(":")[0]):
        conn.port.bind(("127.0.0.1", 0))
    return conn


def open_log(path: str) -> mavutil.mavfile:
    """A tlog (uvsitl run --tlog, MAVProxy, QGroundControl) opened for reading, with its timestamps."""
    return mavutil.mavlink_connection(path, dialect="ardupilotmega", notimestamps=False)
