"""Ground stations that load the vehicle, and one dive flown under their load, shared by
tests/reliability/test_load.py and bench/load.py.

A LoadStation has its own pymavlink connection on its own 127.0.0.1 socket and system id; it sends a
heartbeat at 1 Hz and, at a steady rate, a round robin of requests the vehicle answers one for one
(PARAM_REQUEST_READ -> PARAM_VALUE, COMMAND_LONG MAV_CMD_REQUEST_MESSAGE -> COMMAND_ACK, TIMESYNC -> TIMESYNC),
and counts the answers and the vehicle's streams while it sends. fly_dive() runs one `uvsitl run`, a separate
measuring client that flies one GUIDED dive, and the stations hammering the vehicle meanwhile.
"""

from __future__ import annotations

import threading
import time
from collections import Counter, deque
from dataclasses import dataclass, field
from pathlib import Path

from firmware_sim.control.planner import plan
from gcs_tools.client.link import open_link
from tests.support.ground_station import GUIDED, Gcs, running
from tests.support.ground_station import mavlink2 as M
from uvsitl.config import load_config

PARAM_NAMES = ("SMC_LAMBDA", "VEH_A", "FS_GCS_ENABLE")  # read, never set, so every PARAM_VALUE is an answer
REQUESTS = ("param", "command", "timesync")
STREAMS = ("HEARTBEAT", "GLOBAL_POSITION_INT")  # the streams whose delivered rate is checked
TRACKING_HZ = 20.0  # NAV_CONTROLLER_OUTPUT rate (simulated Hz) the measuring client asks for
MEASURER_SYSID = 255  # SYSID_MYGCS: its heartbeats hold off the GCS failsafe; the stations' do not


def udp_drops(port: int) -> int:
    """Datagrams the kernel dropped at the IPv4 UDP socket bound to port because its receive buffer was
    full (the last column of /proc/net/udp); on loopback that is the only way a datagram is lost."""
    total = 0
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        fields = line.split()
        if int(fields[1].rsplit(":", 1)[1], 16) == port:
            total += int(fields[-1])
    return total


def percentile(values: list[float], q: float) -> float:
    """The q-th percentile (nearest rank) of values; nan when there are none."""
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q / 100.0 * len(ordered) + 0.5) - 1))]


@dataclass
class Tally:
    """What one station sent and got back. sent/answered count by REQUESTS kind; streams count the vehicle's
    STREAMS while the station was sending, over sim_span_s simulated seconds (from the SYSTEM_TIME it got)."""

    sysid: int
    sent: Counter = field(default_factory=Counter)
    answered: Counter = field(default_factory=Counter)
    foreign: int = 0  # answers addressed to another system: a reply sent down the wrong link
    ack_latency_s: list[float] = field(default_factory=list)  # COMMAND_LONG -> its COMMAND_ACK (wall)
    timesync_rtt_s: list[float] = field(default_factory=list)
    streams: Counter = field(default_factory=Counter)
    sim_span_s: float = 0.0
    kernel_drops: int = 0  # datagrams the kernel dropped at this station's socket (its buffer was full)

    def delivered(self, kind: str, nominal_hz: float) -> float:
        """Fraction of the nominal count of stream kind that arrived while the station was sending."""
        return self.streams[kind] / (nominal_hz * self.sim_span_s) if self.sim_span_s > 0 else 0.0


