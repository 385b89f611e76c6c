"""Test rig: a real `uvsitl physics` and a real ArduSub SITL binary (env ARDUSUB_BIN) flying it, on loopback, and
the flight the tests judge: a GUIDED dive then an ALT_HOLD hold, measured on the plant's truth from Zenoh.

The binary's defaults are ArduPilot's own for the frame (from ARDUSUB_DEFAULTS, else the default_params/ folder
beside the binary) followed by the shipped config/ardupilot/uvsitl-json.parm, as docs/ardupilot.md's recipe has
them. Each ArduSub runs in its own directory (its eeprom.bin and logs; a temporary one, or beside the MCAP of a
fly_guided_trace, whose dataflash log times GUIDED's entry and goal) on an instance whose TCP and UDP ports are
free, its SERIAL0 sent to a pymavlink ground station over UDP.
"""

from __future__ import annotations

import itertools
import json
import os
import queue
import random
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections import deque
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from pymavlink import DFReader, mavutil

from gcs_tools.client.metrics import settled_at
from gcs_tools.simulator.launcher import (COMPILING_PREFIX, FIRST_COMPILE_TIMEOUT_S, READY_PREFIX, parse_ready_line,
                                         stop_child)
from tests.support.paths import ROOT
from tests.support.loopback import free_port
from tests.support.ground_station import ALT_HOLD, GUIDED, Gcs, mavlink2
from tests.support.zenoh_peers import Collector, peer_session, subscribe

PARM = ROOT / "config" / "ardupilot" / "uvsitl-json.parm"
FRAME_DEFAULTS = {"vectored": "sub.parm", "vectored_6dof": "sub-6dof.parm"}  # ArduPilot's Tools/autotest/default_params
HOME = "33.810313,-118.393867,0,0"  # ArduSub autotest's home, at altitude 0: the surface
LOG_CLOCK_SPAN_S = 0.3  # s: how far apart ArduSub's log clock and the physics' are looked for
LOG_DEPTH_RMS_M = 0.005  # m: its SIM2 depth on the truth at the best offset (0.35-0.6 mm measured, -7.5 ms)
READY_TIMEOUT_S = 60.0
TRUTH_KEY = "uvsitl/1/truth"  # ArduSub's default SYSID_THISMAV 1
ARRIVAL_TOLERANCE_M = 0.1


def ardusub_binary() -> Path:
    """The ArduSub SITL binary ARDUSUB_BIN names; the test is skipped, saying why, without one."""
    path = os.environ.get("ARDUSUB_BIN")
    if not path:
        pytest.skip("ARDUSUB_BIN is not set: no ArduSub SITL binary to fly beside uvsitl (make test sets it to "
                    "../shared/ardupilot/ardusub when that exists; to build one: docs/ardupilot.md)")
    if not os.access(path, os.X_OK):
        pytest.skip(f"ARDUSUB_BIN={path} is not an executable file")
    return Path(path)


def frame_defaults(binary: Path, frame: str) -> Path:
    """ArduPilot's default parameters for the frame: in ARDUSUB_DEFAULTS (a directory), else beside the binary."""
    folder = Path(os.environ.get("ARDUSUB_DEFAULTS") or binary.parent / "default_params")
    path = folder / FRAME_DEFAULTS[frame]
    if not path.is_file():
        pytest.skip(f"{path}: no ArduPilot default parameters for {frame} (set ARDUSUB_DEFAULTS to the folder "
                    "of sub.parm and sub-6dof.parm, ArduPilot's Tools/autotest/default_params)")
    return path


def _free(kind: int, port: int) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("0.0.0.0", port))
        except OSError:
            return False
    return True


def free_instance() -> int:
    """An ArduPilot SITL instance (-I) whose own ports are free: TCP 5760-5763 and UDP 5501 (RC in) and 9005
    (IRLock), each + 10 I."""
    for _ in range(200):
        i = random.randrange(100, 5000)
        if all(_free(socket.SOCK_STREAM, 5760 + d + 10 * i) for d in range(4)) and \
                all(_free(socket.SOCK_DGRAM, p + 10 * i) for p in (5501, 9005)):
            return i
    raise RuntimeError("no ArduPilot SITL instance with free ports found")


