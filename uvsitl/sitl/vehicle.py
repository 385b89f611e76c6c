"""The SITL process's wiring: plant, depth sensor, firmware, fixed-rate loop, MAVLink, tlog, params, Zenoh, Foxglove.

Each autopilot tick: integrate the plant up to the tick under the last thrust (zero-order hold),
read the sensors (depth, and the sonar's range from the true depth), serve the ground stations, run
Autopilot.tick, send what the firmware queued (with SIM_STATE, the plant's truth, after each ATTITUDE) and
hand its snapshot and events to Zenoh and Foxglove (the telemetry planes). Between ticks the loop waits on
the socket, so commands are answered as they arrive instead of at the next tick. Unpaced, the ticks up to
the next one that needs Python (a stream or a publish due, a mode's decision, an SMC warning) run in one
compiled call (uvsitl.sitl.fast_loop), the failsafe checks afterwards on the checkpoints their ticks left, with
the same numbers as tick by tick.
"""

from __future__ import annotations

import gc
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from math import inf
from pathlib import Path

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig, firmware_settings
from firmware_sim.flight.fast_tick import STATE_FIELDS
from firmware_sim.gcs.handlers import MAGIC_FORCE_ARM
from firmware_sim.jit import announcing
from firmware_sim.vehicle.modes import Mode
from firmware_sim.vehicle.scheduler import FAST_LOOP_HZ
from uvsitl.sitl import fast_loop
from uvsitl.sitl import params_file
from uvsitl.links import rx_drops
from uvsitl.links import signing
from uvsitl.config import Config
from uvsitl.sitl.crash_hook import crash_after_s, wrap_tick
from uvsitl.links.exposure import exposure_warnings
from uvsitl.world.faults import FaultInjector
from uvsitl.links.foxglove_publisher import FoxglovePublisher
from uvsitl.world.ground_truth import with_truth
from uvsitl.links.mavlink_udp import Address, MavlinkUdp, format_endpoint
from uvsitl.world.plant import PlantParams, integrate, with_current
from uvsitl.world.enclosure import EnclosureModel
from uvsitl.world.rangefinder import Rangefinder, RangefinderModel
from uvsitl.sitl.scheduler import US_PER_S, LatenessStats, Pacer, Shortfall, first_tick_s, steps_until, tick_time_us
from uvsitl.world.sensors import DepthSensor, DepthSensorModel
from uvsitl.offline.simulate import plant_from_config
from uvsitl.sitl.tlog import TlogWriter
from uvsitl.links.zenoh_mavlink import ZenohMavlink

log = logging.getLogger("uvsitl.sitl")

SUMMARY_VERSION = 1  # of the --summary-json document
BAD_FRAMES_REPORT_S = 10.0  # wall s, at most one STATUSTEXT summary this often about dropped frames
_NAMED_VALUE_FLOAT = mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT
UNPACED_LINK_PERIOD_S = 5e-4  # wall s: unpaced (--speedup max), the link is read and queued frames sent this often
UNPACED_CLOCK_TICKS = 8       # unpaced, the wall clock is looked at every 8th pass of the loop for that
QUIET_MAX_TICKS = 1000        # unpaced, ticks one compiled call runs at most (well within a link period of wall time)
QUIET_CHECKPOINTS = 32        # ticks with scheduled tasks due that one compiled call runs at most
QUIET_RETRY_TICKS = 16        # ticks run one by one after a compiled call refused its first (an SMC at a bound)
NO_END_US = 2**62             # the last tick time of a run without --duration
WARM_UP_TICKS = 8             # autopilot ticks of the throwaway dive that loads the kernels
WARM_UP_TYPE_MASK = (mavlink2.POSITION_TARGET_TYPEMASK_X_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_Y_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_VX_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_VY_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_VZ_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_AX_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_AY_IGNORE | mavlink2.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                     | mavlink2.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)  # a depth target alone, as ALT_HOLD takes it