class LoadStation:
    """One loading ground station: a sender thread (heartbeat at 1 Hz wall plus rate_hz requests a wall
    second, for at most max_s) and a receiver thread that matches the answers."""

    def __init__(self, url: str, target: int, sysid: int, rate_hz: float, max_s: float) -> None:
        self.conn = open_link(url, sysid, 190)
        self.port = self.conn.port.getsockname()[1]
        self.target, self.rate_hz, self.max_s = target, rate_hz, max_s
        self.tally = Tally(sysid)
        self._acks: deque[float] = deque()  # send times of unanswered commands, oldest first
        self._syncs: dict[int, int] = {}  # ts1 of unanswered TIMESYNCs -> send time (ns)
        self._first_ms: int | None = None  # first and last SYSTEM_TIME.time_boot_ms while sending
        self._last_ms: int | None = None
        self._sending = threading.Event()
        self._halt = threading.Event()
        self._closing = threading.Event()
        self._sender = threading.Thread(target=self._send_all, daemon=True)
        self._receiver = threading.Thread(target=self._receive_all, daemon=True)

    def start(self) -> LoadStation:
        self._receiver.start()
        self._sending.set()
        self._sender.start()
        return self

    def _send_all(self) -> None:
        period_s, mav, heartbeat = 1.0 / self.rate_hz, self.conn.mav, Gcs._heartbeat()
        start = next_beat = time.monotonic()
        i = 0
        while not self._halt.is_set() and (now := time.monotonic()) < start + self.max_s:
            if now >= next_beat:
                mav.send(heartbeat)
                next_beat += 1.0
            due = start + i * period_s
            if due > now:
                time.sleep(min(due - now, next_beat - now))
                continue
            self._request(REQUESTS[i % len(REQUESTS)], i // len(REQUESTS))
            i += 1
        self._sending.clear()

    def _request(self, kind: str, n: int) -> None:
        target, mav = self.target, self.conn.mav
        if kind == "param":
            mav.send(M.MAVLink_param_request_read_message(target, 1, PARAM_NAMES[n % len(PARAM_NAMES)].encode(), -1))
        elif kind == "command":
            self._acks.append(time.monotonic())  # before sending, so the receiver always finds it
            mav.send(M.MAVLink_command_long_message(target, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                                    M.MAVLINK_MSG_ID_SYSTEM_TIME, 0, 0, 0, 0, 0, 0))
        else:
            ts1 = time.monotonic_ns()
            self._syncs[ts1] = ts1
            mav.send(M.MAVLink_timesync_message(0, ts1))
        self.tally.sent[kind] += 1

    def _receive_all(self) -> None:
        t, conn = self.tally, self.conn
        while not self._closing.is_set():
            msg = conn.recv_match(blocking=True, timeout=0.1)
            if msg is None or msg.get_srcSystem() != self.target:
                continue
            kind = msg.get_type()
            if kind == "COMMAND_ACK" and msg.command == M.MAV_CMD_REQUEST_MESSAGE:
                if msg.target_system != t.sysid:
                    t.foreign += 1
                    continue
                t.answered["command"] += 1
                if self._acks:  # replies on one link keep their order: the oldest command is the one answered
                    t.ack_latency_s.append(time.monotonic() - self._acks.popleft())
            elif kind == "PARAM_VALUE" and msg.param_id in PARAM_NAMES:
                t.answered["param"] += 1
            elif kind == "TIMESYNC" and self._syncs.pop(msg.ts1, None) is not None:
                t.answered["timesync"] += 1
                t.timesync_rtt_s.append((time.monotonic_ns() - msg.ts1) * 1e-9)
            if self._sending.is_set():
                t.streams[kind] += 1
                if kind == "SYSTEM_TIME":
                    self._last_ms = msg.time_boot_ms
                    if self._first_ms is None:
                        self._first_ms = msg.time_boot_ms

    def halt(self) -> None:
        """Stop sending (answers still in flight are still received)."""
        self._halt.set()
        self._sender.join(5.0)

    def close(self) -> Tally:
        """Stop sending and receiving, close the socket; the tally."""
        self.halt()
        self._closing.set()
        self._receiver.join(5.0)
        self.tally.kernel_drops = udp_drops(self.port)
        self.conn.close()
        if self._first_ms is not None:
            self.tally.sim_span_s = (self._last_ms - self._first_ms) / 1000.0
        return self.tally


@dataclass
class DiveRun:
    """One dive under (or without) load: tracking error, arrival, the vehicle's nominal stream rates, what
    each station tallied, the datagrams the kernel dropped at the vehicle's socket, and the SITL's output and
    exit figures (SitlProcess.figures)."""

    tracking_error_m: float  # max |NAV_CONTROLLER_OUTPUT.alt_error| = max |depth - reference| during the dive
    final_depth_m: float
    nominal_hz: dict[str, float]
    stations: list[Tally]
    vehicle_drops: int
    output: list[str]
    figures: dict | None


def stop_stations(loads: list[LoadStation], gcs: Gcs, grace_s: float = 1.0) -> list[Tally]:
    """Halt every station at once, let the answers in flight arrive for grace_s (wall; the measuring client
    keeps reading meanwhile), then close them; their tallies."""
    for station in loads:
        station.halt()
    if loads:
        gcs.collect(grace_s)
    return [station.close() for station in loads]


def _nominal_hz(gcs: Gcs, name: str) -> float:
    """The vehicle's current rate (simulated Hz) of stream name, from MAV_CMD_GET_MESSAGE_INTERVAL."""
    msg_id = getattr(M, f"MAVLINK_MSG_ID_{name}")
    ack = gcs.command(M.MAV_CMD_GET_MESSAGE_INTERVAL, msg_id)
    assert ack.result == M.MAV_RESULT_ACCEPTED, ack
    return 1e6 / gcs.wait("MESSAGE_INTERVAL", lambda m: m.message_id == msg_id).interval_us


def fly_dive(depth_m: float, speedup: float, stations: int = 0, rate_hz: float = 100.0, first_sysid: int = 240,
             lead_s: float = 1.0, settle_s: float = 1.0) -> DiveRun:
    """A GUIDED dive from the surface to depth_m flown by a measuring client (sysid 255) on a fresh `uvsitl
    run` at speedup, while `stations` LoadStations (sysids first_sysid...) send rate_hz requests a second
    each, from lead_s (wall) before the goal until settle_s (simulated) after the plan's end."""
    config = load_config()
    planned_s = plan(0.0, 0.0, depth_m, config.vehicle(), config.thrust(), config.planner()).t_end
    with running(speedup=speedup) as sitl:
        gcs = Gcs(open_link(sitl.mavlink_url, MEASURER_SYSID, 190))
        loads: list[LoadStation] = []
        try:
            gcs.patient()
            nominal = {name: _nominal_hz(gcs, name) for name in STREAMS}
            ack = gcs.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, 1e6 / TRACKING_HZ)
            assert ack.result == M.MAV_RESULT_ACCEPTED, ack
            gcs.arm()
            gcs.set_mode(GUIDED)
            max_s = lead_s + (planned_s + settle_s) / speedup + 30.0  # a bound only: stop_stations() ends them first
            loads = [LoadStation(sitl.mavlink_url, gcs.target, first_sysid + i, rate_hz, max_s).start()
                     for i in range(stations)]
            gcs.collect(lead_s)
            t0_s = gcs.wait("GLOBAL_POSITION_INT").time_boot_ms / 1000.0
            gcs.goto_depth(depth_m)
            worst, depth = 0.0, 0.0
            while True:
                m = gcs.wait(["NAV_CONTROLLER_OUTPUT", "GLOBAL_POSITION_INT"], timeout=10.0)
                if m.get_type() == "NAV_CONTROLLER_OUTPUT":
                    worst = max(worst, abs(m.alt_error))
                else:
                    depth = -m.relative_alt / 1000.0
                    if m.time_boot_ms / 1000.0 >= t0_s + planned_s + settle_s:
                        break
        finally:
            tallies = stop_stations(loads, gcs)
            gcs.close()
        vehicle_drops = udp_drops(int(sitl.ready["mavlink"].rsplit(":", 1)[1]))
    return DiveRun(worst, depth, nominal, tallies, vehicle_drops, list(sitl.output), sitl.figures)