class Lines:
    """A child's output lines, read by a thread: the last ones kept for error messages, all queued."""

    def __init__(self, stream) -> None:
        self.tail: deque[str] = deque(maxlen=60)
        self.queue: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream) -> None:
        for raw in stream:
            line = raw.rstrip("\n")
            self.tail.append(line)
            self.queue.put(line)
        self.queue.put(None)

    def text(self) -> str:
        return " | ".join(self.tail)


@contextmanager
def physics(*args: str, env: dict[str, str] | None = None) -> Iterator[tuple[dict[str, str], Lines]]:
    """A running `uvsitl physics` on a free UDP port, Zenoh on a free loopback port (env added to this process's
    environment): its ready line's fields and its output. Stopped with SIGINT afterwards, its clean exit (code
    0) asserted when the block passed."""
    argv = [sys.executable, "-m", "uvsitl.cli", "physics", "--ardupilot-json", "127.0.0.1:0",
            "--zenoh-listen", "tcp/127.0.0.1:0", *args]
    proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=dict(os.environ, PYTHONUNBUFFERED="1", **(env or {})),
                            start_new_session=True)
    lines = Lines(proc.stdout)
    try:
        wait_s, began_s = READY_TIMEOUT_S, time.monotonic()
        while True:
            line = lines.queue.get(timeout=max(0.0, began_s + wait_s - time.monotonic()))
            assert line is not None, f"uvsitl physics exited ({proc.wait()}) before it was ready: {lines.text()}"
            if line.startswith(READY_PREFIX):
                break
            if line.startswith(COMPILING_PREFIX):  # a first run compiles its kernels: tens of seconds
                wait_s, began_s = FIRST_COMPILE_TIMEOUT_S, time.monotonic()
        yield parse_ready_line(line), lines
    except BaseException:
        stop_child(proc)
        raise
    code = stop_child(proc)
    assert code == 0, f"uvsitl physics exited with code {code}: {lines.text()}"


@contextmanager
def _workdir(path: Path | None) -> Iterator[str]:
    """path, made if need be, or a temporary directory removed afterwards."""
    if path is None:
        with tempfile.TemporaryDirectory(prefix="ardusub-") as scratch:
            yield scratch
    else:
        path.mkdir(parents=True, exist_ok=True)
        yield str(path)


@contextmanager
def ardusub(json_port: int, gcs_port: int, frame: str = "vectored", speedup: float = 10.0,
            workdir: Path | None = None) -> Iterator[Lines]:
    """The ArduSub binary flying the physics on json_port (--model JSON), its MAVLink sent to 127.0.0.1:gcs_port,
    in workdir (its eeprom.bin and logs/; None: a temporary directory); its output lines. Stopped (SIGINT, harder
    if need be) afterwards."""
    binary = ardusub_binary()
    defaults = f"{frame_defaults(binary, frame)},{PARM}"
    with _workdir(workdir) as scratch:
        argv = [str(binary), "--model", "JSON:127.0.0.1", "--speedup", f"{speedup:g}",
                "--serial0", f"udpclient:127.0.0.1:{gcs_port}", "-I", str(free_instance()),
                "--sim-port-out", str(json_port), "--sim-port-in", str(free_port(socket.SOCK_DGRAM)),
                "--defaults", defaults, "--home", HOME]
        proc = subprocess.Popen(argv, cwd=scratch, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)
        lines = Lines(proc.stdout)
        try:
            yield lines
        finally:
            stop_child(proc)


def truth_samples(collector: Collector, gcs: Gcs, predicate=lambda samples: True, timeout_s: float = 10.0,
                  what: str = "truth on Zenoh", positions: list | None = None) -> list[dict]:
    """The truth received so far once predicate(it) holds, waited for timeout_s (wall) while the ground station
    reads what ArduSub sends (so an answer to its next command is not queued behind seconds of streams), its
    GLOBAL_POSITION_INTs kept in positions; AssertionError if it never holds."""
    deadline = time.monotonic() + timeout_s
    while True:
        got = collector.payloads(TRUTH_KEY)
        if got and predicate(got):
            return got
        if time.monotonic() > deadline:
            raise AssertionError(f"{what}: not within {timeout_s} s; last truth {got[-1] if got else None}")
        got = gcs.collect(0.05, ["GLOBAL_POSITION_INT"])
        if positions is not None:
            positions.extend(got)


