"""Everything one vehicle is heard and seen through, opened together and closed together: MAVLink over UDP (and over
Zenoh), the recorders of every frame (tlog, MCAP) and the telemetry planes (Zenoh, Foxglove)."""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import TYPE_CHECKING

from uvsitl.config import Config
from uvsitl.links import signing
from uvsitl.links.exposure import exposure_warnings
from uvsitl.links.foxglove_publisher import FoxglovePublisher
from uvsitl.links.mavlink_frames import Received
from uvsitl.links.mavlink_udp import MavlinkUdp, format_endpoint
from uvsitl.sitl.options import SitlOptions
from uvsitl.sitl.planes import Plane
from uvsitl.sitl.tlog import TlogWriter

if TYPE_CHECKING:  # zenoh loads only when a session opens (cli.run.zenoh_factory)
    from uvsitl.links.zenoh_mavlink import ZenohMavlink
    from uvsitl.links.zenoh_telemetry import ZenohTelemetry

log = logging.getLogger("uvsitl.sitl")

ZenohFactory = Callable[[int], "ZenohTelemetry | None"]  # opens the Zenoh plane for a system id (None: no Zenoh)


class LinkSet:
    """The links of vehicle sysid as options and the config's sitl, zenoh and foxglove sections ask; whatever
    fails to open, those opened before it are closed again."""

    def __init__(self, config: Config, options: SitlOptions, sysid: int, zenoh_factory: ZenohFactory) -> None:
        self.options = options
        self.signing = signing.signing_state(options.signing_key) if options.signing_key is not None else None
        self.transport = MavlinkUdp(options.listen, list(options.outs), sysid, max_peers=config["sitl"]["max_peers"],
                                    signing=self.signing)
        self.tlog: TlogWriter | None = None
        self.zenoh: ZenohTelemetry | None = None
        self.zenoh_link: ZenohMavlink | None = None  # MAVLink over Zenoh, a link beside UDP's
        self.foxglove: FoxglovePublisher | None = None
        try:
            self.tlog = TlogWriter(options.tlog) if options.tlog is not None else None
            if options.foxglove is not None or options.mcap is not None:
                self.foxglove = FoxglovePublisher(options.foxglove, options.mcap, config["foxglove"]["rate_hz"])
            self.zenoh = zenoh_factory(sysid)
            if self.zenoh is not None:
                self.zenoh_link = self.zenoh.mavlink_link(self.signing, self.transport.dropped)
        except BaseException:
            self.close()
            raise
        self.planes: tuple[tuple[Plane, float], ...] = tuple(  # each plane with its period (s of simulated time)
            (plane, 1.0 / config[section]["rate_hz"])
            for section, plane in (("zenoh", self.zenoh), ("foxglove", self.foxglove)) if plane is not None)
        self.record = self._recorder()
        # a recorder, or Zenoh's mirror of every message, takes every stream; MAVLink over Zenoh only while someone
        # is there (uvsitl.links.zenoh_mavlink), and UDP while a link is
        self._always_listened = self.record is not None or (self.zenoh is not None
                                                            and self.zenoh.settings.mavlink_mirror)
        self._wake_fds = (self.zenoh_link.fileno(),) if self.zenoh_link is not None else ()
        for text in self._exposure():
            log.warning("%s", text)
        if self.signing is not None:
            log.info("MAVLink 2 signing on: unsigned or badly signed frames are refused (RADIO_STATUS excepted)")

    def _recorder(self) -> Callable[[bytes], None] | None:
        """What takes each raw frame, sent or received: the tlog, the MCAP's /mavlink channel, both or none."""
        writers = [w for w in (self.tlog.write if self.tlog is not None else None,
                               self.foxglove.record_frame if self.options.mcap is not None else None) if w]
        if len(writers) == 2:
            first, second = writers
            return lambda frame: (first(frame), second(frame))
        return writers[0] if writers else None

    def _exposure(self) -> list[str]:
        """A warning for every listen endpoint other hosts can reach, and for multicast scouting."""
        signed = self.signing is not None
        texts = exposure_warnings("MAVLink", [format_endpoint(self.options.listen)], signed)
        zenoh_settings = self.zenoh.settings if self.zenoh is not None else None
        if zenoh_settings is not None:
            texts += exposure_warnings("Zenoh", list(zenoh_settings.listen))
            if zenoh_settings.mavlink:
                texts += exposure_warnings("Zenoh MAVLink", list(zenoh_settings.listen), signed)
                texts += exposure_warnings("Zenoh MAVLink", list(zenoh_settings.connect), signed, verb="connects to")
            if zenoh_settings.multicast:
                texts.append("Zenoh multicast scouting is on: the vehicle announces itself on the LAN")
        if self.options.foxglove is not None:
            host, port = self.options.foxglove
            texts += exposure_warnings("Foxglove", [f"tcp/[{host}]:{port}" if ":" in host else f"tcp/{host}:{port}"])
        return texts

    def listened(self) -> bool:
        """Something receives the streams: a link (a --mavlink-out target or a station), a recorder, Zenoh's mirror
        or someone on MAVLink over Zenoh."""
        return (self._always_listened or bool(self.transport.links)
                or self.zenoh_link is not None and self.zenoh_link.listened())

    def pending(self) -> bool:
        """Frames wait that the last poll left for the next (MAVLink over Zenoh's budget per poll ran out)."""
        return self.zenoh_link is not None and self.zenoh_link.pending

    def wake_fds(self) -> tuple[int, ...]:
        """The file descriptors that become readable when a frame comes (the UDP socket, Zenoh's wake-up)."""
        return (self.transport.sock.fileno(), *self._wake_fds)

    def poll(self) -> list[Received]:
        """Every frame waiting on UDP, then on Zenoh's MAVLink link."""
        received = self.transport.poll()
        if self.zenoh_link is not None:
            received += self.zenoh_link.poll()
        return received

    def wait(self, timeout_s: float) -> bool:
        """Wait up to timeout_s (wall s) for a frame on any link; True when one came."""
        return self.transport.wait(timeout_s, self._wake_fds)

    def send_all(self, messages: list) -> None:
        """Send (message, link) pairs over UDP (a peer's frames batched into datagrams) and Zenoh's MAVLink
        link, and mirror them to Zenoh."""
        self.transport.send_all(messages, self.record)
        if self.zenoh_link is not None:
            self.zenoh_link.send_all(messages)
        if self.zenoh is not None:
            for msg, _ in messages:
                self.zenoh.publish_mavlink(msg)

    def chores(self, peer_timeout_s: float) -> None:
        """The links' slow chores: the tlog flushed, the signing timestamp kept up with the clock, stations silent
        for peer_timeout_s (wall s) no longer streamed to."""
        if self.tlog is not None:
            self.tlog.maybe_flush()
        if self.signing is not None:
            signing.keep_up_with_clock(self.signing)
        for address in self.transport.forget_silent_peers(peer_timeout_s):
            log.info("%s silent for %g s: no longer streamed to", format_endpoint(address), peer_timeout_s)

    def endpoints(self) -> tuple[list[str] | None, str | None, str | None]:
        """What the ready line names: Zenoh's endpoints (None: off), the Foxglove server's URL and MAVLink over
        Zenoh's uvgcs --connect URL ("on" without one; None: off)."""
        zenoh, link = self.zenoh, self.zenoh_link
        return (zenoh.endpoints() if zenoh is not None else None,
                self.foxglove.endpoint() if self.foxglove is not None else None,
                (zenoh.mavlink_url() or "on") if link is not None else None)

    def close(self) -> None:
        """Flush and release everything (idempotent)."""
        if self.tlog is not None:
            self.tlog.close()
        if self.zenoh_link is not None:
            self.zenoh_link.close()
        if self.zenoh is not None:
            self.zenoh.close()
        if self.foxglove is not None:
            self.foxglove.close()
        self.transport.close()
