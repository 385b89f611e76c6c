"""MAVLink over UDP: one socket that answers every peer and streams to configured targets.

Each peer address is a link (a small int id the firmware uses to reply to that ground station) with
its own pymavlink parser, so one station's garbage never corrupts another's frames; an address becomes
a link with its first well-formed frame, so garbage from ever-new addresses takes no station's place.
Out targets are links from the start; a station that listens on a target and talks back from it stays
on that link.
One pymavlink encoder (srcSystem = sysid, srcComponent = MAV_COMP_ID_AUTOPILOT1) packs every frame
(uvsitl.links.mavlink_frames, as MAVLink over Zenoh does).
The socket is non-blocking and polled from the fixed-rate loop; nothing here raises on bad input.
A station that is not there (its port refuses: the kernel's ICMP port-unreachable, read from the socket's
error queue on Linux) is sent nothing but one probe datagram a second until it listens again, so a SITL
streaming to an absent 14550 at --speedup max neither packs nor sends its frames.
"""

from __future__ import annotations

import errno
import ipaddress
import select
import socket
import struct
import time
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.errors import UvsitlError
from uvsitl.links.mavlink_frames import Received, decode_datagram, new_parser, pack_next

Address = tuple[str, int]
MAX_DATAGRAM_BYTES = 1400  # frames sent together share a datagram up to this size (under a 1500-byte Ethernet MTU)
RECEIVE_BUFFER_BYTES = 4 << 20  # asked of the kernel (capped at net.core.rmem_max) so bursts wait instead of dropping
ABSENT_PROBE_S = 1.0  # a refusing station is probed with one datagram this often (wall s)
_IP_RECVERR = getattr(socket, "IP_RECVERR", 11)  # Linux <netinet/in.h>; Python names it from 3.13 on some builds
_EXTENDED_ERR = struct.Struct("=IBBBBII")  # struct sock_extended_err: ee_errno, origin, type, code, pad, info, data


class EndpointError(UvsitlError):
    """An endpoint string that is not udp:HOST:PORT, or an address that cannot be bound."""


def parse_endpoint(text: str) -> Address:
    """`udp:HOST:PORT` -> (host, port); HOST must be a numeric IPv4 address, PORT 0-65535 (0: any free port)."""
    scheme, _, rest = text.partition(":")
    host, _, port_text = rest.rpartition(":")
    if scheme != "udp" or not host or not port_text.isdigit() or int(port_text) > 65535:
        raise EndpointError(f"'{text}': expected udp:HOST:PORT, e.g. udp:127.0.0.1:14551")
    try:
        ipaddress.IPv4Address(host)
    except ValueError:
        raise EndpointError(f"'{text}': HOST must be an IPv4 address such as 127.0.0.1") from None
    return host, int(port_text)


def format_endpoint(address: Address) -> str:
    """(host, port) -> `udp:HOST:PORT`."""
    return f"udp:{address[0]}:{address[1]}"


@dataclass
class Link:
    """One ground station (or stream target): its address, its parser, when it was last heard."""

    link_id: int
    address: Address
    parser: mavlink2.MAVLink
    last_rx_s: float = -1.0  # time.monotonic() of the last datagram from this address
    refused_until_s: float = 0.0  # time.monotonic() before which nothing is sent: its port refused (no station)