def retry(action, timeout_s: float, what: str, gcs: Gcs):
    """action() until it raises no AssertionError: ArduSub refuses arming and GUIDED until its estimator is
    ready (a position needs GPS, tens of simulated seconds)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            return action()
        except AssertionError:
            if time.monotonic() > deadline:
                raise AssertionError(f"{what} refused for {timeout_s} s; ArduSub said {gcs.texts[-5:]}") from None
            time.sleep(0.5)


POSITION_ONLY = 0b1101_1111_1000  # SET_POSITION_TARGET type mask: no velocity, acceleration, yaw or yaw rate
POSITION_VELOCITY = 0b1101_1100_0000  # position and velocity (zero): ArduSub's GUIDED PosVel, the shaping of the PSC


def goto_depth(gcs: Gcs, depth_m: float, mask: int = POSITION_ONLY) -> None:
    """A GUIDED goal depth_m below the surface at the vehicle's own latitude and longitude
    (SET_POSITION_TARGET_GLOBAL_INT, frame 6, alt -depth): ArduSub takes the target's position whole. Position only,
    ArduSub flies it along AC_WPNav's S-curve; with a (zero) velocity too, straight through AC_PosControl's own
    shaping (guided_set_destination_posvel)."""
    here = gcs.wait("GLOBAL_POSITION_INT", lambda m: m.lat != 0)
    gcs.send(mavlink2.MAVLink_set_position_target_global_int_message(
        0, gcs.target, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mask, here.lat, here.lon, -depth_m,
        0, 0, 0, 0, 0, 0, 0, 0))


@dataclass(frozen=True)
class Flight:
    """A GUIDED dive from start_m (where the vehicle was when the goal was sent: a heavy one sinks while the
    estimator starts) to goal_m, then an ALT_HOLD hold, on the truth (physics seconds): travel_s from the goal sent
    until within ARRIVAL_TOLERANCE_M for good (None: never), final_error_m |truth - goal| when ALT_HOLD began;
    hold_mean_m, hold_rms_m (about the mean) and hold_spread_m (peak to peak) over hold_s from a second after
    it, and over it the mean of ArduSub's own depth (GLOBAL_POSITION_INT) less the truth at the same time;
    speed: physics seconds per wall second from the goal on (boot and the estimator's start left out); held: the
    truth samples over the hold as Zenoh brought them."""

    start_m: float
    goal_m: float
    travel_s: float | None
    final_error_m: float
    hold_s: float
    hold_mean_m: float
    hold_rms_m: float
    hold_spread_m: float
    estimate_offset_m: float
    speed: float
    last_truth: dict
    held: tuple[dict, ...]

    def __str__(self) -> str:
        travel = "never" if self.travel_s is None else f"{self.travel_s:.2f} s"
        return (f"GUIDED {self.start_m:.2f} -> {self.goal_m:g} m: within {100 * ARRIVAL_TOLERANCE_M:g} cm in "
                f"{travel}, {100 * self.final_error_m:.1f} cm off at the end; ALT_HOLD {self.hold_s:.1f} s at "
                f"{self.hold_mean_m:.3f} m, RMS {100 * self.hold_rms_m:.1f} cm, {100 * self.hold_spread_m:.1f} cm "
                f"peak to peak, ArduSub's depth {100 * self.estimate_offset_m:+.1f} cm from the truth; "
                f"lockstep at {self.speed:.1f}x real time")


@contextmanager
def armed_in_guided(physics_args: list[str], frame: str, speedup: float,
                    workdir: Path | None = None) -> Iterator[tuple[Collector, Gcs, Lines]]:
    """ArduSub on `uvsitl physics` (the frame, physics_args; ArduSub in workdir, ardusub's), armed and in GUIDED:
    the truth's subscription over Zenoh, the ground station and ArduSub's output lines."""
    with physics("--frame", frame, *physics_args) as (ready, _), \
            peer_session(connect=[ready["zenoh"]]) as session:
        truth = subscribe(session, TRUTH_KEY)
        json_port, gcs_port = int(ready["ardupilot_json"].rpartition(":")[2]), free_port(socket.SOCK_DGRAM)
        conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{gcs_port}", source_system=255, source_component=190)
        with ardusub(json_port, gcs_port, frame, speedup, workdir) as ardu, Gcs(conn) as gcs:
            for stream, rate_hz in ((mavlink2.MAV_DATA_STREAM_ALL, 0), (mavlink2.MAV_DATA_STREAM_POSITION, 4)):
                gcs.send(mavlink2.MAVLink_request_data_stream_message(gcs.target, 1, stream, rate_hz, 1))
            assert gcs.set_param("FS_PILOT_INPUT", 0) == 0  # a ground station without a joystick: no MANUAL_CONTROL
            gcs.patient()
            retry(gcs.arm, 60, "arming", gcs)
            retry(lambda: gcs.set_mode(GUIDED), 60, "GUIDED", gcs)
            yield truth, gcs, ardu


def there(samples: list[dict], goal_m: float) -> bool:
    """Every truth sample of the last two seconds within ARRIVAL_TOLERANCE_M of goal_m."""
    since_s = samples[-1]["time_s"] - 2.0
    recent = itertools.takewhile(lambda x: x["time_s"] > since_s, reversed(samples))  # the truth comes in time order
    return all(abs(x["depth_m"] - goal_m) < ARRIVAL_TOLERANCE_M for x in recent)


@dataclass(frozen=True)
class Trace:
    """The plant's truth every physics frame of a GUIDED dive and hold (MCAP /vehicle/truth), from GUIDED's entry
    on: time_s, depth_m, velocity_mps, thrust_n; sent_s when the goal was sent (as the ground station last saw the
    truth), entry_s and goal_s when ArduSub entered GUIDED and took the goal (guided_times); speed as Flight's."""

    sent_s: float
    entry_s: float
    goal_s: float
    time_s: np.ndarray
    depth_m: np.ndarray
    velocity_mps: np.ndarray
    thrust_n: np.ndarray
    speed: float


def recorded_truth(mcap_path: Path) -> list[dict]:
    """The truth `uvsitl physics --mcap` recorded (Foxglove's /vehicle/truth, JSON), read back with mcap's reader."""
    with open(mcap_path, "rb") as f:
        return [json.loads(message.data) for _, _, message in
                make_reader(f).iter_messages(topics=["/vehicle/truth"], log_time_order=False)]  # written in time order


def fly_guided_trace(physics_args: list[str], frame: str, goal_m: float, hold_s: float, speedup: float,
                     mcap_path: Path, mask: int = POSITION_VELOCITY) -> Trace:
    """ArduSub on `uvsitl physics` (physics_args), its truth of every frame recorded to mcap_path and its dataflash
    log beside it (ardusub/logs): armed, GUIDED to goal_m (type mask mask) and left there until hold_s (physics
    time) after it has been within ARRIVAL_TOLERANCE_M for two seconds."""
    workdir = mcap_path.parent / "ardusub"
    with armed_in_guided(["--mcap", str(mcap_path), "--set", "foxglove.rate_hz=400", *physics_args], frame,
                         speedup, workdir) as (truth, gcs, ardu):
        sent_s, sent_wall_s = truth_samples(truth, gcs)[-1]["time_s"], time.monotonic()
        goto_depth(gcs, goal_m, mask)
        arrived = truth_samples(truth, gcs, lambda s: s[-1]["time_s"] > sent_s + 2.0 and there(s, goal_m), 120,
                                f"GUIDED to {goal_m} m ({ardu.text()})")[-1]["time_s"]
        end_s = truth_samples(truth, gcs, lambda s: s[-1]["time_s"] >= arrived + hold_s, 120, "hold")[-1]["time_s"]
        speed = (end_s - sent_s) / (time.monotonic() - sent_wall_s)
    rows = recorded_truth(mcap_path)
    columns = {k: np.array([r[k] for r in rows]) for k in ("time_s", "depth_m", "velocity_mps", "thrust_n")}
    entry_s, goal_s = guided_times(max((workdir / "logs").glob("*.BIN")), columns["time_s"], columns["depth_m"],
                                   sent_s)
    kept = columns["time_s"] >= min(entry_s, sent_s)
    return Trace(sent_s, entry_s, goal_s, *(columns[k][kept] for k in ("time_s", "depth_m", "velocity_mps",
                                                                        "thrust_n")), speed)


def guided_times(log: Path, time_s: np.ndarray, depth_m: np.ndarray, sent_s: float) -> tuple[float, float]:
    """When ArduSub entered GUIDED (its dataflash log's MODE record) and took the goal (its first GUIP record), on
    the physics clock (time_s, the truth's, with its depth_m): the log's clock moved by the offset, in whole
    physics frames within LOG_CLOCK_SPAN_S, that lays the log's SIM2 depth best (least squares) on the truth over
    the 3 s from sent_s."""
    reader, sim, entry, goal = DFReader.DFReader_binary(str(log)), [], None, None
    while (m := reader.recv_match(type=["SIM2", "MODE", "GUIP"])) is not None:  # by the log's index of each type
        kind = m.get_type()
        if kind == "SIM2":
            sim.append((m.TimeUS * 1e-6, m.PD))
        elif kind == "MODE" and m.Mode == GUIDED and entry is None:
            entry = m.TimeUS * 1e-6
        elif kind == "GUIP" and goal is None:
            goal = m.TimeUS * 1e-6
    assert entry is not None and goal is not None, f"no GUIDED entry or goal in ArduSub's log {log}"
    log_t, log_depth = np.array(sim).T
    frame_s = float(np.median(np.diff(time_s)))
    window = np.linspace(sent_s, sent_s + 3.0, 600)
    truth = np.interp(window, time_s, depth_m)
    offsets = np.arange(-LOG_CLOCK_SPAN_S, LOG_CLOCK_SPAN_S + frame_s / 2, frame_s)
    squares = [np.mean((np.interp(window + o, log_t, log_depth) - truth) ** 2) for o in offsets]
    best = int(np.argmin(squares))
    offset, rms_m = offsets[best], float(np.sqrt(squares[best]))
    assert 0 < best < len(offsets) - 1 and rms_m < LOG_DEPTH_RMS_M, \
        f"ArduSub's log does not lie on the truth: {offset:+.4f} s off at best, {1000 * rms_m:.1f} mm RMS ({log})"
    return entry - offset, goal - offset


def fly_guided_then_hold(physics_args: list[str], frame: str, goal_m: float, hold_s: float,
                         speedup: float) -> Flight:
    """ArduSub on `uvsitl physics` (physics_args): armed, GUIDED to goal_m until there for two seconds, then
    ALT_HOLD for hold_s (physics time), all measured on the truth over Zenoh."""
    with armed_in_guided(physics_args, frame, speedup) as (truth, gcs, ardu):
        sent_s, sent_wall_s = truth_samples(truth, gcs)[-1]["time_s"], time.monotonic()
        goto_depth(gcs, goal_m)
        dive = truth_samples(truth, gcs, lambda s: s[-1]["time_s"] > sent_s + 2.0 and there(s, goal_m), 60,
                             f"GUIDED to {goal_m} m ({ardu.text()})")
        retry(lambda: gcs.set_mode(ALT_HOLD), 10, "ALT_HOLD", gcs)
        held_from_s = truth_samples(truth, gcs)[-1]["time_s"] + 1.0
        positions: list = []
        held = [x for x in truth_samples(truth, gcs, lambda s: s[-1]["time_s"] >= held_from_s + hold_s, 60,
                                         "hold", positions) if x["time_s"] >= held_from_s]
        speed = (held[-1]["time_s"] - sent_s) / (time.monotonic() - sent_wall_s)
    times = np.array([x["time_s"] for x in dive if x["time_s"] >= sent_s])
    depths = np.array([x["depth_m"] for x in dive if x["time_s"] >= sent_s])
    arrived_s = settled_at(times, depths, goal_m, ARRIVAL_TOLERANCE_M)
    hold = np.array([x["depth_m"] for x in held])
    held_times = np.array([x["time_s"] for x in held])
    estimates = [(m.time_boot_ms / 1000.0, -m.relative_alt / 1000.0) for m in positions
                 if held_times[0] <= m.time_boot_ms / 1000.0 <= held_times[-1]]
    offset_m = float(np.mean([depth - np.interp(t, held_times, hold) for t, depth in estimates]))
    return Flight(float(depths[0]), goal_m, None if arrived_s is None else arrived_s - sent_s,
                  abs(float(depths[-1]) - goal_m), held_times[-1] - held_times[0], float(hold.mean()), float(hold.std()), float(np.ptp(hold)),
                  offset_m, speed, held[-1], tuple(held))
