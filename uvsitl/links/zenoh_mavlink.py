"""MAVLink over Zenoh on the vehicle: one more ground-station link, in BlueOS mavlink-server's layout.

Every frame the vehicle sends goes to ``mavlink_raw/out`` (the bytes) and, as mavlink2rest JSON
(gcs_tools.client.mavlink_json), to ``mavlink/out``, ``mavlink/{sysid}/{compid}/{MSG_NAME}`` and each field's value
to ``mavlink/{sysid}/{compid}/{MSG_NAME}/{field}``, all under an optional namespace (gcs_tools.client.zenoh_keys.MavlinkKeys). Frames published on ``mavlink_raw/in`` and JSON
messages on ``mavlink/in`` are the link's input: each sample is decoded as a UDP datagram is, by this
link's own parser checking signatures with the vehicle's one signing state, its drops counted in the
transport's counters by reason (a JSON sample that is not a MAVLink message: ``json``; a sample larger
than any datagram: ``oversize``). A JSON message is packed by pymavlink with its header and fed to the same
parser, so it is an unsigned frame: a vehicle with a signing key refuses it (mavlink-server does not sign
either).

Threads: Zenoh's callbacks only queue the sample's bytes (bounded; an overflow is counted; an oversize
sample is counted and not kept) and wake the fixed-rate loop through a socket pair; the loop decodes them
in poll(), at most MAX_BYTES_PER_POLL of them a tick, and hands what it sends to a publisher thread
(uvsitl.links.handoff), so neither the firmware nor the loop ever waits on Zenoh.

Nobody listening costs nothing: Zenoh's matching listeners say whether any subscriber wants the raw frames,
mavlink/out, a message's own key or a field's, and frames are packed only for someone, JSON built only for
a JSON subscriber (a vehicle of an idle fleet runs as fast as one without the link). A ground station heard from
in the last HEARD_S is answered in the forms it speaks, whatever Zenoh has told of its subscriptions so far: one
on mavlink_raw/in gets the raw frames, one on mavlink/in mavlink/out and the message's own key. The per-field keys
(a put for each field of each message) go only to their subscribers: published for every raw station at a
speedup of 20 they outran the publisher thread, whose full queue then dropped the station's replies.
"""

from __future__ import annotations

import logging
import queue
import socket
import time
from collections import Counter
from collections.abc import Iterable

import zenoh
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools.client import mavlink_json
from gcs_tools.client.zenoh_keys import MavlinkKeys
from uvsitl.links.handoff import Handoff, own_lane
from uvsitl.links.mavlink_frames import Received, decode_datagram, new_parser, pack_next

LINK_ID = -2                     # the firmware's link id of Zenoh (UDP's count up from 0; -1 is its strangers)
INBOX_SIZE = 4096                # received samples waiting for the loop
MAX_SAMPLES_PER_POLL = 256       # as MavlinkUdp's datagrams per poll: a flood cannot stall a tick
# A sample stands for one UDP datagram (docs/zenoh.md): a MAVLink batch never exceeds the largest IPv4 UDP
# payload (65535 - 8 UDP - 20 IP header bytes), and the senders we know publish one frame (at most 280
# bytes) a sample; a mavlink2rest document of the largest message is a few kB. A larger sample is not a
# MAVLink sender's: dropped as oversize before it is read (pymavlink takes ~1 s a MiB of garbage).
MAX_SAMPLE_BYTES = 65_507
# Sample bytes decoded per poll: one largest sample (~70 ms of CPU for garbage), or many small ones; the rest
# waits a tick, so queued garbage leaves every tick time for the UDP link and the firmware.
MAX_BYTES_PER_POLL = MAX_SAMPLE_BYTES
HEARD_S = 5.0                    # wall s a sample on an input keeps every output published

log = logging.getLogger("uvsitl.zenoh")
_JSON = zenoh.Encoding.APPLICATION_JSON


