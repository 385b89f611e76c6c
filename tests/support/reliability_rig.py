"""What the reliability tests and their bench runs share: hostile MAVLink datagrams built with pymavlink,
a dive whose arrival is measured in simulated time, and a flooding sender on its own socket."""

from __future__ import annotations

import math
import random
import re
import socket
import threading
import time
from dataclasses import dataclass

from tests.support.ground_station import Gcs
from tests.support.ground_station import mavlink2 as M

NAN, INF = math.nan, math.inf
_UNKNOWN_MSGID = (0x7F, 0xFF, 0xFE)  # bytes 7-9 of a MAVLink 2 frame: a message id no dialect defines


def hostile_templates(sysid: int) -> list:
    """Valid messages with values the vehicle must refuse or ignore: non-finite or huge numbers, another
    target system, unknown enums and commands, type masks it does not take. None may change its state."""
    other = (sysid % 250) + 1
    goal = M.MAVLink_set_position_target_global_int_message
    local = M.MAVLink_set_position_target_local_ned_message
    cmd = M.MAVLink_command_long_message
    only_z = 0b0000_1111_1111_1011
    return [
        goal(0, sysid, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, only_z, 0, 0, NAN, 0, 0, 0, 0, 0, 0, 0, 0),
        goal(0, sysid, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, only_z, 0, 0, -INF, 0, 0, 0, 0, 0, 0, 0, 0),
        goal(0, sysid, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, only_z, 0, 0, -1e30, 0, 0, 0, 0, 0, 0, 0, 0),
        goal(0, other, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, only_z, 0, 0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0),
        goal(0, sysid, 1, 77, only_z, 0, 0, -2.0, 0, 0, 0, 0, 0, 0, 0, 0),                 # unknown frame
        goal(0, sysid, 1, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0, 0, 0, -2.0, 0, 0, 0, 1, 1, 1, 0, 0),  # accel
        local(0, sysid, 1, M.MAV_FRAME_LOCAL_NED, 0b0000_1111_1111_1011, 0, 0, NAN, 0, 0, 0, 0, 0, 0, 0, 0),
        cmd(sysid, 1, M.MAV_CMD_DO_REPOSITION, 0, -1, 0, 0, 0, 0, 0, NAN),
        cmd(sysid, 1, M.MAV_CMD_DO_SET_MODE, 0, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 200, 0, 0, 0, 0, 0),
        cmd(sysid, 1, 64999, 0, INF, NAN, 0, 0, 0, 0, 0),                                  # unknown command
        cmd(other, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0),         # another system's
        M.MAVLink_set_mode_message(sysid, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 200),
        M.MAVLink_set_mode_message(other, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 9),
        M.MAVLink_param_set_message(sysid, 1, b"SMC_LAMBDA", NAN, M.MAV_PARAM_TYPE_REAL32),
        M.MAVLink_param_set_message(sysid, 1, b"SMC_LAMBDA", INF, M.MAV_PARAM_TYPE_REAL32),
        M.MAVLink_param_set_message(sysid, 1, b"SMC_LAMBDA", 3.4e38, M.MAV_PARAM_TYPE_REAL32),
        M.MAVLink_param_set_message(sysid, 1, b"NO_SUCH_PARAM", 1.0, M.MAV_PARAM_TYPE_REAL32),
        M.MAVLink_param_set_message(other, 1, b"SMC_LAMBDA", 9.0, M.MAV_PARAM_TYPE_REAL32),
        M.MAVLink_mission_count_message(other, 1, 5, 0),
        M.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3),
    ]


