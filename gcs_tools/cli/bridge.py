"""Bridge MAVLink between a Zenoh link and UDP, so QGroundControl or MAVProxy fly a vehicle only Zenoh reaches.

Frames the vehicle publishes on mavlink_raw/out (under --zenoh's prefix) are sent as datagrams to --udp, where
the ground station listens (QGroundControl: 127.0.0.1:14550; MAVProxy: --master=udpin:HOST:PORT); the
datagrams it sends back are published on mavlink_raw/in. The UDP socket is connected to --udp, so only that
station's datagrams are taken. Frames pass through unchanged (signatures included). Runs until SIGINT or
SIGTERM; prints one "uvgcs bridge ready: ..." line when both ends are open.
"""

from __future__ import annotations

import argparse
import select
import signal
import socket
import sys

import zenoh

from gcs_tools.client.zenoh_keys import MavlinkKeys
from gcs_tools.client.zenoh_link import open_session
from gcs_tools.client.zenoh_url import SCHEME, parse_url
from gcs_tools.errors import GcsError

POLL_S = 0.2           # the UDP wait between looks at the stop flag (wall s)
MAX_DATAGRAM = 65535


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--zenoh", required=True, metavar="ENDPOINT[?prefix=P]",
                   help="the Zenoh router (or vehicle) and the vehicle's MAVLink namespace, e.g. "
                        "tcp/127.0.0.1:7447?prefix=uvsitl/2 (a zenoh: URL works too)")
    p.add_argument("--udp", default="127.0.0.1:14550", metavar="HOST:PORT",
                   help="where the ground station listens (default 127.0.0.1:14550, QGroundControl's)")


def parse_udp(text: str) -> tuple[str, int]:
    """HOST:PORT with a numeric IPv4 host and a port 1-65535; GcsError otherwise."""
    host, _, port = text.rpartition(":")
    try:
        socket.inet_aton(host)
        if not port.isdigit() or not 1 <= int(port) <= 65535:
            raise ValueError
    except (OSError, ValueError):
        raise GcsError(f"--udp {text!r}: expected IPV4:PORT, e.g. 127.0.0.1:14550") from None
    return host, int(port)


class Bridge:
    """The two ends and the counts of frames moved each way."""

    def __init__(self, zenoh_url: str, udp: tuple[str, int]) -> None:
        target = parse_url(zenoh_url if zenoh_url.startswith(SCHEME) else SCHEME + zenoh_url)
        keys = MavlinkKeys(target.namespace)
        self.target = target
        self.to_udp = 0
        self.to_zenoh = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.connect(udp)  # the kernel picks the source address facing the station; only it is heard
        except OSError as exc:
            self.sock.close()
            raise GcsError(f"--udp {udp[0]}:{udp[1]}: {exc.strerror}") from None
        self.sock.setblocking(False)
        try:
            self.session = open_session([target.endpoint])
        except BaseException:
            self.sock.close()
            raise
        self.publisher = self.session.declare_publisher(keys.raw_in, congestion_control=zenoh.CongestionControl.BLOCK)
        self.subscriber = self.session.declare_subscriber(keys.raw_out, self._to_udp)

    def _to_udp(self, sample) -> None:
        """Zenoh callback: one vehicle frame (or several) as one datagram; a station not there yet is skipped."""
        try:
            self.sock.send(sample.payload.to_bytes())
            self.to_udp += 1
        except OSError:  # ECONNREFUSED while the station is not listening, a full buffer: the next frame retries
            pass

    def pump(self, timeout_s: float) -> None:
        """Wait up to timeout_s for the station's datagrams and publish each on mavlink_raw/in."""
        if not select.select([self.sock], [], [], timeout_s)[0]:
            return
        while True:
            try:
                data = self.sock.recv(MAX_DATAGRAM)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # a refusal of an earlier send, reported here
                continue
            self.publisher.put(data)
            self.to_zenoh += 1

    def close(self) -> None:
        self.subscriber.undeclare()
        self.publisher.undeclare()
        self.session.close()
        self.sock.close()


def run(args: argparse.Namespace, config: None) -> int:
    """Bridge until SIGINT or SIGTERM; 0 on a clean stop."""
    udp = parse_udp(args.udp)
    stop: list[int] = []
    previous = {sig: signal.signal(sig, lambda signum, frame: stop.append(signum))
                for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        bridge = Bridge(args.zenoh, udp)
        try:
            local = "%s:%d" % bridge.sock.getsockname()
            print(f"uvgcs bridge ready: zenoh={bridge.target.url} udp={args.udp} from={local}", flush=True)
            while not stop:
                bridge.pump(POLL_S)
        finally:
            bridge.close()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    print(f"uvgcs bridge: {bridge.to_udp} frames to UDP, {bridge.to_zenoh} datagrams to Zenoh", file=sys.stderr)
    return 0