class ZenohMavlink:
    """The Zenoh MAVLink link of one vehicle, on an open session (the telemetry plane's), its publisher thread its
    own or handoff's (shared by a fleet's vehicles)."""

    def __init__(self, session: zenoh.Session, keys: MavlinkKeys, sysid: int,
                 signing: mavlink2.MAVLinkSigning | None, dropped: Counter[str], handoff: Handoff | None = None) -> None:
        self.keys = keys
        self.sysid = sysid
        self.encoder = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=mavlink2.MAV_COMP_ID_AUTOPILOT1)
        if signing is not None:
            self.encoder.signing = signing
        self.parser = new_parser(signing)
        self.dropped = dropped       # shared with the UDP transport: one set of drop counters per vehicle
        self.rx_frames = 0           # decoded frames received
        self.tx_frames = 0           # frames handed to the publisher
        self.rx_overflow = 0         # samples dropped because the loop had INBOX_SIZE waiting
        self._oversize = 0           # samples over MAX_SAMPLE_BYTES, counted by the callback ...
        self._oversize_counted = 0   # ... and moved into dropped by the loop (the Counter is the loop's alone)
        self._decoder_faults = 0      # samples a decoder raised on unexpectedly (dropped as json)
        self._inbox: queue.SimpleQueue = queue.SimpleQueue()
        self._carried: tuple[str, bytes] | None = None  # a sample over the last poll's byte budget, first next
        self._wake_rx, self._wake_tx = socket.socketpair()
        self._wake_rx.setblocking(False)
        self._wake_tx.setblocking(False)
        self._session = session
        self._closed = False
        self._message_publishers: dict[str, zenoh.Publisher] = {}
        self._raw = session.declare_publisher(keys.raw_out)
        self._json = session.declare_publisher(keys.json_out, encoding=_JSON)
        self._probes = [session.declare_publisher(keys.messages),  # never put on: their matching covers
                        session.declare_publisher(keys.fields)]    # message() and its fields
        self._last_input_s = {"raw": -HEARD_S, "json": -HEARD_S}  # when each input last brought a sample (wall s)
        self._listening: dict[str, bool] = {}
        self._matching = []
        for name, pub in (("raw", self._raw), ("json", self._json), ("messages", self._probes[0]),
                          ("fields", self._probes[1])):
            self._listening[name] = pub.matching_status.matching
            self._matching.append(pub.declare_matching_listener(
                lambda status, name=name: self._listening.__setitem__(name, status.matching)))
        self._handoff = own_lane("zenoh mavlink publisher", self._publish, log, shared=handoff)
        self._subscribers = [session.declare_subscriber(keys.raw_in, self._on_raw),
                             session.declare_subscriber(keys.json_in, self._on_json)]

    def fileno(self) -> int:
        """Readable when samples are waiting: the loop's wait() selects on it with the UDP socket."""
        return self._wake_rx.fileno()

    def _on_raw(self, sample: zenoh.Sample) -> None:
        self._queue("raw", sample)

    def _on_json(self, sample: zenoh.Sample) -> None:
        self._queue("json", sample)

    def _queue(self, kind: str, sample: zenoh.Sample) -> None:
        """Zenoh callback: keep the bytes for the loop and wake it; never raises, never blocks. An oversize
        sample is only counted: its bytes are not even copied."""
        try:
            if len(sample.payload) > MAX_SAMPLE_BYTES:
                self._oversize += 1
                return
            if self._inbox.qsize() >= INBOX_SIZE:
                self.rx_overflow += 1
                return
            self._inbox.put((kind, sample.payload.to_bytes()))
            self._last_input_s[kind] = time.monotonic()
            self._wake_tx.send(b"\0")
        except BlockingIOError:  # the wake-up pipe is full: the loop has plenty to read already
            pass
        except Exception as exc:  # noqa: BLE001 - a callback must not raise into Zenoh
            log.debug("zenoh mavlink: sample not queued: %s", exc)

    def poll(self) -> list[Received]:
        """The frames received since the last call (at most MAX_SAMPLES_PER_POLL samples, MAX_BYTES_PER_POLL
        bytes: a sample past the budget waits for the next call), decoded and counted as a UDP link's are;
        bad ones are dropped by reason."""
        try:
            self._wake_rx.recv(65536)
        except BlockingIOError:
            pass
        oversize = self._oversize
        if oversize != self._oversize_counted:
            self.dropped["oversize"] += oversize - self._oversize_counted
            self._oversize_counted = oversize
        out: list[Received] = []
        budget = MAX_BYTES_PER_POLL
        for _ in range(MAX_SAMPLES_PER_POLL):
            item, self._carried = self._carried, None
            if item is None:
                try:
                    item = self._inbox.get_nowait()
                except queue.Empty:
                    break
            if len(item[1]) > budget and budget < MAX_BYTES_PER_POLL:
                self._carried = item
                break
            budget -= len(item[1])
            self._decode(*item, out)
        return out

    def _decode(self, kind: str, data: bytes, out: list[Received]) -> None:
        """One sample into out: a raw one as a datagram, a JSON one packed by pymavlink first. The decoders
        raise nothing but MavlinkJsonError on bad input; anything else is a decoder fault, which costs this
        sample (counted as json, the first one logged), never the loop."""
        if kind == "json":
            try:
                data = mavlink_json.frame(data)
            except Exception as exc:  # noqa: BLE001 - see the docstring
                self.dropped["json"] += 1
                if not isinstance(exc, mavlink_json.MavlinkJsonError):
                    self._decoder_faults += 1
                    if self._decoder_faults == 1:
                        log.warning("zenoh mavlink: a JSON sample made the decoder fail (%s: %s); dropped, "
                                    "as are any more", type(exc).__name__, exc)
                return
        before = len(out)
        decode_datagram(self.parser, LINK_ID, data, out, self.dropped)
        self.rx_frames += len(out) - before

    def send_all(self, messages: Iterable[tuple[mavlink2.MAVLink_message, int | None]]) -> None:
        """Pack (in the loop: the signing state is the loop's) and queue for publication each message meant
        for every link (None) or for this one, when anyone listens."""
        if not self.listened():
            return
        encoder = self.encoder
        for msg, link in messages:
            if link is None or link == LINK_ID:
                seq = encoder.seq
                self._handoff.put("frame", (pack_next(encoder, msg), msg, seq))
                self.tx_frames += 1

    def _publish(self, _kind: str, item: tuple[bytes, mavlink2.MAVLink_message, int]) -> None:
        """Publisher thread: the frame raw, then its JSON on mavlink/out and on the message's own key."""
        frame, msg, seq = item
        listening, heard_json = self._listening, self._heard("json")
        if listening["raw"] or self._heard("raw"):
            self._raw.put(frame)
        to_json, to_key = heard_json or listening["json"], heard_json or listening["messages"]
        to_fields = listening["fields"]
        if not (to_json or to_key or to_fields):
            return
        doc = mavlink_json.message_document(msg, self.sysid, mavlink2.MAV_COMP_ID_AUTOPILOT1, seq)
        text = mavlink_json.dumps(doc)
        if to_json:
            self._json.put(text)
        key = self.keys.message(self.sysid, mavlink2.MAV_COMP_ID_AUTOPILOT1, msg.msgname)
        if to_key:
            pub = self._message_publishers.get(key)
            if pub is None:
                pub = self._message_publishers[key] = self._session.declare_publisher(key, encoding=_JSON)
            pub.put(text)
        if to_fields:
            for field, value in doc["message"].items():  # "type" too, as mavlink-server does
                self._session.put(f"{key}/{field}", mavlink_json.dumps(value), encoding=_JSON)

    def listened(self) -> bool:
        """Someone takes what this link sends: a station heard in the last HEARD_S, or a subscriber to an output."""
        return time.monotonic() - max(self._last_input_s.values()) < HEARD_S or any(self._listening.values())

    @property
    def pending(self) -> bool:
        """Samples are still waiting after a poll (the poll's budget ran out): poll again at the next tick."""
        return self._carried is not None or not self._inbox.empty()

    def _heard(self, kind: str) -> bool:
        """A sample came in on the input of kind ("raw" or "json") in the last HEARD_S."""
        return time.monotonic() - self._last_input_s[kind] < HEARD_S

    @property
    def tx_dropped(self) -> int:
        """Frames not published because the publisher's queue was full."""
        return self._handoff.dropped

    def close(self) -> None:
        """Stop taking input, publish what is queued, withdraw the publishers, release the wake-up sockets (before
        the session closes); safe to call twice."""
        if self._closed:
            return
        self._closed = True
        for entity in self._subscribers + self._matching:
            entity.undeclare()
        self._subscribers, self._matching = [], []
        self._handoff.close()
        for pub in (self._raw, self._json, *self._probes, *self._message_publishers.values()):
            pub.undeclare()  # on a session shared by a fleet's vehicles, none outlives its vehicle
        self._probes, self._message_publishers = [], {}
        self._wake_rx.close()
        self._wake_tx.close()