def hostile_datagrams(rng: random.Random, n: int, sysid: int = 1) -> list[bytes]:
    """n datagrams: random bytes; MAVLink 1 and 2 frames truncated, bit-flipped, with a wrong length or an
    unknown message id; several frames in one datagram; and whole valid frames of hostile_templates."""
    mav = M.MAVLink(None, srcSystem=200, srcComponent=1)
    templates = hostile_templates(sysid)

    def frame() -> bytearray:
        mav.seq = (mav.seq + 1) % 256
        return bytearray(rng.choice(templates).pack(mav, force_mavlink1=rng.random() < 0.3))

    out = []
    for i in range(n):
        kind, f = i % 7, frame()
        if kind == 0:
            out.append(rng.randbytes(rng.randint(1, 300)))
        elif kind == 1:
            out.append(bytes(f[:rng.randint(1, len(f) - 1)]))
        elif kind == 2:
            f[rng.randrange(len(f))] ^= 1 << rng.randrange(8)
            out.append(bytes(f))
        elif kind == 3:
            f[1] = rng.randrange(256)
            out.append(bytes(f))
        elif kind == 4 and f[0] == M.PROTOCOL_MARKER_V2:
            f[7:10] = bytes(_UNKNOWN_MSGID)
            out.append(bytes(f))
        elif kind == 5:
            out.append(bytes(f + frame()[:5] + frame()))
        else:
            out.append(bytes(f))
    return out


class Flood(threading.Thread):
    """Sends datagrams to address from its own socket, rate_hz at most, until they run out or stop()."""

    def __init__(self, address: tuple[str, int], datagrams: list[bytes], rate_hz: float) -> None:
        super().__init__(daemon=True)
        self.address, self.datagrams, self.period_s = address, datagrams, 1.0 / rate_hz
        self.sent = 0
        self._halt = threading.Event()

    def run(self) -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            start = time.monotonic()
            for i, datagram in enumerate(self.datagrams):
                if self._halt.is_set():
                    return
                if i % 64 == 0 and (ahead := start + i * self.period_s - time.monotonic()) > 0:
                    time.sleep(ahead)
                try:
                    sock.sendto(datagram, self.address)
                    self.sent += 1
                except OSError:
                    pass

    def stop(self) -> None:
        self._halt.set()
        self.join(5.0)


def udp_address(endpoint: str) -> tuple[str, int]:
    """('127.0.0.1', port) of a 'udp:HOST:PORT' ready-line endpoint."""
    host, port = endpoint.removeprefix("udp:").rsplit(":", 1)
    return host, int(port)


@dataclass(frozen=True)
class Dive:
    """One dive in the vehicle's simulated time (s), from GLOBAL_POSITION_INT: when the depth first moved 5 mm
    from where it was, when it came within 2 cm of the goal, and the deepest point on the way (m). Timed by
    the vehicle's own clock, so neither the goal's nor the reports' queueing on a busy link shows in it."""

    departed_s: float
    arrived_s: float
    deepest_m: float

    @property
    def duration_s(self) -> float:
        return self.arrived_s - self.departed_s


def fly(gcs: Gcs, depth_m: float, timeout_s: float, moved_m: float = 0.005, within_m: float = 0.02,
        start_m: float | None = None) -> Dive:
    """Follow the dive to depth_m (goal already sent) from start_m (m; None: the first depth reported) until it
    arrives; AssertionError after timeout_s (wall). A dive known to start at rest at start_m is timed from its
    true departure, however long the goal was sent before."""
    deadline, start, departed, deepest = time.monotonic() + timeout_s, start_m, None, 0.0
    while time.monotonic() < deadline:
        m = gcs.wait("GLOBAL_POSITION_INT", timeout=timeout_s)
        depth, t = -m.relative_alt / 1000.0, m.time_boot_ms / 1000.0
        start = depth if start is None else start
        deepest = max(deepest, depth)
        if departed is None and abs(depth - start) > moved_m:
            departed = t
        if departed is not None and abs(depth - depth_m) < within_m:
            return Dive(departed, t, deepest)
    raise AssertionError(f"no arrival at {depth_m} m within {timeout_s} s")


def exit_drops(lines) -> dict[str, int]:
    """The reason=count pairs of the exit summary's 'bad frames dropped N (...)'."""
    for line in reversed(list(lines)):
        m = re.search(r"bad frames dropped (\d+) \(([^)]*)\)", line)
        if m:
            return {k: int(v) for k, v in re.findall(r"(\w+)=(\d+)", m.group(2))}
    raise AssertionError(f"no drop summary in the output; its last lines: {list(lines)[-3:]}")
