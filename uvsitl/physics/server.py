"""`uvsitl physics`'s process: uvsitl's plant answering a real ArduPilot over its JSON SITL interface (UDP), and
the plant's truth on Zenoh and Foxglove/MCAP.

One socket on HOST:PORT (ArduPilot's default 127.0.0.1:9002) answers each servo packet, from whichever address
sent it, with one JSON line (uvsitl.physics.ardupilot_json.JsonPlant). ArduPilot waits for that line before its next
step, so its --speedup paces both (lockstep) and nothing here keeps time. Between packets the loop waits on
the socket at most WAIT_S (wall), so a stop request is seen at once. A datagram that is no servo packet is
dropped and counted, and reported at most every BAD_REPORT_S (wall). The truth goes out at each plane's
rate_hz of physics time, handed to the publishers' threads as `uvsitl run` hands its snapshots.
"""

from __future__ import annotations

import logging
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from firmware_sim.errors import UvsitlError
from firmware_sim.jit import announcing
from firmware_sim.control.thrusters import PWM_NEUTRAL_US
from gcs_tools.logs.foxglove_topics import TRUTH_TOPICS
from uvsitl.physics.ardupilot_json import Frame, JsonPlant, PacketError, ServoPacket, parse_servo_packet
from uvsitl.config import Config
from uvsitl.links.foxglove_publisher import FoxglovePublisher
from uvsitl.links.mavlink_udp import Address, format_endpoint
from uvsitl.world.plant import PlantParams
from uvsitl.world.rangefinder import Rangefinder, RangefinderModel
from uvsitl.world.build import plant_from_config

log = logging.getLogger("uvsitl.physics")

WAIT_S = 0.1             # wall s, longest wait for a packet before the stop request is looked at again
BAD_REPORT_S = 10.0      # wall s, at most one log line this often about dropped datagrams
MAX_DATAGRAM_BYTES = 2048  # read at once: more than a 32-channel packet (72 bytes), so an oversized one is seen


@dataclass(frozen=True)
class PhysicsOptions:
    """What `uvsitl physics` was asked for: where to answer ArduPilot, its frame, the Zenoh prefix's sysid
    (ArduSub's SYSID_THISMAV) and the Foxglove server and MCAP file (None: none)."""

    address: Address
    frame: Frame
    sysid: int = 1
    foxglove: tuple[str, int] | None = None
    mcap: Path | None = None


def ready_line(address: Address, frame: Frame, zenoh: list[str] | None, foxglove: str | None) -> str:
    """The one line that tells tests and tools where the physics is served (foxglove= only when on)."""
    z = ",".join(zenoh) if zenoh else "off"
    return (f"uvsitl ready: physics ardupilot_json={format_endpoint(address)} frame={frame.name} zenoh={z}"
            + (f" foxglove={foxglove}" if foxglove else ""))


@announcing()  # a first run's compile is reported, with its time
def warm_up(plant: PlantParams, frame: Frame, physics_hz: int) -> None:
    """Load fly_frame's kernels before ArduPilot's first packet waits on them (a first run compiles them, for
    longer than ArduPilot's one-second resend): a throwaway plant answers one packet of neutral widths."""
    JsonPlant(plant, frame, physics_hz, None).answer(ServoPacket(400, 0, (int(PWM_NEUTRAL_US),) * 16))