@dataclass(frozen=True)
class SitlOptions:
    """What `uvsitl run` was asked for, after defaults: speedup None runs as fast as possible."""

    sysid: int
    speedup: float | None
    listen: Address
    outs: tuple[Address, ...]
    params_file: Path | None = None
    tlog: Path | None = None
    duration_s: float | None = None
    signing_key: bytes | None = None  # MAVLink 2 signing key (uvsitl.links.signing); None: unsigned, as ArduPilot's default
    foxglove: tuple[str, int] | None = None  # Foxglove WebSocket server (host, port); None: none
    mcap: Path | None = None


def firmware_config(config: Config, sysid: int) -> FirmwareConfig:
    """The firmware's configuration (its parameter defaults) from the validated Config: the models plus the
    failsafe, streams, autopilot and sensors sections (the firmware converts pressure to depth with the
    hydrostatics the sensor model uses)."""
    return FirmwareConfig(vehicle=config.vehicle(), thrust=config.thrust(), controller=config.controller(),
                          planner=config.planner(), power=config.power(),
                          battery_wh=config["energy"]["battery_wh"], sysid=sysid, **firmware_settings(config.data))


@announcing()  # a first run's compile is reported once, with the time of all the loop's kernels
def warm_up(firmware: FirmwareConfig, sensor_model: DepthSensorModel, plant: PlantParams,
            spans: bool = False) -> Autopilot:
    """Load every numerical kernel the loop calls before the loop runs: a throwaway autopilot is armed,
    given a depth goal and flown a few ticks over the plant, then, for a loop that runs compiled spans
    (spans: unpaced), a few more as one span. A kernel is loaded (on a first run compiled) at its first call,
    a pause of up to a second; inside the loop that pause is simulated time caught up at many times the
    speedup afterwards, which starves ground stations of heartbeats (a GCS failsafe). It reads a sensor of its
    own (of sensor_model), leaving the loop's untouched. The goal is ALT_HOLD's (a depth alone), which needs no
    position source, so every vehicle warms up the same. Returns the throwaway autopilot."""
    ap = Autopilot(firmware)
    sensor = DepthSensor(sensor_model)
    to = (ap.sysid, mavlink2.MAV_COMP_ID_AUTOPILOT1)
    for msg in (mavlink2.MAVLink_command_long_message(*to, mavlink2.MAV_CMD_DO_SET_MODE, 0,
                                                      mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, Mode.ALT_HOLD,
                                                      0, 0, 0, 0, 0),
                mavlink2.MAVLink_command_long_message(*to, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1,
                                                      MAGIC_FORCE_ARM, 0, 0, 0, 0, 0),
                mavlink2.MAVLink_set_position_target_global_int_message(
                    0, *to, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, WARM_UP_TYPE_MASK, 0, 0,
                    -min(1.0, firmware.planner.max_depth_m / 2.0),
                    0, 0, 0, 0, 0, 0, 0, 0)):
        ap.handle_message(msg, 0, 0.0)
    z_m = v_mps = a_mps2 = 0.0
    plant_state = plant.start_state()
    for k in range(WARM_UP_TICKS):
        t_s = k / FAST_LOOP_HZ
        thrust_n = ap.tick(sensor.read(t_s, z_m, v_mps, a_mps2))
        z_m, v_mps, a_mps2 = integrate(t_s, z_m, v_mps, thrust_n, 1.0 / FAST_LOOP_HZ, 1, plant.row, plant_state)
    window = ap.quiet_window(WARM_UP_TICKS / FAST_LOOP_HZ) if spans else None
    if window is not None:
        rate = int(FAST_LOOP_HZ)
        checkpoints = np.empty((QUIET_CHECKPOINTS, len(fast_loop.CHECKPOINT_FIELDS)))
        kept = fast_loop.fly_window(window, WARM_UP_TICKS, WARM_UP_TICKS, inf, NO_END_US, rate, rate, WARM_UP_TICKS,
                                    z_m, v_mps, a_mps2, plant.row, plant_state, sensor, checkpoints)[-1]
        ap.absorb_span(window, lambda time_s: first_tick_s(time_s, rate), checkpoints[:kept, :len(STATE_FIELDS)])
    return ap


