"""`uvsitl fleet`: many vehicles in one process (or a few), each flying what `uvsitl run` flies, tick for tick; one
that fails is reported and the others fly on; SIGINT or SIGTERM stop them all with nothing lost (tlogs, MCAP
recordings, parameters and summaries whole)."""

from __future__ import annotations

import argparse
import itertools
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from pymavlink import mavutil

from gcs_tools.logs.foxglove_topics import STATE
from tests.support.ground_station import Gcs, mavlink2
from tests.support.whole_logs import mcap_messages, tlog_is_complete, tlog_messages
from uvsitl.cli import add_config_arguments
from uvsitl.cli import fleet as fleet_cli
from uvsitl.config import load_config
from uvsitl.fleet.host import EPOLL_RESOLUTION_S, GRID_PERIODS_SIM_S, START_LEAD_S, Host, phase_offset_sim_s
from uvsitl.sitl import params_file
from uvsitl.sitl.options import SitlOptions
from uvsitl.sitl.vehicle import Sitl
from uvsitl.world.timeline import tick_time_us

pytestmark = pytest.mark.sitl  # `uvsitl fleet` and `uvsitl run` processes of its own

M = mavlink2
UVSITL = [sys.executable, "-m", "uvsitl.cli"]
MOVING = ("--environment", "open-sea", "--set", "environment.current_n=20", "--set", "sensors.seed=7")  # waves, a
# current pushing it down and the sensors' noise: a vehicle that moves and whose readings are its seed's
GUST = {"SIM_CUR_GUST_N": 15.0, "SIM_CUR_GUST_T": 3.0}  # a fault from the parameters file: the ticks go by Python
START_TIMEOUT_S = 120.0


def frames(path: Path) -> list[tuple[str, int, int, dict]]:
    """Every frame of a tlog: its type, system id, sequence number and fields."""
    log = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    out = []
    while (msg := log.recv_match()) is not None:
        out.append((msg.get_type(), msg.get_srcSystem(), msg.get_seq(),
                    {k: v for k, v in msg.to_dict().items() if k != "mavpackettype"}))
    return out