class MavlinkUdp:
    """The UDP transport. max_peers bounds the links a flood of source addresses can create
    (the longest-silent peer is forgotten first); out targets are never forgotten. With a signing state
    (uvsitl.links.signing) every frame sent is signed and every parser checks with that one state."""

    def __init__(self, listen: Address, outs: list[Address], sysid: int, max_peers: int = 16,
                 max_datagrams_per_poll: int = 256, signing: mavlink2.MAVLinkSigning | None = None) -> None:
        self.encoder = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=mavlink2.MAV_COMP_ID_AUTOPILOT1)
        self.signing = signing
        if signing is not None:
            self.encoder.signing = signing
        self.max_peers = max_peers
        self.max_datagrams_per_poll = max_datagrams_per_poll
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
        try:
            self.sock.bind(listen)
        except OSError as exc:
            self.sock.close()
            raise EndpointError(f"cannot listen on {format_endpoint(listen)}: {exc.strerror}") from None
        self.sock.setblocking(False)
        self._recverr = _enable_recverr(self.sock)
        self._poller = select.poll()
        self._poller.register(self.sock, select.POLLIN)
        self.address: Address = self.sock.getsockname()
        self.links: dict[int, Link] = {}
        self._by_address: dict[Address, Link] = {}
        self._targets = len(outs)
        self._next_id = 0
        self._stranger = new_parser(signing)  # decodes datagrams from addresses that are not links (yet)
        self.rx_frames = 0  # decoded frames received, all links
        self.dropped: Counter[str] = Counter()  # frames dropped, by uvsitl.links.rx_drops reason (the SITL adds its own)
        self.tx_frames = 0  # frames sent, counted once per link they went to
        self.tx_datagrams = 0  # datagrams sent (one or more frames each)
        self.os_errors = 0  # sendto / recvfrom failures (e.g. a target host unreachable)
        self.tx_withheld = 0  # datagrams not sent because their station's port refused
        for out in outs:
            self._add_link(out)

    def _add_link(self, address: Address) -> Link:
        link = Link(self._next_id, address, new_parser(self.signing))
        self._next_id += 1
        self.links[link.link_id] = link
        self._by_address[address] = link
        return link

    def _peer(self, address: Address, now_s: float) -> Link:
        """The link of a sender's address, made on first admitted contact (forgetting the longest-silent peer if full)."""
        link = self._by_address.get(address)
        if link is None:
            peers = [lk for lk in self.links.values() if lk.link_id >= self._targets]
            if len(peers) >= self.max_peers:
                oldest = min(peers, key=lambda lk: lk.last_rx_s)
                del self.links[oldest.link_id], self._by_address[oldest.address]
            link = self._add_link(address)
        link.last_rx_s = now_s
        return link

    def wait(self, timeout_s: float, also: Sequence[int] = ()) -> bool:
        """Block up to timeout_s (s) for a datagram, or for one of the file descriptors also (other links'
        wake-ups) to become readable; True when something is waiting."""
        readable, _, _ = select.select([self.sock, *also], [], [], timeout_s)
        return bool(readable)

    def poll(self) -> list[Received]:
        """Read the waiting datagrams (at most max_datagrams_per_poll) and decode them; bad frames are counted and dropped."""
        if not self._poller.poll(0):
            return []
        now_s = time.monotonic()
        out: list[Received] = []
        for _ in range(self.max_datagrams_per_poll):
            try:
                data, address = self.sock.recvfrom(65535)
            except BlockingIOError:
                break
            except ConnectionRefusedError:  # a refusal of an earlier send, reported here once
                self._read_refusals()
                continue
            except OSError:
                self.os_errors += 1
                continue
            link = self._by_address.get(address[:2])
            if link is None:
                self._admit(address[:2], data, now_s, out)
            else:
                link.last_rx_s = now_s
                self._decode(link.parser, link.link_id, data, out)
        return out

    def _admit(self, address: Address, data: bytes, now_s: float, out: list[Received]) -> None:
        """A new address becomes a link only with a well-formed MAVLink frame, so garbage from ever-new
        addresses (a fuzzer, spoofed sources) never pushes a ground station out of max_peers."""
        fresh: list[Received] = []
        if self._decode(self._stranger, -1, data, fresh):
            link = self._peer(address, now_s)
            for rx in fresh:
                rx.link = link.link_id
            out.extend(fresh)

    def _decode(self, parser: mavlink2.MAVLink, link_id: int, data: bytes, out: list[Received]) -> bool:
        """Decode one datagram into out (decode_datagram), counting what was received."""
        before = len(out)
        well_formed = decode_datagram(parser, link_id, data, out, self.dropped)
        self.rx_frames += len(out) - before
        return well_formed

    @property
    def rx_bad(self) -> int:
        """Frames dropped so far, all reasons."""
        return sum(self.dropped.values())

    def forget_silent_peers(self, silent_s: float) -> list[Address]:
        """Drop the peers (never the out targets) not heard from for silent_s wall seconds; returns their addresses."""
        cutoff = time.monotonic() - silent_s
        gone = [lk for lk in self.links.values() if lk.link_id >= self._targets and lk.last_rx_s < cutoff]
        for lk in gone:
            del self.links[lk.link_id], self._by_address[lk.address]
        return [lk.address for lk in gone]

    def pack(self, msg: mavlink2.MAVLink_message) -> bytes:
        """Encode msg with this vehicle's system and component ids and the next sequence number."""
        return pack_next(self.encoder, msg)

    def send(self, msg: mavlink2.MAVLink_message, link: int | None,
             record: Callable[[bytes], None] | None = None) -> None:
        """Send msg to one link, or to every link when link is None; record(frame) sees each frame once."""
        self.send_all([(msg, link)], record)

    def send_all(self, messages: Iterable[tuple[mavlink2.MAVLink_message, int | None]],
                 record: Callable[[bytes], None] | None = None) -> None:
        """Send each (message, link or None for every link) in order; one peer's frames share datagrams up to
        MAX_DATAGRAM_BYTES, as ArduPilot's UDP ports send what a loop queued (every MAVLink parser reads all
        the frames of a datagram), which saves a system call per frame. record(frame) sees each frame once."""
        links = self._listening()
        if not links and record is None:
            return
        pending: dict[int, list] = {}  # link id -> [datagram so far, frames in it]
        for msg, link in messages:
            if record is None and link is not None and link not in links:
                continue
            frame = self.pack(msg)
            if record is not None:
                record(frame)
            for link_id in (links if link is None else (link,) if link in links else ()):
                queued = pending.get(link_id)
                if queued is None:
                    pending[link_id] = [bytearray(frame), 1]
                elif len(queued[0]) + len(frame) > MAX_DATAGRAM_BYTES:
                    self._sendto(queued, links[link_id].address)
                    pending[link_id] = [bytearray(frame), 1]
                else:
                    queued[0] += frame
                    queued[1] += 1
        for link_id, queued in pending.items():
            self._sendto(queued, links[link_id].address)

    def _listening(self) -> dict[int, Link]:
        """The links that may be sent to now: every link but those whose port refused in the last
        ABSENT_PROBE_S; one whose time is up gets the next datagram as a probe."""
        if not self._recverr:
            return self.links
        self._read_refusals()
        now_s = time.monotonic()
        listening = {}
        for link_id, link in self.links.items():
            if link.refused_until_s <= now_s:
                listening[link_id] = link
            else:
                self.tx_withheld += 1
        return listening

    def _read_refusals(self) -> None:
        """Mark the links whose datagrams were refused (ECONNREFUSED on the socket's error queue, which
        names the datagram's destination) as absent for ABSENT_PROBE_S."""
        while True:
            try:
                _, ancillary, _, address = self.sock.recvmsg(1, 512, socket.MSG_ERRQUEUE)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self.os_errors += 1
                return
            link = self._by_address.get(address[:2]) if address else None
            refused = any(len(data) >= _EXTENDED_ERR.size
                          and _EXTENDED_ERR.unpack_from(data)[0] == errno.ECONNREFUSED for _, _, data in ancillary)
            if link is not None and refused:
                link.refused_until_s = time.monotonic() + ABSENT_PROBE_S

    def _sendto(self, queued: list, address: Address) -> None:
        """Send one [datagram, frame count] to address, counting what left (or the failure). A refusal of
        an earlier datagram, reported on this call instead of sending, is read and the send tried again."""
        for _ in range(2):
            try:
                self.sock.sendto(queued[0], address)
                self.tx_datagrams += 1
                self.tx_frames += queued[1]
                return
            except ConnectionRefusedError:
                self._read_refusals()
            except OSError:
                self.os_errors += 1
                return
        self.os_errors += 1

    def close(self) -> None:
        """Release the socket (idempotent)."""
        self.sock.close()


def _enable_recverr(sock: socket.socket) -> bool:
    """Ask the kernel to queue ICMP errors (port unreachable) with their destination (Linux IP_RECVERR);
    False where the option does not exist, and every link is then always sent to."""
    if not hasattr(socket, "MSG_ERRQUEUE"):
        return False
    try:
        sock.setsockopt(socket.SOL_IP, _IP_RECVERR, 1)
    except OSError:
        return False
    return True
