"""What the SITL benchmarks share: a real `uvsitl run` on loopback, a raw pymavlink ground station that
timestamps every message as it arrives, and the figures of the run's closing summary.
"""

from __future__ import annotations

import os
import queue
import threading
import time
from collections.abc import Callable

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from gcs_tools.client.link import open_link  # noqa: E402
from gcs_tools.simulator.launcher import SitlProcess  # noqa: E402

GUIDED = 4


def sitl(speedup: str, duration_s: float | None = None, settings: tuple[str, ...] = ()) -> SitlProcess:
    """A loopback `uvsitl run` (no stream target but the ground stations that talk to it, no Zenoh);
    settings are extra `--set section.key=value` overrides."""
    extra = ["--speedup", speedup] + ([] if duration_s is None else ["--duration", f"{duration_s:g}"])
    extra += [arg for setting in settings for arg in ("--set", setting)]
    return SitlProcess(args=extra, speedup=1.0, ready_timeout_s=60.0)


def summary_of(figures: dict | None) -> dict:
    """The flat figures the benchmarks report from a run's --summary-json document (SitlProcess.figures):
    simulated time, real-time factor and, when paced, tick lateness."""
    if figures is None:
        raise RuntimeError("the SITL left no summary of its run (killed before its exit?)")
    out = {"simulated_s": figures["simulated_s"], "real_time_factor": figures["real_time_factor"]}
    late = figures["lateness"]
    if late:
        out |= {"lateness_p50_ms": late["p50_ms"], "lateness_p99_ms": late["p99_ms"], "lateness_max_ms": late["max_ms"],
                "deadline_misses": late["deadline_misses"], "ticks": late["ticks"], "re_anchored": late["re_anchored"]}
    return out


class Station:
    """A ground station (sysid 255) on udpout to the vehicle: heartbeats from one thread, and every
    message received by another, stamped with time.monotonic() on arrival."""

    def __init__(self, url: str, heartbeat_s: float = 0.1) -> None:
        self.conn = open_link(url, 255, 190)
        self.inbox: queue.Queue = queue.Queue()
        self.counts: dict[str, int] = {}
        self.armed_heartbeats = 0
        self._lock = threading.Lock()
        self._closing = threading.Event()
        self._threads = [threading.Thread(target=self._beat, args=(heartbeat_s,), daemon=True),
                         threading.Thread(target=self._receive, daemon=True)]
        for t in self._threads:
            t.start()
        self.target = self.wait("HEARTBEAT", timeout=30.0)[1].get_srcSystem()

    def send(self, msg) -> float:
        """Send msg; returns the monotonic time just before it left."""
        with self._lock:
            sent = time.monotonic()
            self.conn.mav.send(msg)
        return sent

    def _beat(self, period_s: float) -> None:
        beat = mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_GCS, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
                                                  mavlink2.MAV_STATE_ACTIVE, 3)
        while True:
            self.send(beat)
            if self._closing.wait(period_s):
                return

    def _receive(self) -> None:
        while not self._closing.is_set():
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is None:
                continue
            now = time.monotonic()
            kind = msg.get_type()
            self.counts[kind] = self.counts.get(kind, 0) + 1
            if kind == "HEARTBEAT" and msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED:
                self.armed_heartbeats += 1
            self.inbox.put((now, msg))

    def wait(self, kind: str, cond: Callable = lambda m: True, timeout: float = 10.0) -> tuple[float, object]:
        """(arrival time, message) of the next kind message for which cond holds; TimeoutError otherwise."""
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                at, msg = self.inbox.get(timeout=left)
            except queue.Empty:
                break
            if msg.get_type() == kind and cond(msg):
                return at, msg
        raise TimeoutError(f"no {kind} within {timeout:g} s")

    def drain(self) -> None:
        """Forget everything received so far."""
        while True:
            try:
                self.inbox.get_nowait()
            except queue.Empty:
                return

    def command(self, cmd: int, *params: float, timeout: float = 5.0) -> tuple[float, object]:
        """Send COMMAND_LONG; (seconds until its COMMAND_ACK arrived, the ack)."""
        p = [float(x) for x in params] + [0.0] * (7 - len(params))
        sent = self.send(mavlink2.MAVLink_command_long_message(self.target, 1, cmd, 0, *p))
        at, ack = self.wait("COMMAND_ACK", lambda m: m.command == cmd, timeout)
        return at - sent, ack

    def dive_to(self, depth_m: float) -> float:
        """A GUIDED depth goal as ArduSub flies it (SET_POSITION_TARGET_GLOBAL_INT at the vehicle's own lat/lon, its
        GLOBAL_POSITION_INT's, alt = -depth, the position used); send time."""
        mask = 0b0000_1101_1111_1000  # x, y, z used; velocity, acceleration, yaw and yaw rate ignored
        _, here = self.wait("GLOBAL_POSITION_INT", lambda m: True, 5.0)
        return self.send(mavlink2.MAVLink_set_position_target_global_int_message(
            0, self.target, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask, here.lat, here.lon, -depth_m, 0, 0, 0,
            0, 0, 0, 0, 0))

    def arm_guided(self) -> None:
        """Armed, in GUIDED: ready for depth goals."""
        self.command(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        self.command(mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)

    def close(self) -> None:
        self._closing.set()
        for t in self._threads:
            t.join(1.0)
        self.conn.close()