def shortfall_text(s: Shortfall) -> str:
    """The operator's warning when the loop cannot hold its speedup (fits a 50-character STATUSTEXT)."""
    return f"SITL slow: {s.achieved:.3g}x of {s.promised:g}x"


def ready_line(sysid: int, listen: Address, outs: tuple[Address, ...], zenoh: list[str] | None,
               speedup: float | None, foxglove: str | None = None, zenoh_mavlink: str | None = None) -> str:
    """The single line that tells tests and tools where this vehicle is served (foxglove= and zenoh_mavlink=,
    the uvgcs --connect URL of MAVLink over Zenoh, only when on)."""
    out = ",".join(format_endpoint(a) for a in outs) or "none"
    z = ",".join(zenoh) if zenoh else "off"
    rate = "max" if speedup is None else f"{speedup:g}"
    return (f"uvsitl ready: sysid={sysid} mavlink={format_endpoint(listen)} out={out} zenoh={z} speedup={rate}"
            + (f" foxglove={foxglove}" if foxglove else "")
            + (f" zenoh_mavlink={zenoh_mavlink}" if zenoh_mavlink else ""))


class Sitl:
    """One simulated vehicle. Build it (binds sockets, opens files), print ready_line(), then run()."""

    def __init__(self, config: Config, options: SitlOptions,
                 zenoh_factory: Callable[[int], object | None] = lambda sysid: None) -> None:
        s = config["sitl"]
        self.options = options
        self.physics_hz: int = s["physics_hz"]
        self.autopilot_hz: int = s["autopilot_hz"]
        self.plant = plant_from_config(config, ideal_thrusters=config["thrusters"]["ideal"])
        self.plant_state = self.plant.start_state()  # the thrusters' and battery's, beside z_m and v_mps
        self.sensor = DepthSensor(DepthSensorModel.from_section(config["sensors"], self.autopilot_hz))
        self.rangefinder = Rangefinder(RangefinderModel.from_config(config["environment"], config["rangefinder"]))
        self.enclosure = EnclosureModel.from_section(config["sensors"])
        self._save_interval_s = s["params_save_interval_s"]
        self._peer_timeout_s = s["peer_timeout_s"]
        self._pacer_args = (s["miss_tolerance_s"], s["max_lag_s"], s["report_interval_s"])
        self._stored = params_file.Stored()
        self._held: list = []  # frames an unpaced loop queued for the next link period
        self._may_save = True
        if options.params_file is not None:
            loaded = params_file.load(options.params_file)
            if loaded.message:
                log.warning("%s", loaded.message)
            self._stored, self._may_save = loaded.stored, loaded.may_save
        crash_s = crash_after_s()
        self._quiet_spans = crash_s is None  # the injected fault is in tick(), which compiled spans skip
        firmware = firmware_config(config, options.sysid)
        warm_up(firmware, self.sensor.model, self.plant, spans=options.speedup is None and self._quiet_spans)
        self.autopilot = Autopilot(firmware, stored_params=self._stored.params,
                                   stored_mission=self._stored.mission or None,
                                   board_barometer=self.enclosure.reading)
        for problem in self.autopilot.restore_problems:
            log.warning("%s: stored parameter ignored: %s (the file keeps its values)", options.params_file, problem)
        self.autopilot.tick = wrap_tick(self.autopilot.tick, crash_s)  # test-only fault, off unless set
        self._quiet_retry_k = 0
        self._checkpoints = np.empty((QUIET_CHECKPOINTS, len(fast_loop.CHECKPOINT_FIELDS)))
        self.sysid: int = self.autopilot.sysid
        self.faults = FaultInjector(self.sensor, self.autopilot, config["energy"]["thrusters"],
                                    config["vehicle"]["N"], config["payload"]["weight"])  # SIM_* faults and the payload
        self.signing = signing.signing_state(options.signing_key) if options.signing_key is not None else None
        self.transport = MavlinkUdp(options.listen, list(options.outs), self.sysid, max_peers=s["max_peers"],
                                    signing=self.signing)
        self.tlog: TlogWriter | None = None
        self.zenoh = None
        self.zenoh_link: ZenohMavlink | None = None  # MAVLink over Zenoh, a link beside UDP's
        self.foxglove: FoxglovePublisher | None = None
        try:
            self.tlog = TlogWriter(options.tlog) if options.tlog is not None else None
            if options.foxglove is not None or options.mcap is not None:
                self.foxglove = FoxglovePublisher(options.foxglove, options.mcap, config["foxglove"]["rate_hz"])
            self.zenoh = zenoh_factory(self.sysid)
            if self.zenoh is not None:
                self.zenoh_link = self.zenoh.mavlink_link(self.signing, self.transport.dropped)
        except BaseException:
            self.close()
            raise
        self._warn_exposure()
        # the telemetry planes the loop feeds, each with its period (s of simulated time)
        self._planes = tuple((plane, 1.0 / config[section]["rate_hz"]) for section, plane in
                             (("zenoh", self.zenoh), ("foxglove", self.foxglove)) if plane is not None)
        self._wake_fds = (self.zenoh_link.fileno(),) if self.zenoh_link is not None else ()
        self._record = self._recorder()
        for plane, _ in self._planes:
            plane.set_params(self.autopilot.param_values())
        self._saved_mission = self.autopilot.mission_items()
        self._bad_reported = 0
        self._next_bad_report = 0.0
        self.stop_requested = False
        self.pacer: Pacer | None = None
        self.z_m = 0.0
        self.v_mps = 0.0
        self.a_mps2 = 0.0  # the plant's z'' at the last tick, what the accelerometer reads
        self.thrust_n = 0.0
        self.now_us = 0

    def _warn_exposure(self) -> None:
        """Warn about every listen endpoint other hosts can reach, and about multicast scouting."""
        zenoh_settings = getattr(self.zenoh, "settings", None)
        texts = exposure_warnings("MAVLink", [format_endpoint(self.options.listen)], self.signing is not None)
        if zenoh_settings is not None:
            texts += exposure_warnings("Zenoh", list(zenoh_settings.listen))
            if zenoh_settings.mavlink:
                texts += exposure_warnings("Zenoh MAVLink", list(zenoh_settings.listen), self.signing is not None)
                texts += exposure_warnings("Zenoh MAVLink", list(zenoh_settings.connect), self.signing is not None,
                                           verb="connects to")
            if zenoh_settings.multicast:
                texts.append("Zenoh multicast scouting is on: the vehicle announces itself on the LAN")
        if self.options.foxglove is not None:
            host, port = self.options.foxglove
            texts += exposure_warnings("Foxglove", [f"tcp/[{host}]:{port}" if ":" in host else f"tcp/{host}:{port}"])
        for text in texts:
            log.warning("%s", text)
        if self.signing is not None:
            log.info("MAVLink 2 signing on: unsigned or badly signed frames are refused (RADIO_STATUS excepted)")

    def ready_line(self) -> str:
        """The ready line for this vehicle's bound endpoints."""
        return ready_line(self.sysid, self.transport.address, self.options.outs,
                          self.zenoh.endpoints() if self.zenoh is not None else None, self.options.speedup,
                          self.foxglove.endpoint() if self.foxglove is not None else None,
                          (self.zenoh.mavlink_url() or "on") if self.zenoh_link is not None else None)

    def request_stop(self, *_: object) -> None:
        """Ask the loop to finish after the current tick (safe from a signal handler)."""
        self.stop_requested = True

    def _recorder(self) -> Callable[[bytes], None] | None:
        """What takes each raw frame, sent or received: the tlog, the MCAP's /mavlink channel, both or none."""
        writers = [w for w in (self.tlog.write if self.tlog is not None else None,
                               self.foxglove.record_frame if self.options.mcap is not None else None) if w]
        if len(writers) == 2:
            first, second = writers
            return lambda frame: (first(frame), second(frame))
        return writers[0] if writers else None

    def _send(self, msg: object, link: int | None) -> None:
        self._send_all([(msg, link)])

    def _send_all(self, messages: list) -> None:
        """Send (message, link) pairs over UDP (a peer's frames batched into datagrams) and Zenoh's MAVLink
        link, and mirror them to Zenoh."""
        self.transport.send_all(messages, self._record)
        if self.zenoh_link is not None:
            self.zenoh_link.send_all(messages)
        if self.zenoh is not None:
            for msg, _ in messages:
                self.zenoh.publish_mavlink(msg)

    def _serve(self) -> None:
        """Feed every waiting frame to the firmware, send its replies to the link it came on and what it
        queued for everyone (e.g. the PARAM_VALUE after a PARAM_SET) right away, not at the next tick."""
        received = self.transport.poll()
        if self.zenoh_link is not None:
            received += self.zenoh_link.poll()
        if not received:
            return
        now_s = self.now_us / US_PER_S
        record, autopilot, sysid = self._record, self.autopilot, self.sysid
        replies: list = []
        for rx in received:
            if record is not None:
                record(rx.raw)
            if getattr(rx.msg, "target_system", 0) not in (0, sysid):  # the firmware ignores it; counted here
                self.transport.dropped["wrong_target"] += 1
            replies.extend((reply, rx.link) for reply in autopilot.handle_message(rx.msg, rx.link, now_s))
        self._send_outgoing(replies + autopilot.drain_outgoing())

    def _send_outgoing(self, outgoing: list) -> None:
        """Send what the firmware queued; its NAMED_VALUE_FLOAT stream also carries the SITL's RX_DROP count."""
        if any(msg.id == _NAMED_VALUE_FLOAT and link is None for msg, link in outgoing):
            outgoing = [*outgoing, (rx_drops.named_value(self.transport.dropped, self.now_us // 1000), None)]
        if outgoing:
            self._send_all(outgoing)

    def _flush_held(self) -> None:
        """Send the frames an unpaced loop queued since the last link period: every tick's frames to a station
        would each wake it, a system call that costs more than the tick (docs/sitl.md)."""
        if self._held:
            batch = list(self._held)
            self._held.clear()  # cleared first: a send that fails is not retried on the way out
            self._send_outgoing(batch)

    def _wait(self, timeout_s: float) -> None:
        if self.transport.wait(timeout_s, self._wake_fds):
            self._serve()

    def _warn_shortfall(self, shortfall: Shortfall) -> None:
        text = shortfall_text(shortfall)
        log.warning("%s over the last %.1f s (wall); deadline misses so far: %d", text, shortfall.window_s,
                    self.pacer.stats.misses)
        self._send(mavlink2.MAVLink_statustext_message(mavlink2.MAV_SEVERITY_WARNING, text.encode()), None)

    def _housekeeping(self) -> None:
        """Slow chores every sitl.params_save_interval_s (wall): tlog flush, bad-frame report, silent peers
        forgotten, parameters and mission saved."""
        if self.tlog is not None:
            self.tlog.maybe_flush()
        if self.signing is not None:
            signing.keep_up_with_clock(self.signing)
        self._report_bad_frames()
        for address in self.transport.forget_silent_peers(self._peer_timeout_s):
            log.info("%s silent for %g s: no longer streamed to", format_endpoint(address), self._peer_timeout_s)
        changed = self.autopilot.drain_changed_params()
        for plane, _ in self._planes if changed else ():
            plane.set_params(self.autopilot.param_values())
        if changed:
            self._stored = params_file.Stored({**self._stored.params, **changed}, self._stored.mission)
        mission = self.autopilot.mission_items()
        if mission != self._saved_mission:
            self._stored = params_file.Stored(self._stored.params, mission)
            self._saved_mission = mission
            changed = True
        if changed:
            self.save_params()

    def _report_bad_frames(self) -> None:
        """Tell the operators (a DEBUG STATUSTEXT summary, the log line) what was dropped and why, when the count
        grows (uvsitl.links.rx_drops)."""
        bad, now = self.transport.rx_bad, time.monotonic()
        if bad > self._bad_reported and now >= self._next_bad_report:
            self._bad_reported, self._next_bad_report = bad, now + BAD_FRAMES_REPORT_S
            log.warning("%d received MAVLink frames dropped so far: %s", bad, rx_drops.summary(self.transport.dropped))
            for text in rx_drops.statustexts(self.transport.dropped):
                self._send(mavlink2.MAVLink_statustext_message(mavlink2.MAV_SEVERITY_DEBUG, text.encode()), None)

    def save_params(self) -> None:
        """Write parameters and mission to --params-file now (when one was given and may be written)."""
        path = self.options.params_file
        if path is None or not self._may_save:
            return
        try:
            params_file.save(path, self._stored)
        except OSError as exc:
            log.warning("%s: cannot save parameters (%s)", path, exc.strerror)

    def run(self) -> int:
        """The fixed-rate loop until stop, --duration, or a fault; returns the exit code (0, or 1 on a fault)."""
        gc.collect()
        gc.freeze()  # the ~30k objects of the setup (pymavlink's dialect above all) leave the collector's scans
        try:
            self._loop()
            return 0
        except Exception as exc:  # noqa: BLE001 - a loop fault must stop the vehicle, logged with its cause
            log.error("fixed-rate loop failed at t=%.3f s: %s: %s", self.now_us / US_PER_S, type(exc).__name__, exc,
                      exc_info=True)
            return 1
        finally:
            self._housekeeping_safely()
            self.close()

    def _housekeeping_safely(self) -> None:
        """On the way out: the frames still queued sent, then the chores (state saved, tlog flushed), each
        attempted whatever the other did."""
        for what, chore in (("sending the queued frames", self._flush_held), ("saving state", self._housekeeping)):
            try:
                chore()
            except Exception as exc:  # noqa: BLE001 - best effort on the way out; the cause is logged
                log.error("%s at exit failed: %s: %s", what, type(exc).__name__, exc)

    def _loop(self) -> None:
        opts = self.options
        phys_hz, ap_hz, plant = self.physics_hz, self.autopilot_hz, self.plant.row
        dt = 1.0 / phys_hz
        pacer = self.pacer = Pacer(opts.speedup, *self._pacer_args)
        paced = opts.speedup is not None
        end_us = None if opts.duration_s is None else round(opts.duration_s * US_PER_S)
        autopilot, sensor, inputs = self.autopilot, self.faults, self.faults.plant_inputs
        with_range, home = self.rangefinder.with_range, self.autopilot.config.position.home
        send_outgoing, serve, wait = self._send_outgoing, self._serve, self._wait
        held, flush_held, next_link_s = self._held, self._flush_held, 0.0
        planes = self._planes
        next_publish_s = [0.0] * len(planes)
        next_chores = time.monotonic() + self._save_interval_s
        done_steps = 0
        z, v, a, thrust = self.z_m, self.v_mps, self.a_mps2, self.thrust_n
        k = loops = 0
        quiet = not paced and self._quiet_spans
        while not self.stop_requested:
            now_us = tick_time_us(k, ap_hz)
            if quiet and k >= self._quiet_retry_k:
                ran, done_steps, z, v, a = self._fly_quiet(k, done_steps, z, v, a, end_us,
                                                           min(next_publish_s, default=inf))
                if ran:
                    k += ran
                    thrust = self.thrust_n
                    now_us = tick_time_us(k, ap_hz)
            if end_us is not None and now_us > end_us:
                break
            if paced:
                pacer.wait_until(now_us, wait)
            steps = steps_until(now_us, phys_hz) - done_steps
            if steps:
                delivered, external = inputs(thrust, done_steps * dt)
                row = with_current(plant, external) if external else plant
                z, v, a = integrate(done_steps * dt, z, v, delivered, dt, steps, row, self.plant_state)
                done_steps += steps
                self.z_m, self.v_mps, self.a_mps2 = z, v, a
            self.now_us = now_us
            if paced:
                shortfall = pacer.record(now_us)
                if shortfall is not None:
                    self._warn_shortfall(shortfall)
            if paced:
                serve()
            elif not loops % UNPACED_CLOCK_TICKS and time.perf_counter() >= next_link_s:
                flush_held()  # the older frames first: a reply must not overtake the state before it
                serve()
                next_link_s = time.perf_counter() + UNPACED_LINK_PERIOD_S
            now_s = now_us / US_PER_S
            autopilot.streaming = self._listened()
            thrust = self.thrust_n = autopilot.tick(with_range(sensor.read(now_s, z, v, a), z))
            outgoing = autopilot.drain_outgoing()
            if outgoing:
                outgoing = with_truth(outgoing, z, v, a, home)
                if paced:
                    send_outgoing(outgoing)
                else:
                    held.extend(outgoing)
            events = autopilot.drain_events()
            if events:
                for e in events:
                    if e["type"] == "gripper":
                        (self.faults.drop_payload if e["action"] == "release" else self.faults.grab_payload)()
            snapshot = None
            for i, (plane, period_s) in enumerate(planes):
                if events:
                    plane.publish_events(events)
                if now_s >= next_publish_s[i]:
                    snapshot = snapshot or autopilot.snapshot()
                    plane.publish_telemetry(snapshot)
                    next_publish_s[i] = (now_s // period_s + 1.0) * period_s
            if (paced or not loops & 63) and time.monotonic() >= next_chores:
                self._housekeeping()
                next_chores = time.monotonic() + self._save_interval_s
            k += 1
            loops += 1

    def _listened(self) -> bool:
        """Something receives the streams: a link (a --mavlink-out target or a station), a recorder or Zenoh."""
        return bool(self.transport.links) or self._record is not None or self.zenoh is not None

    def _fly_quiet(self, k: int, done_steps: int, z: float, v: float, a: float, end_us: int | None,
                   until_s: float) -> tuple[int, int, float, float, float]:
        """Ticks k, k + 1, ... in one compiled call (uvsitl.sitl.fast_loop) while they need no Python, before until_s (s)
        and end_us (us); (ticks run, physics steps done, z m, v m/s, z'' m/s^2) after them. Only with no SIM_*
        fault."""
        autopilot, ap_hz = self.autopilot, self.autopilot_hz
        autopilot.streaming = self._listened()
        window = autopilot.quiet_window(tick_time_us(k, ap_hz) / US_PER_S) if self.faults.fault_free else None
        if window is None:
            return 0, done_steps, z, v, a
        checkpoints = self._checkpoints
        ran, done_steps, z, v, a, kept = fast_loop.fly_window(window, k, QUIET_MAX_TICKS, until_s,
                                                              NO_END_US if end_us is None else end_us, ap_hz,
                                                              self.physics_hz, done_steps, z, v, a, self.plant.row,
                                                              self.plant_state, self.sensor, checkpoints)
        if not ran:
            self._quiet_retry_k = k + QUIET_RETRY_TICKS
            return 0, done_steps, z, v, a
        acted = autopilot.absorb_span(window, lambda time_s: first_tick_s(time_s, ap_hz),
                                      checkpoints[:kept, :len(STATE_FIELDS)])
        if acted is not None:  # the scheduled tasks acted at that tick, finished there: the ticks after it are void
            row = checkpoints[acted]
            z, v, a = (float(row[fast_loop.CHECKPOINT_Z]), float(row[fast_loop.CHECKPOINT_V]),
                       float(row[fast_loop.CHECKPOINT_A]))
            done_steps = int(row[fast_loop.CHECKPOINT_STEPS])
            self.sensor.held = fast_loop.held_sample(row[fast_loop.CHECKPOINT_HELD_SLOT:fast_loop.CHECKPOINT_PLANT])
            self.plant_state[:] = row[fast_loop.CHECKPOINT_PLANT:]
            ran = int(row[fast_loop.CHECKPOINT_TICK]) - k + 1
        now_us = tick_time_us(k + ran - 1, ap_hz)
        self.faults.read(now_us / US_PER_S, z, v, a)  # the reading a fault that starts next holds on to
        self.now_us, self.z_m, self.v_mps, self.a_mps2, self.thrust_n = now_us, z, v, a, autopilot.state.thrust_n
        return ran, done_steps, z, v, a

    def figures(self) -> dict:
        """How the run went, as `--summary-json` writes it: simulated time (s), real-time factor, tick lateness
        (ms, with the histogram of every tick: [lower edge ms, count] of each non-empty 0.01 ms bin, the last
        bin holding all from 100 ms) when paced, and the frames in and out."""
        pacer, t = self.pacer, self.transport
        frames = {"received": t.rx_frames, "sent": t.tx_frames, "datagrams_sent": t.tx_datagrams,
                  "bad_dropped": t.rx_bad, "dropped_by_reason": {r: n for r, n in t.dropped.items() if n},
                  "socket_errors": t.os_errors, "withheld_from_absent": t.tx_withheld}
        z = self.zenoh_link
        if z is not None:
            frames["zenoh"] = {"received": z.rx_frames, "sent": z.tx_frames, "inbox_overflow": z.rx_overflow,
                               "publisher_dropped": z.tx_dropped}
        speedup, lateness = self.options.speedup, None
        if speedup is not None:
            st, slips = (pacer.stats, pacer.slips) if pacer is not None else (LatenessStats(), 0)
            bin_ms = st.bin_s * 1e3
            lateness = {"p50_ms": round(st.percentile_s(50) * 1e3, 6),
                        "p99_ms": round(st.percentile_s(99) * 1e3, 6), "max_ms": round(st.max_s * 1e3, 6),
                        "ticks": st.count, "deadline_misses": st.misses, "re_anchored": slips, "bin_ms": bin_ms,
                        "histogram": [[round(i * bin_ms, 6), n] for i, n in enumerate(st.bins) if n]}
        rtf = pacer.real_time_factor(self.now_us) if pacer is not None else 0.0
        return {"version": SUMMARY_VERSION, "simulated_s": self.now_us / US_PER_S, "speedup": speedup,
                "real_time_factor": rtf, "lateness": lateness, "frames": frames}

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


def summary_line(figures: dict) -> str:
    """The run's figures (Sitl.figures) as the one line logged at exit."""
    late, frames = figures["lateness"], figures["frames"]
    timing = (f"; tick lateness p50 {late['p50_ms']:.3f} ms, p99 {late['p99_ms']:.3f} ms, "
              f"max {late['max_ms']:.3f} ms; deadline misses {late['deadline_misses']} of {late['ticks']}; "
              f"re-anchored {late['re_anchored']} times" if late else "")
    return (f"stopped at t={figures['simulated_s']:.3f} s simulated, real-time factor "
            f"{figures['real_time_factor']:.1f}x{timing}; bad frames dropped {frames['bad_dropped']} "
            f"({rx_drops.summary(frames['dropped_by_reason'])}); frames received {frames['received']}, "
            f"sent {frames['sent']} in {frames['datagrams_sent']} datagrams ({frames['withheld_from_absent']} withheld from "
            f"stations not there), socket errors {frames['socket_errors']}"
            + (f"; over Zenoh: frames received {z['received']}, sent {z['sent']}"
               if (z := frames.get("zenoh")) else ""))
