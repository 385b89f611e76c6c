"""The SITL process's wiring: plant, depth sensor, firmware, fixed-rate loop, MAVLink, tlog, params, Zenoh, Foxglove.

Each autopilot tick: integrate the plant up to the tick under the last thrust (zero-order hold),
read the sensors (depth, and the sonar's range from the true depth), serve the ground stations, run
Autopilot.tick, send what the firmware queued (with SIM_STATE, the plant's truth, after each ATTITUDE) and
hand its snapshot and events to Zenoh and Foxglove (the telemetry planes). Between ticks the loop waits on
the socket, so commands are answered as they arrive instead of at the next tick. Unpaced, the ticks up to
the next one that needs Python (a stream or a publish due, a mode's decision, an SMC warning) run in one
compiled call (uvsitl.sitl.spans), the failsafe checks afterwards on the checkpoints their ticks left, with
the same numbers as tick by tick.
"""

from __future__ import annotations

import gc
import logging
import time
from collections.abc import Callable
from math import inf

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.autopilot import Autopilot, FirmwareConfig, firmware_settings
from uvsitl.config import Config
from uvsitl.links import rx_drops, signing
from uvsitl.links.exposure import exposure_warnings
from uvsitl.links.foxglove_publisher import FoxglovePublisher
from uvsitl.links.mavlink_udp import Address, MavlinkUdp, format_endpoint
from uvsitl.links.zenoh_mavlink import ZenohMavlink
from uvsitl.sitl import params_file
from uvsitl.sitl.crash_hook import crash_after_s, wrap_tick
from uvsitl.sitl.options import SitlOptions
from uvsitl.sitl.pacing import Pacer, Shortfall
from uvsitl.sitl.spans import QuietSpans
from uvsitl.sitl.summary import run_figures
from uvsitl.sitl.tlog import TlogWriter
from uvsitl.sitl.warm_up import warm_up
from uvsitl.world.build import plant_from_config, sensors_from_config
from uvsitl.world.faults import FaultInjector
from uvsitl.world.ground_truth import with_truth
from uvsitl.world.plant import integrate, with_current
from uvsitl.world.timeline import US_PER_S, steps_until, tick_time_us

log = logging.getLogger("uvsitl.sitl")

BAD_FRAMES_REPORT_S = 10.0  # wall s, at most one STATUSTEXT summary this often about dropped frames
_NAMED_VALUE_FLOAT = mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT
UNPACED_LINK_PERIOD_S = 5e-4  # wall s: unpaced (--speedup max), the link is read and queued frames sent this often
UNPACED_CLOCK_TICKS = 8       # unpaced, the wall clock is looked at every 8th pass of the loop for that



def firmware_config(config: Config, sysid: int) -> FirmwareConfig:
    """The firmware's configuration (its parameter defaults) from the validated Config: the models plus the
    failsafe, streams, autopilot and sensors sections (the firmware converts pressure to depth with the
    hydrostatics the sensor model uses)."""
    return FirmwareConfig(vehicle=config.vehicle(), thrust=config.thrust(), controller=config.controller(),
                          planner=config.planner(), power=config.power(),
                          battery_wh=config["energy"]["battery_wh"], sysid=sysid, **firmware_settings(config.data))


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
        self.sensor, self.rangefinder = sensors_from_config(config, self.autopilot_hz)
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
                                   stored_mission=self._stored.mission or None)
        for problem in self.autopilot.restore_problems:
            log.warning("%s: stored parameter ignored: %s (the file keeps its values)", options.params_file, problem)
        self.autopilot.tick = wrap_tick(self.autopilot.tick, crash_s)  # test-only fault, off unless set
        self.sysid: int = self.autopilot.sysid
        self.faults = FaultInjector(self.sensor, self.autopilot, config["energy"]["thrusters"],
                                    config["vehicle"]["N"], config["payload"]["weight"])  # SIM_* faults and the payload
        self.spans = QuietSpans(self.autopilot, self.faults, self.sensor, self.plant.row, self.plant_state,
                                self.autopilot_hz, self.physics_hz)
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
        """Tell the operators (STATUSTEXT summary, log line) what was dropped and why, when the count grows."""
        bad, now = self.transport.rx_bad, time.monotonic()
        if bad > self._bad_reported and now >= self._next_bad_report:
            self._bad_reported, self._next_bad_report = bad, now + BAD_FRAMES_REPORT_S
            log.warning("%d received MAVLink frames dropped so far: %s", bad, rx_drops.summary(self.transport.dropped))
            for text in rx_drops.statustexts(self.transport.dropped):
                self._send(mavlink2.MAVLink_statustext_message(mavlink2.MAV_SEVERITY_WARNING, text.encode()), None)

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
        with_range, position = self.rangefinder.with_range, autopilot.state
        send_outgoing, serve, wait, dropped = self._send_outgoing, self._serve, self._wait, self.transport.dropped
        held, flush_held, next_link_s = self._held, self._flush_held, 0.0
        planes = self._planes
        next_publish_s = [0.0] * len(planes)
        next_chores = time.monotonic() + self._save_interval_s
        done_steps = 0
        z, v, a, thrust = self.z_m, self.v_mps, self.a_mps2, self.thrust_n
        k = loops = 0
        quiet, spans, fly_span = not paced and self._quiet_spans, self.spans, self.spans.fly
        while not self.stop_requested:
            now_us = tick_time_us(k, ap_hz)
            if quiet and k >= spans.retry_k:
                autopilot.streaming = self._listened()
                ran, done_steps, z, v, a = fly_span(k, done_steps, z, v, a, end_us, min(next_publish_s, default=inf))
                if ran:
                    k += ran
                    thrust, now_us = self._after_span(k - 1, z, v, a), tick_time_us(k, ap_hz)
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
                outgoing = with_truth(outgoing, z, v, a, position.lat_e7, position.lon_e7)
                if paced:
                    send_outgoing(outgoing)
                else:
                    held.extend(outgoing)
            events = autopilot.drain_events()
            if events:
                dropped["refused"] += sum(1 for e in events if e["type"] == "refusal")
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

    def _after_span(self, last_k: int, z: float, v: float, a: float) -> float:
        """Take the state a compiled span left at its last tick last_k (the plant's z m, v m/s, z'' m/s^2); the
        thrust it left, which the plant is held at next."""
        self.now_us, self.z_m, self.v_mps, self.a_mps2 = tick_time_us(last_k, self.autopilot_hz), z, v, a
        thrust = self.thrust_n = self.autopilot.state.thrust_n
        return thrust

    def figures(self) -> dict:
        """How the run went, as `--summary-json` writes it (uvsitl.sitl.summary.run_figures)."""
        return run_figures(self.options.speedup, self.pacer, self.now_us, self.transport, self.zenoh_link)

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