class Fleet:
    """A `uvsitl fleet` child, its output lines read by a thread."""

    def __init__(self, args: list[str], env: dict | None = None, cwd: Path | None = None) -> None:
        self.proc = subprocess.Popen([*UVSITL, "fleet", *args], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, start_new_session=True,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1", **(env or {})}, cwd=cwd)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=lambda: self.lines.extend(line.rstrip() for line in self.proc.stdout),
                                        daemon=True)
        self._reader.start()

    def wait_line(self, predicate, timeout: float = START_TIMEOUT_S) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            found = next((line for line in list(self.lines) if predicate(line)), None)
            if found is not None:
                return found
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.05)
        raise AssertionError(f"no such line within {timeout} s; last: {self.lines[-8:]}")

    def ready(self) -> dict[int, dict[str, str]]:
        """Each vehicle's ready line fields, by system id, once the fleet is ready."""
        self.wait_line(lambda line: line.startswith("uvsitl fleet ready:"))
        return {int(f["sysid"]): f for f in (dict(item.partition("=")[::2] for item in line.split()[2:])
                                             for line in self.lines if line.startswith("uvsitl ready:"))}

    def stop(self, sig: int = signal.SIGINT, timeout: float = 60.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            return self.proc.wait(timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
            self._reader.join(5)


def run_alone(tmp_path: Path, args: list[str], params: dict | None) -> Path:
    """A `uvsitl run` of 10 simulated s with args and the stored params; its tlog."""
    folder = tmp_path / "alone"
    folder.mkdir()
    if params is not None:
        params_file.save(folder / "vehicle.params", params_file.Stored(params, []))
        args = [*args, "--params-file", str(folder / "vehicle.params")]
    out = subprocess.run([*UVSITL, "run", "--mavlink-listen", "udp:127.0.0.1:0", "--mavlink-out", "none", "--no-zenoh",
                          "--speedup", "20", "--duration", "10", "--tlog", str(folder / "run.tlog"), *args],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-800:]
    return folder / "run.tlog"


@pytest.mark.parametrize("params", [None, GUST], ids=["quiet ticks", "a stored fault"])
def test_a_fleet_vehicle_flies_the_frames_of_a_uvsitl_run_of_its_own_tick_for_tick(tmp_path, params):
    """The same options and seed: every frame the vehicle sends, SIM_STATE's plant truth among them, is the same
    in a fleet of two (its quiet ticks flown as compiled spans) as in `uvsitl run` (tick by tick when paced)."""
    alone = frames(run_alone(tmp_path, list(MOVING), params))
    tlogs, params_dir = tmp_path / "tlogs", tmp_path / "params"
    tlogs.mkdir()
    params_dir.mkdir()
    if params is not None:
        for sysid in (1, 2):
            params_file.save(params_dir / f"vehicle-{sysid}.params", params_file.Stored(params, []))
    out = subprocess.run([*UVSITL, "fleet", "--count", "2", "--no-zenoh", "--speedup", "20", "--duration", "10",
                          "--tlog-dir", str(tlogs), "--params-dir", str(params_dir), *MOVING],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-800:]
    in_fleet = frames(tlogs / "vehicle-1.tlog")
    states = [f for t, _, _, f in alone if t == "SIM_STATE"]
    assert len(states) == 101 and states[-1]["alt"] < -1.0  # a state a tenth of a second, 1 m and more deep
    assert len(in_fleet) == len(alone) and in_fleet == alone
    second = frames(tlogs / "vehicle-2.tlog")  # system id 2, the same seed: the same plant, its own frames
    assert {sysid for _, sysid, _, _ in second} == {2}
    assert [f for t, _, _, f in second if t == "SIM_STATE"] == states


def fly_then_stop(host: Host, after_s: float) -> tuple[float, dict[int, int]]:
    """Run host until a stop asked after_s wall s from now, then close it: when its loop returned (monotonic s)
    and the exit codes of the vehicles it stopped."""
    timer = threading.Timer(after_s, host.request_stop)
    timer.start()
    try:
        host.run()
        stopped_s = time.monotonic()
    finally:
        timer.cancel()
        codes = host.close()
    return stopped_s, codes


def moving_vehicle(hosted: bool) -> Sitl:
    """A vehicle of MOVING's configuration at speedup 40 for 4 simulated s, flown by a host or by its own run()."""
    config = load_config(None, ["environment.current_n=20", "sensors.seed=7"], None, "open-sea")
    options = SitlOptions(sysid=1, speedup=40.0, listen=("127.0.0.1", 0), outs=(), duration_s=4.0)
    return Sitl(config, options, hosted=hosted)


def hosted_vehicles(host: Host, speedups: list[float | None]) -> list[Sitl]:
    """Vehicles of the open-sea preset (seed 7) at speedups, added to host under keys 1, 2, ... (sysid = key)."""
    config = load_config(None, ["sensors.seed=7"], None, "open-sea")
    vehicles = [Sitl(config, SitlOptions(sysid=key, speedup=speedup, listen=("127.0.0.1", 0), outs=()), hosted=True)
                for key, speedup in enumerate(speedups, start=1)]
    for key, sitl in enumerate(vehicles, start=1):
        host.add(key, sitl)
    return vehicles


def test_a_hosted_vehicle_flies_its_quiet_ticks_compiled_when_paced_and_ends_at_its_duration():
    """Two vehicles on one host at speedup 40 for 4 simulated s: most ticks are flown compiled (the firmware's
    tick runs in Python for a few), each ends by itself at --duration, as run() would, with the same plant."""
    ended: dict[int, int] = {}
    host = Host(lambda key, sitl, code: (ended.__setitem__(key, code),
                                         host.request_stop() if len(ended) == 2 else None))
    vehicles, python_ticks = {}, {1: 0, 2: 0}
    for key in (1, 2):
        sitl = vehicles[key] = moving_vehicle(hosted=True)
        real_tick = sitl.autopilot.tick

        def counted(reading, real=real_tick, key=key):
            python_ticks[key] += 1
            return real(reading)

        sitl.autopilot.tick = counted
        host.add(key, sitl)
    fly_then_stop(host, 60.0)
    alone = moving_vehicle(hosted=False)
    assert alone.run() == 0
    assert ended == {1: 0, 2: 0}
    for sitl in vehicles.values():
        assert sitl.now_us == alone.now_us == 4_000_000
        assert (sitl.z_m, sitl.v_mps, *sitl.plant_state) == (alone.z_m, alone.v_mps, *alone.plant_state)
        assert sitl.pacer.stats.count == 4 * 400 + 1
    assert all(0 < n < (4 * 400 + 1) / 4 for n in python_ticks.values())


def test_a_hosted_vehicle_stopped_between_looks_has_flown_every_tick_the_wall_clock_reached():
    """The host looks only when a tick needs Python: a vehicle stopped between two looks is flown through the
    ticks due by then before it is closed, so its figures tell the simulated time `uvsitl run` would have reached."""
    host = Host(lambda key, sitl, code: host.request_stop())
    [sitl] = hosted_vehicles(host, [20.0])
    stopped_s, _ = fly_then_stop(host, 0.3)
    assert sitl.pacer.deadline(tick_time_us(sitl.k, sitl.autopilot_hz)) > stopped_s  # the next to fly was not due
    assert sitl.figures()["simulated_s"] == tick_time_us(sitl.k - 1, sitl.autopilot_hz) / 1e6 > 0


@pytest.mark.parametrize("count", [1, 2, 3, 16, 100, 255])
def test_vehicles_started_together_take_turns_on_every_grid_of_their_looks(count):
    """20 Hz publishing, 10 Hz tasks: on the 20 Hz grid the clocks are evenly apart, on the 10 Hz grid within half
    an even step of that, no two together; all start within 0.1 simulated s."""
    offsets = [phase_offset_sim_s(i, count) for i in range(count)]
    assert offsets[0] == 0.0 and max(offsets) < GRID_PERIODS_SIM_S[-1]
    for period in GRID_PERIODS_SIM_S:
        phases = sorted(offset % period for offset in offsets)
        gaps = [b - a for a, b in itertools.pairwise(phases)] + [phases[0] + period - phases[-1]]
        even = period / count
        assert min(gaps) > 1e-9
        if period == GRID_PERIODS_SIM_S[0]:
            assert max(gaps) - min(gaps) < 1e-9
        elif period == GRID_PERIODS_SIM_S[1]:
            assert 0.5 * even - 1e-9 <= min(gaps) and max(gaps) <= 1.5 * even + 1e-9


def test_the_vehicles_a_fleet_begins_with_fall_due_after_a_lead_each_at_its_phase_from_one_base():
    """run() reads the clock once: every vehicle's clock falls due START_LEAD_S a vehicle after it (the last is
    started before the first is due: a start takes ~0.08 ms) plus its phase offset, however long the starts before
    it took (read again each start, the phases of the last of 100 vehicles would drift by ~8 ms); an unpaced one
    starts at once."""
    now_s = time.monotonic()
    ticking = itertools.count()
    host = Host(lambda key, sitl, code: None, clock=lambda: now_s + 1e-3 * next(ticking))  # 1 ms a reading
    vehicles = hosted_vehicles(host, [1.0, 10.0, None, 1.0])
    host.request_stop()  # run() starts the clocks, then returns at once
    host.run()
    host.close()
    base_s = vehicles[0].pacer.deadline(0)
    assert base_s >= now_s + START_LEAD_S * len(vehicles)
    for i, speedup in ((1, 10.0), (3, 1.0)):
        assert vehicles[i].pacer.deadline(0) - base_s == pytest.approx(phase_offset_sim_s(i, 4) / speedup, abs=1e-9)
    assert vehicles[2].pacer.speedup is None


@pytest.mark.parametrize("busy_wait", [False, True])
def test_a_busy_waiting_host_never_sleeps_through_its_short_waits_and_flies_as_a_sleeping_one(monkeypatch, busy_wait):
    """Three vehicles at speedup 60 fall due every ~0.55 ms of wall time, each gap between looks under 1 ms: a host
    sleeps through such gaps, one that busy-waits never does (it polls its links until the next look is due);
    either serves what a watched channel brings while it waits and flies every vehicle through the ticks due when
    it stops."""
    naps: list[float] = []
    sleep = time.sleep
    monkeypatch.setattr(time, "sleep", lambda wait_s: (naps.append(wait_s), sleep(wait_s))[1])
    host = Host(lambda key, sitl, code: host.request_stop(), busy_wait=busy_wait)
    vehicles = hosted_vehicles(host, [60.0] * 3)
    channel, sender = socket.socketpair()
    heard: list[bytes] = []
    host.watch(channel, lambda: heard.append(channel.recv(64)))
    writer = threading.Timer(0.25, sender.send, (b"add",))
    writer.start()
    try:
        stopped_s, codes = fly_then_stop(host, 0.5)
    finally:
        writer.cancel()
        channel.close()
        sender.close()
    assert heard == [b"add"]
    assert codes == dict.fromkeys(range(1, 4), 0)
    for sitl in vehicles:
        last_flown_s = sitl.pacer.deadline(tick_time_us(sitl.k - 1, sitl.autopilot_hz))
        assert stopped_s - 0.1 < last_flown_s < stopped_s + 0.1
    short = [wait_s for wait_s in naps if wait_s < EPOLL_RESOLUTION_S]
    assert not short if busy_wait else short


def test_a_busy_waiting_host_of_a_sparse_fleet_sleeps_its_waits_to_their_ends(monkeypatch):
    """One vehicle at speedup 1 falls due every 100 ms: a busy-waiting host sleeps those waits, the selector's
    whole milliseconds and the end under 1 ms after them too, so a sparse fleet does not spin a core."""
    naps: list[float] = []
    sleep = time.sleep
    monkeypatch.setattr(time, "sleep", lambda wait_s: (naps.append(wait_s), sleep(wait_s))[1])
    host = Host(lambda key, sitl, code: host.request_stop(), busy_wait=True)
    spins: list[float] = []
    spin = host._spin
    host._spin = lambda wait_s: (spins.append(wait_s), spin(wait_s))[1]
    hosted_vehicles(host, [1.0])
    _, codes = fly_then_stop(host, 1.5)
    assert codes == {1: 0}
    assert len([wait_s for wait_s in naps if wait_s < EPOLL_RESOLUTION_S]) >= 5
    assert len(spins) <= 3  # the first wait after the clock starts is a gap between looks, as may be a few more


def test_a_fleet_busy_waits_by_default_only_where_each_process_has_a_cpu_to_spin(monkeypatch):
    """--busy-wait auto (the default) spins while the fleet's processes are fewer than the CPUs it may run on;
    on and off say so whatever the count; a spread fleet hands each process the whole fleet's answer."""
    monkeypatch.setattr(fleet_cli, "_usable_cpus", lambda: 2)
    parser = argparse.ArgumentParser()
    add_config_arguments(parser)
    fleet_cli.add_arguments(parser)

    def plan(*options: str) -> fleet_cli.Plan:
        return fleet_cli.plan_of(parser.parse_args(["--count", "4", "--no-zenoh", *options]))

    assert plan().busy_wait and plan("--busy-wait").busy_wait and plan("--busy-wait", "on").busy_wait
    assert not plan("--busy-wait", "off").busy_wait
    assert not plan("--processes", "2").busy_wait and plan("--processes", "2", "--busy-wait").busy_wait
    for options, given in ((["--processes", "2"], "off"), (["--processes", "2", "--busy-wait", "on"], "on")):
        args = parser.parse_args(["--count", "4", "--no-zenoh", *options])
        child = [fleet_cli._child_args(share, fleet_cli.plan_of(args), args) for share in ((1, 2), (3, 4))]
        assert [a[a.index("--busy-wait") + 1] for a in child] == [given, given]


def test_a_fleet_stops_every_vehicle_at_the_same_moment_however_long_one_takes_to_save():
    """Stopping the host flies every vehicle through the tick due then before any is saved: a first vehicle whose
    saving takes 0.2 s of wall time leaves the others at the stop, not flown on through it."""
    host = Host(lambda key, sitl, code: host.request_stop())
    vehicles = hosted_vehicles(host, [10.0, 10.0, 10.0])
    real_finish = vehicles[0].finish

    def slow_finish() -> None:
        time.sleep(0.2)
        real_finish()

    vehicles[0].finish = slow_finish
    stopped_s, codes = fly_then_stop(host, 0.5)
    assert codes == {1: 0, 2: 0, 3: 0}
    for sitl in vehicles:
        last_flown_s = sitl.pacer.deadline(tick_time_us(sitl.k - 1, sitl.autopilot_hz))
        assert stopped_s - 0.1 < last_flown_s < stopped_s + 0.1


def test_a_vehicle_whose_saving_fails_exits_1_and_the_others_are_saved_all_the_same():
    host = Host(lambda key, sitl, code: host.request_stop())
    vehicles = hosted_vehicles(host, [10.0, 10.0, 10.0])
    saved = []
    for sitl in vehicles:
        def finish(sitl: Sitl = sitl, real=sitl.finish) -> None:
            if sitl is vehicles[0]:
                raise OSError(28, "No space left on device")
            real()
            saved.append(sitl.sysid)

        sitl.finish = finish
    _, codes = fly_then_stop(host, 0.3)
    assert codes == {1: 1, 2: 0, 3: 0} and saved == [2, 3]


def test_a_vehicle_that_fails_is_reported_the_others_fly_on_and_sigterm_saves_every_one(tmp_path):
    summaries, tlogs, params = tmp_path / "summaries", tmp_path / "tlogs", tmp_path / "params"
    for folder in (summaries, tlogs, params):
        folder.mkdir()
    fleet = Fleet(["--count", "3", "--no-zenoh", "--speedup", "5", "--summary-dir", str(summaries), "--tlog-dir",
                   str(tlogs), "--params-dir", str(params), "--set", "failsafe.gcs_timeout=60"],
                  env={"UVSITL_CRASH_AFTER_S": "2", "UVSITL_CRASH_SYSID": "2"})
    try:
        ready = fleet.ready()
        assert sorted(ready) == [1, 2, 3] and len({r["mavlink"] for r in ready.values()}) == 3
        fleet.wait_line(lambda line: line == "uvsitl fleet: vehicle 2 exited with code 1", timeout=60)
        assert any("vehicle 2: ERROR: fixed-rate loop failed" in line and "injected loop fault" in line
                   for line in fleet.lines)
        with Gcs(f"udpout:{ready[3]['mavlink'].partition(':')[2]}") as gcs:  # the others still fly
            assert gcs.target == 3
            assert gcs.set_param("SMC_LAMBDA", 4.0) == 4.0
            gcs.wait("HEARTBEAT")
    finally:
        code = fleet.stop(signal.SIGTERM)
    assert code == 1  # not every vehicle stopped cleanly: one failed
    runs = {int(p.stem.rpartition("-")[2]): json.loads(p.read_text()) for p in summaries.glob("vehicle-*.json")}
    assert {sysid: r["exit_code"] for sysid, r in runs.items()} == {1: 0, 2: 1, 3: 0}
    assert runs[2]["simulated_s"] == pytest.approx(2.0, abs=0.01) and runs[1]["simulated_s"] > 2.0
    assert params_file.load(params / "vehicle-3.params").stored.params == {"SMC_LAMBDA": 4.0}
    for sysid in (1, 2, 3):
        assert {t for t, *_ in frames(tlogs / f"vehicle-{sysid}.tlog")} >= {"HEARTBEAT", "SIM_STATE"}
    assert any(t == "PARAM_SET" for t, *_ in frames(tlogs / "vehicle-3.tlog"))  # flushed up to the last frame


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_every_vehicle_cleanly_with_its_tlog_and_mcap_whole_and_its_parameters_saved(tmp_path, sig):
    """As `uvsitl run` stops: each vehicle's frames up to the last one in its tlog, its Foxglove recording closed
    with its summary, the parameter set just before the signal saved, its summary written with exit code 0."""
    folders = {name: tmp_path / name for name in ("summary", "tlog", "mcap", "params")}
    for folder in folders.values():
        folder.mkdir()
    fleet = Fleet(["--count", "3", "--no-zenoh", "--speedup", "5", "--set", "failsafe.gcs_timeout=60",
                   *(arg for name, folder in folders.items() for arg in (f"--{name}-dir", str(folder)))])
    try:
        ready = fleet.ready()
        assert sorted(ready) == [1, 2, 3]
        for sysid, fields in ready.items():
            with Gcs(f"udpout:{fields['mavlink'].partition(':')[2]}") as gcs:
                assert gcs.target == sysid and gcs.set_param("SMC_LAMBDA", 2.0 + sysid) == 2.0 + sysid
    finally:
        code = fleet.stop(sig)
    assert code == 0, fleet.lines[-8:]
    for sysid in (1, 2, 3):
        summary = json.loads((folders["summary"] / f"vehicle-{sysid}.json").read_text())
        assert summary["exit_code"] == 0 and summary["simulated_s"] > 0
        tlog = folders["tlog"] / f"vehicle-{sysid}.tlog"
        assert tlog_is_complete(tlog)
        assert any(m.get_type() == "PARAM_SET" for m in tlog_messages(tlog))
        topics = mcap_messages(folders["mcap"] / f"vehicle-{sysid}.mcap")
        assert topics.get(STATE, 0) > 0, topics
        assert params_file.load(folders["params"] / f"vehicle-{sysid}.params").stored.params == {
            "SMC_LAMBDA": 2.0 + sysid}


def test_processes_spread_the_vehicles_and_one_killed_takes_only_its_own(tmp_path):
    fleet = Fleet(["--count", "4", "--processes", "2", "--no-zenoh", "--speedup", "5", "--set",
                   "failsafe.gcs_timeout=60"])
    try:
        ready = fleet.ready()
        assert sorted(ready) == [1, 2, 3, 4]
        pids = {int(line.split()[0]): int(line.split()[1]) for line in fleet.lines if re.match(r"\d+\s+\d+\s", line)}
        assert pids[1] == pids[2] != pids[3] == pids[4] != fleet.proc.pid
        os.kill(pids[3], signal.SIGKILL)
        fleet.wait_line(lambda line: line.startswith("uvsitl fleet: vehicle 4 exited with code -9"), timeout=30)
        fleet.wait_line(lambda line: line.startswith("uvsitl fleet: vehicle 3 exited with code -9"), timeout=30)
        with Gcs(f"udpout:{ready[2]['mavlink'].partition(':')[2]}") as gcs:
            assert gcs.target == 2
    finally:
        code = fleet.stop()
    assert code == 1
    assert not os.path.exists(f"/proc/{pids[1]}") or "Z" in Path(f"/proc/{pids[1]}/stat").read_text().split()[2]


@pytest.mark.parametrize("args, message", [
    (["--count", "0"], "--count 0: must be in 1..255"),
    (["--count", "2", "--processes", "3"], "--processes 3: must be in 1..2"),
    (["--count", "0", "--control", "--processes", "2"], "--processes 2: must be in 1..1"),
    (["--count", "3", "--first-sysid", "254"], "system ids end at 255"),
    (["--count", "1", "--no-zenoh", "--zenoh-listen", "tcp/127.0.0.1:7447"], "no router"),
    (["--count", "1", "--tlog-dir", "no/such/dir"], "--tlog-dir no/such/dir: not a directory"),
    (["--count", "1", "--speedup", "fast"], "--speedup 'fast'"),
])
def test_bad_fleet_options_are_one_line_and_exit_2(args, message):
    out = subprocess.run([*UVSITL, "fleet", *args], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.count("\n") == 1 and message in out.stderr, out.stderr