class PhysicsServer:
    """The plant served to one ArduPilot at a time. Build it (binds the socket, opens the planes), print
    ready_line(), then run()."""

    def __init__(self, config: Config, options: PhysicsOptions,
                 zenoh_factory: Callable[[int], object | None] = lambda sysid: None) -> None:
        self.options = options
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(options.address)
        except OSError as exc:
            self.sock.close()
            raise UvsitlError(f"--ardupilot-json: cannot listen on {format_endpoint(options.address)}: "
                              f"{exc.strerror}") from None
        self.sock.settimeout(WAIT_S)
        self.address: Address = self.sock.getsockname()
        self.foxglove: FoxglovePublisher | None = None
        self.zenoh = None
        try:
            plant = plant_from_config(config, ideal_thrusters=False)
            sonar = Rangefinder(RangefinderModel.from_config(config["environment"], config["rangefinder"])) \
                if config["rangefinder"]["fitted"] else None
            physics_hz = config["sitl"]["physics_hz"]
            warm_up(plant, options.frame, physics_hz)
            self.core = JsonPlant(plant, options.frame, physics_hz, sonar)
            if options.foxglove is not None or options.mcap is not None:
                self.foxglove = FoxglovePublisher(options.foxglove, options.mcap, config["foxglove"]["rate_hz"],
                                                  names=TRUTH_TOPICS)
            self.zenoh = zenoh_factory(options.sysid)
        except BaseException:
            self.close()
            raise
        # the planes the truth goes to, each with its period (s of physics time)
        self._planes = tuple((plane, 1.0 / config[section]["rate_hz"]) for section, plane in
                             (("zenoh", self.zenoh), ("foxglove", self.foxglove)) if plane is not None)
        self.stop_requested = False
        self.peer: Address | None = None
        self.answered = self.bad = self.socket_errors = 0
        self._next_bad_report = 0.0
        self._first = self._last = (0.0, 0.0)  # (wall s, physics s) at the first and the last packet of this run

    def ready_line(self) -> str:
        """The ready line for the bound socket and planes."""
        return ready_line(self.address, self.options.frame, self.zenoh.endpoints() if self.zenoh is not None else None,
                          self.foxglove.endpoint() if self.foxglove is not None else None)

    def request_stop(self, *_: object) -> None:
        """Ask the loop to finish (safe from a signal handler)."""
        self.stop_requested = True

    def run(self) -> int:
        """Answer packets until stopped; the exit code (0; 1 on a fault, logged with its cause)."""
        try:
            self._loop()
            return 0
        except Exception as exc:  # noqa: BLE001 - a fault must stop the server, logged with its cause
            log.error("physics loop failed at t=%.3f s: %s: %s", self.core.time_s, type(exc).__name__, exc,
                      exc_info=True)
            return 1
        finally:
            self.close()

    def _loop(self) -> None:
        sock, core, planes = self.sock, self.core, self._planes
        next_publish_s = [0.0] * len(planes)
        while not self.stop_requested:
            try:
                data, peer = sock.recvfrom(MAX_DATAGRAM_BYTES)
            except TimeoutError:
                continue
            try:
                packet = parse_servo_packet(data)
            except PacketError as exc:
                self._count_bad(exc)
                continue
            restarts = core.restarts
            reply = core.answer(packet)
            try:
                sock.sendto(reply, peer)
            except OSError:
                self.socket_errors += 1
            self.answered += 1
            self._note(peer, packet.frame_rate_hz)
            if core.restarts != restarts:
                log.info("ArduPilot restarted (its frame count went back): the plant starts over")
                next_publish_s = [0.0] * len(planes)
            self._last = (time.monotonic(), core.time_s)
            if core.restarts != restarts or self.answered == 1:
                self._first = self._last
            truth = None
            for i, (plane, period_s) in enumerate(planes):
                if core.time_s >= next_publish_s[i]:
                    truth = truth or core.truth()
                    plane.publish_truth(truth)
                    next_publish_s[i] = (core.time_s // period_s + 1.0) * period_s

    def _note(self, peer: Address, rate_hz: int) -> None:
        """Log a new ArduPilot (address)."""
        if peer != self.peer:
            log.info("ArduPilot at %s: %d Hz frames, %s vertical thrusters on SERVO%s", format_endpoint(peer),
                     rate_hz, self.options.frame.name, "/".join(str(c + 1) for c in self.options.frame.channels))
            self.peer = peer

    def _count_bad(self, exc: PacketError) -> None:
        self.bad += 1
        now = time.monotonic()
        if now >= self._next_bad_report:
            log.warning("datagrams that are no servo packet dropped so far: %d (the last: %s)", self.bad, exc)
            self._next_bad_report = now + BAD_REPORT_S

    def summary_line(self) -> str:
        """How the run went, logged at exit: frames answered, physics time, the speed ArduPilot kept (physics over
        wall time from the first packet of its last run to the last packet)."""
        (wall0, t0), (wall1, t1) = self._first, self._last
        rate = f"{(t1 - t0) / (wall1 - wall0):.1f}x" if wall1 > wall0 else "-"
        core = self.core
        return (f"stopped at t={core.time_s:.3f} s physics time, {self.answered} servo packets answered "
                f"({core.repeats} resent, {core.restarts} restarts), real-time factor {rate}; "
                f"{self.bad} bad datagrams dropped, socket errors {self.socket_errors}")

    def close(self) -> None:
        """Publish what is queued, then release the planes and the socket (idempotent)."""
        if self.zenoh is not None:
            self.zenoh.close()
        if self.foxglove is not None:
            self.foxglove.close()
        self.sock.close()
