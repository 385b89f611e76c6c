"""The SITL process's vehicle: the firmware flown over the simulated world at a fixed rate, served to ground stations.

Each autopilot tick: integrate the plant up to the tick under the last thrust (zero-order hold), read the
sensors (depth, and the sonar's range from the true depth), serve the ground stations, run Autopilot.tick, send
what the firmware queued (with SIM_STATE, the plant's truth, after each ATTITUDE) and hand its snapshot and events
to Zenoh and Foxglove (the telemetry planes). Between ticks the loop waits on the links, so commands are answered
as they arrive instead of at the next tick. Unpaced, the ticks up to the next one that needs Python (a stream due,
a mode's decision, an SMC warning) run in one compiled call (uvsitl.sitl.spans), through a publishing tick at most
(the span's end publishes), the failsafe checks afterwards on the checkpoints their ticks left, with the same
numbers as tick by tick.

A vehicle can also be flown by a host, an event loop of many (uvsitl.fleet.host, the fleet's): it is then paced
like `uvsitl run`, but flies its quiet ticks as compiled spans too, each time the host looks at it: through the
tick that needs Python (next_look), or, a frame waiting, up to the tick the wall clock has reached (fly).

The vehicle is put together from the world (uvsitl.world.build), its kernels loaded first (uvsitl.sitl.warm_up),
the params file (uvsitl.sitl.params_file), the links (uvsitl.sitl.link_set) and the planes (uvsitl.sitl.planes);
its run's figures are uvsitl.sitl.summary's.
"""

from __future__ import annotations

import gc
import logging
import math
import time
from collections.abc import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.autopilot import Autopilot
from firmware_sim.vehicle.config import FirmwareConfig
from uvsitl.config import Config
from uvsitl.links import rx_drops
from uvsitl.links.mavlink_udp import Address, format_endpoint
from uvsitl.sitl import params_file
from uvsitl.sitl.crash_hook import crash_after_s, wrap_tick
from uvsitl.sitl.link_set import LinkSet, ZenohFactory
from uvsitl.sitl.options import SitlOptions
from uvsitl.sitl.pacing import Pacer, Shortfall
from uvsitl.sitl.planes import TelemetryPlanes
from uvsitl.sitl.spans import QuietSpans
from uvsitl.sitl.summary import run_figures
from uvsitl.sitl.warm_up import warm_up
from uvsitl.world.build import plant_from_config, sensors_from_config
from uvsitl.world.enclosure import EnclosureModel
from uvsitl.world.faults import FaultInjector
from uvsitl.world.ground_truth import with_truth
from uvsitl.world.plant import integrate, with_current
from uvsitl.world.timeline import US_PER_S, first_tick, last_tick_at, steps_until, tick_time_us

log = logging.getLogger("uvsitl.sitl")

BAD_FRAMES_REPORT_S = 10.0  # wall s, at most one STATUSTEXT summary this often about dropped frames
_NAMED_VALUE_FLOAT = mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT
UNPACED_LINK_PERIOD_S = 5e-4  # wall s: unpaced (--speedup max), the link is read and queued frames sent this often
UNPACED_CLOCK_TICKS = 8       # unpaced, the wall clock is looked at every 8th pass of the loop for that
UNPACED_CHORES_MASK = 63      # unpaced, the chores' clock is looked at every 64th pass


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
    """One simulated vehicle. Build it (binds sockets, opens files), print ready_line(), then run(); or, hosted
    (flown by a host's event loop: start(), then fly(), serve() and housekeeping() when the host looks, finish())."""

    def __init__(self, config: Config, options: SitlOptions, zenoh_factory: ZenohFactory = lambda sysid: None,
                 hosted: bool = False) -> None:
        s = config["sitl"]
        self.options = options
        self.hosted = hosted
        self.physics_hz: int = s["physics_hz"]
        self.autopilot_hz: int = s["autopilot_hz"]
        self._chores_interval_s, self._peer_timeout_s = s["params_save_interval_s"], s["peer_timeout_s"]
        self._pacer_args = (s["miss_tolerance_s"], s["max_lag_s"], s["report_interval_s"])
        self.plant = plant_from_config(config, ideal_thrusters=config["thrusters"]["ideal"])
        self.plant_state = self.plant.start_state()  # the thrusters' and battery's, beside z_m and v_mps
        self.sensor, self.rangefinder = sensors_from_config(config, self.autopilot_hz)
        self.enclosure = EnclosureModel.from_section(config["sensors"])
        self.kept = params_file.Keeper(options.params_file)
        if self.kept.message:
            log.warning("%s", self.kept.message)
        crash_s = crash_after_s(options.sysid)
        self._quiet_spans = crash_s is None  # the injected fault is in tick(), which compiled spans skip
        self.autopilot = self._boot(config.firmware(options.sysid), crash_s)
        self.sysid: int = self.autopilot.sysid
        self.faults = FaultInjector(self.sensor, self.autopilot, config["energy"]["thrusters"],
                                    config["vehicle"]["N"], config["payload"]["weight"])  # SIM_* faults and the payload
        self.spans = QuietSpans(self.autopilot, self.faults, self.sensor, self.plant.row, self.plant_state,
                                self.autopilot_hz, self.physics_hz)
        self.links = LinkSet(config, options, self.sysid, zenoh_factory)
        self.transport = self.links.transport
        self._listened: Callable[[], bool] = self.links.listened  # a station, recorder or Zenoh takes the streams
        self.planes = TelemetryPlanes(self.links.planes, self.autopilot, self.autopilot_hz)
        self.planes.set_params(self.autopilot.param_values())
        self.kept.watch(self.autopilot.mission_items())
        self._held: list = []  # frames an unpaced loop queued for the next link period
        self._next_link_s = 0.0  # perf_counter s: when an unpaced loop next serves the links
        self._bad_reported, self._next_bad_report = 0, 0.0
        self.stop_requested = False
        self.pacer: Pacer | None = None
        self.k = 0  # the next tick to fly
        self._done_steps = 0  # the plant's physics steps so far
        self.z_m = self.v_mps = 0.0
        self.a_mps2 = 0.0  # the plant's z'' at the last tick, what the accelerometer reads
        self.thrust_n = 0.0
        self.now_us = 0
        self._end_us = None if options.duration_s is None else round(options.duration_s * US_PER_S)
        # the first tick after --duration (inf: none), where a host looks to end the run
        self._after_end_k = math.inf if self._end_us is None else last_tick_at(self._end_us, self.autopilot_hz) + 1
        self._spans_on = False  # set by start(): compiled spans fly the quiet ticks

    def _boot(self, firmware: FirmwareConfig, crash_s: float | None) -> Autopilot:
        """The firmware, its kernels loaded first (for the compiled spans too when unpaced), with the stored
        parameters and mission; the test-only fault wrapped round its tick when UVSITL_CRASH_AFTER_S asks."""
        warm_up(firmware, self.sensor.model, self.plant, spans=self._spans_wanted())
        stored = self.kept.stored
        autopilot = Autopilot(firmware, stored_params=stored.params, stored_mission=stored.mission or None,
                              board_barometer=self.enclosure.reading)
        for problem in autopilot.restore_problems:
            log.warning("%s: stored parameter ignored: %s (the file keeps its values)", self.options.params_file,
                        problem)
        autopilot.tick = wrap_tick(autopilot.tick, crash_s)
        return autopilot

    def _spans_wanted(self) -> bool:
        """Compiled spans fly the quiet ticks: unpaced, or hosted, and with no injected fault."""
        return (self.options.speedup is None or self.hosted) and self._quiet_spans

    def ready_line(self) -> str:
        """The ready line for this vehicle's bound endpoints."""
        zenoh, foxglove, zenoh_mavlink = self.links.endpoints()
        return ready_line(self.sysid, self.transport.address, self.options.outs, zenoh, self.options.speedup,
                          foxglove, zenoh_mavlink)

    def request_stop(self, *_: object) -> None:
        """Ask the loop to finish after the current tick (safe from a signal handler)."""
        self.stop_requested = True

    def run(self) -> int:
        """The fixed-rate loop until stop, --duration, or a fault; returns the exit code (0, or 1 on a fault)."""
        gc.collect()
        gc.freeze()  # the ~30k objects of the setup (pymavlink's dialect above all) leave the collector's scans
        try:
            self.start()
            self._loop()
            return 0
        except Exception as exc:  # noqa: BLE001 - a loop fault must stop the vehicle, logged with its cause
            self.log_fault(exc)
            return 1
        finally:
            self.finish()

    def start(self, start_s: float | None = None) -> None:
        """Make the loop's parts: the pacer (its clock starts at start_s, monotonic s, default now), the plant's
        stepper and the firmware's ticker."""
        paced = self.options.speedup is not None
        self.pacer = Pacer(self.options.speedup, *self._pacer_args, start_s=start_s)
        self._spans_on = self._spans_wanted()
        self._step_plant, self._tick, self._end_tick = self._plant_stepper(), self._ticker(), self._tick_ender(paced)

    def log_fault(self, exc: Exception) -> None:
        """Log a fault of the loop with its cause and the simulated time it came at."""
        log.error("fixed-rate loop failed at t=%.3f s: %s: %s", self.now_us / US_PER_S, type(exc).__name__, exc,
                  exc_info=True)

    def finish(self) -> None:
        """On the way out: the queued frames sent, state saved, the tlog flushed, everything closed."""
        self._housekeeping_safely()
        self.close()

    def _loop(self) -> None:
        """Tick after tick until stopped or past --duration. Paced, each tick waits for its deadline (serving the
        links meanwhile) and the links are served just before it; unpaced, the links are served once a link
        period of wall time, between batches of ticks. Now and then the chores."""
        paced, ap_hz = self.options.speedup is not None, self.autopilot_hz
        pacer, fly, serve, serve_unpaced, wait = self.pacer, self.fly, self._serve, self._serve_unpaced, self._wait
        next_chores = time.monotonic() + self._chores_interval_s
        passes = 0
        while not self.stop_requested:
            if paced:
                if self._past_end(self.k):
                    break
                pacer.wait_until(tick_time_us(self.k, ap_hz), wait)
                serve()
                fly(self.k, 1)
            else:
                serve_unpaced()
                if not fly(None, UNPACED_CLOCK_TICKS):
                    break
                passes += UNPACED_CLOCK_TICKS
            if (paced or not passes & UNPACED_CHORES_MASK) and time.monotonic() >= next_chores:
                self._housekeeping()
                next_chores = time.monotonic() + self._chores_interval_s

    def _past_end(self, k: int) -> bool:
        """Tick k comes after --duration."""
        return self._end_us is not None and tick_time_us(k, self.autopilot_hz) > self._end_us

    def fly(self, last_k: int | None, passes: int, since_s: float = -math.inf) -> bool:
        """Fly the ticks from self.k through last_k (None: no end but --duration's), in at most passes passes: a
        compiled span where the ticks need no Python and spans are on, then the tick that does (the plant's steps,
        the firmware's tick); either's last tick ends as a tick does (what it queued sent, its events and the
        planes fed: _tick_ender), so a span flies through a publishing tick. A span is a pass of its own, the next
        one trying a span first (it may have stopped at its length cap or a noise block's end). Paced, each
        tick's start is noted by the pacer (since_s: when a host was due to look, Pacer.record). False once past
        --duration. What runs every tick is bound to locals first; the loop's state goes back to the attributes
        on the way out."""
        ap_hz, phys_hz, autopilot, planes = self.autopilot_hz, self.physics_hz, self.autopilot, self.planes
        paced, record, end_us = self.options.speedup is not None, self._record_pace, self._end_us
        spans, spans_on, listened = self.spans, self._spans_on, self._listened
        fly_span, step_plant, tick, end_tick = spans.fly, self._step_plant, self._tick, self._end_tick
        span_end_us = end_us
        if last_k is not None:
            last_us = tick_time_us(last_k, ap_hz)
            span_end_us = last_us if end_us is None else min(end_us, last_us)
        k, done_steps = self.k, self._done_steps
        z, v, a, thrust = self.z_m, self.v_mps, self.a_mps2, self.thrust_n
        try:
            while passes > 0 and (last_k is None or k <= last_k):
                passes -= 1
                if spans_on and k >= spans.retry_k:
                    autopilot.streaming = listened()
                    ran, done_steps, z, v, a = fly_span(k, done_steps, z, v, a, span_end_us, planes.span_until_s)
                    if ran:
                        k += ran
                        thrust = self._after_span(k - 1, z, v, a)
                        if paced:
                            record(self.now_us, ran, since_s)
                        end_tick(self.now_us / US_PER_S, z, v, a)
                        continue
                now_us = tick_time_us(k, ap_hz)
                if end_us is not None and now_us > end_us:
                    return False
                if paced:
                    record(now_us, 1, since_s)
                steps = steps_until(now_us, phys_hz) - done_steps
                if steps:
                    z, v, a = step_plant(done_steps, steps, z, v, thrust)
                    done_steps += steps
                self.now_us = now_us
                now_s = now_us / US_PER_S
                thrust = tick(now_s, z, v, a)
                end_tick(now_s, z, v, a)
                k += 1
            return True
        finally:
            self.k, self._done_steps = k, done_steps
            self.z_m, self.v_mps, self.a_mps2, self.thrust_n = z, v, a, thrust

    def due_k(self) -> int | None:
        """Hosted: the last tick the wall clock has reached (None unpaced: as far as the loop gets)."""
        pacer = self.pacer
        return None if pacer.speedup is None else last_tick_at(pacer.due_us(), self.autopilot_hz)

    def next_look(self) -> tuple[float, int | None]:
        """Hosted: when (monotonic s) the host must next look at this vehicle, and the tick it is for: at once
        (-inf, None) with frames waiting or unpaced, else the deadline of the next tick that needs Python (a
        stream, a publish, a scheduled task, the tick after --duration; with spans off, the next tick) and that
        tick; (inf, None) when none does. The quiet ticks before it have nothing to send: the host may fly them
        at that look."""
        if self.pacer.speedup is None or self.links.pending():
            return -math.inf, None
        k, ap_hz = self.k, self.autopilot_hz
        if self._spans_on:
            self.autopilot.streaming = self._listened()
            until_s = min(self.spans.quiet_until_s(k), self.planes.next_due_s())
            look_k = max(first_tick(until_s, ap_hz), k) if until_s < math.inf else math.inf
        else:
            look_k = k
        look_k = min(look_k, self._after_end_k)
        if look_k == math.inf:
            return math.inf, None
        return self.pacer.deadline(tick_time_us(look_k, ap_hz)), look_k

    def serve(self) -> None:
        """Hosted: the frames waiting on the links handed to the firmware (paced: answered at once; unpaced: the
        frames held since the last link period sent first)."""
        self.spans.forget()
        if self.options.speedup is None:
            self._serve_unpaced()
        else:
            self._serve()

    def housekeeping(self) -> None:
        """Hosted: the slow chores (every sitl.params_save_interval_s of wall time)."""
        self._housekeeping()

    @property
    def chores_interval_s(self) -> float:
        """Wall s between the slow chores (sitl.params_save_interval_s)."""
        return self._chores_interval_s

    def _after_span(self, last_k: int, z: float, v: float, a: float) -> float:
        """Take the state a compiled span left at its last tick last_k (the plant's z m, v m/s, z'' m/s^2); the
        thrust it left, which the plant is held at next."""
        self.now_us, self.z_m, self.v_mps, self.a_mps2 = tick_time_us(last_k, self.autopilot_hz), z, v, a
        thrust = self.thrust_n = self.autopilot.state.thrust_n
        return thrust

    def _plant_stepper(self) -> Callable[[int, int, float, float, float], tuple[float, float, float]]:
        """step(done_steps, steps, z, v, thrust_n): the plant from physics step done_steps (at depth z m, velocity v
        m/s) through steps more under thrust_n (N) held, as the thrusters deliver it, with the faults' current;
        (z, v, z'') after them."""
        dt, row, state, inputs = 1.0 / self.physics_hz, self.plant.row, self.plant_state, self.faults.plant_inputs

        def step(done_steps: int, steps: int, z: float, v: float, thrust_n: float) -> tuple[float, float, float]:
            delivered, external = inputs(thrust_n, done_steps * dt)
            return integrate(done_steps * dt, z, v, delivered, dt, steps, with_current(row, external) if external
                             else row, state)

        return step

    def _ticker(self) -> Callable[[float, float, float, float], float]:
        """tick(now_s, z, v, a): the firmware's tick at now_s (s) on what the sensors read of the plant (z m, v m/s,
        z'' m/s^2), its thrust (N) returned; what it queued is _tick_ender's."""
        autopilot, listened = self.autopilot, self._listened
        read, with_range, firmware_tick = self.faults.read, self.rangefinder.with_range, autopilot.tick

        def tick(now_s: float, z: float, v: float, a: float) -> float:
            autopilot.streaming = listened()
            return firmware_tick(with_range(read(now_s, z, v, a), z))

        return tick

    def _tick_ender(self, paced: bool) -> Callable[[float, float, float, float], None]:
        """end(now_s, z, v, a): the end of the tick at now_s (s), a Python tick's or a compiled span's last: what the
        firmware queued goes out with the plant's truth (z m, v m/s, z'' m/s^2), sent now when paced, else held
        for the next link period; then its events to the SITL's part and the planes, with the snapshot when due."""
        autopilot, home = self.autopilot, self.autopilot.config.position.home
        drain_outgoing, drain_events = autopilot.drain_outgoing, autopilot.drain_events
        send_outgoing, held, on_events = self._send_outgoing, self._held, self._on_events
        publish, has_planes = self.planes.publish, len(self.planes) > 0

        def end(now_s: float, z: float, v: float, a: float) -> None:
            outgoing = drain_outgoing()
            if outgoing:
                outgoing = with_truth(outgoing, z, v, a, home)
                if paced:
                    send_outgoing(outgoing)
                else:
                    held.extend(outgoing)
            events = drain_events()
            if events:
                on_events(events)
            if has_planes:
                publish(now_s, events)

        return end

    def _record_pace(self, now_us: int, ticks: int, since_s: float) -> None:
        """Paced, note the tick at now_us (or ticks ticks, the last at now_us) as started (Pacer.record), and warn
        the operators when the speedup is not held."""
        pacer = self.pacer
        shortfall = pacer.record(now_us, ticks, since_s)
        if shortfall is not None:
            text = shortfall_text(shortfall)
            log.warning("%s over the last %.1f s (wall); deadline misses so far: %d", text, shortfall.window_s,
                        pacer.stats.misses)
            self._send(mavlink2.MAVLink_statustext_message(mavlink2.MAV_SEVERITY_WARNING, text.encode()), None)

    def _on_events(self, events: list[dict]) -> None:
        """The SITL's part in the firmware's events: the payload released or grabbed by the gripper."""
        for e in events:
            if e["type"] == "gripper":
                (self.faults.drop_payload if e["action"] == "release" else self.faults.grab_payload)()

    def _send(self, msg: object, link: int | None) -> None:
        self.links.send_all([(msg, link)])

    def _serve(self) -> None:
        """Feed every waiting frame to the firmware, send its replies to the link it came on and what it
        queued for everyone (e.g. the PARAM_VALUE after a PARAM_SET) right away, not at the next tick."""
        received = self.links.poll()
        if not received:
            return
        now_s = self.now_us / US_PER_S
        record, autopilot, sysid, dropped = self.links.record, self.autopilot, self.sysid, self.transport.dropped
        replies: list = []
        for rx in received:
            if record is not None:
                record(rx.raw)
            if getattr(rx.msg, "target_system", 0) not in (0, sysid):  # the firmware ignores it; counted here
                dropped["wrong_target"] += 1
            replies.extend((reply, rx.link) for reply in autopilot.handle_message(rx.msg, rx.link, now_s))
        self._send_outgoing(replies + autopilot.drain_outgoing())

    def _serve_unpaced(self) -> None:
        """Unpaced, the links once a link period of wall time: the frames held since then sent first (a reply
        must not overtake the state before it), then the stations served."""
        if time.perf_counter() >= self._next_link_s:
            self._flush_held()
            self._serve()
            self._next_link_s = time.perf_counter() + UNPACED_LINK_PERIOD_S

    def _send_outgoing(self, outgoing: list) -> None:
        """Send what the firmware queued; its NAMED_VALUE_FLOAT stream also carries the SITL's RX_DROP count."""
        if any(msg.id == _NAMED_VALUE_FLOAT and link is None for msg, link in outgoing):
            outgoing = [*outgoing, (rx_drops.named_value(self.transport.dropped, self.now_us // 1000), None)]
        if outgoing:
            self.links.send_all(outgoing)

    def _flush_held(self) -> None:
        """Send the frames an unpaced loop queued since the last link period: every tick's frames to a station
        would each wake it, a system call that costs more than the tick (docs/sitl.md)."""
        if self._held:
            batch = list(self._held)
            self._held.clear()  # cleared first: a send that fails is not retried on the way out
            self._send_outgoing(batch)

    def _wait(self, timeout_s: float) -> None:
        if self.links.wait(timeout_s):
            self._serve()

    def _housekeeping(self) -> None:
        """Slow chores every sitl.params_save_interval_s (wall): the bad-frame report, the links' own (tlog
        flushed, silent stations forgotten), parameters and mission saved."""
        self._report_bad_frames()
        self.links.chores(self._peer_timeout_s)
        changed = self.autopilot.drain_changed_params()
        if changed:
            self.planes.set_params(self.autopilot.param_values())
        if self.kept.update(changed, self.autopilot.mission_items()):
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
        problem = self.kept.save()
        if problem is not None:
            log.warning("%s", problem)

    def _housekeeping_safely(self) -> None:
        """On the way out: the frames still queued sent, then the chores (state saved, tlog flushed), each
        attempted whatever the other did."""
        for what, chore in (("sending the queued frames", self._flush_held), ("saving state", self._housekeeping)):
            try:
                chore()
            except Exception as exc:  # noqa: BLE001 - best effort on the way out; the cause is logged
                log.error("%s at exit failed: %s: %s", what, type(exc).__name__, exc)

    def figures(self) -> dict:
        """How the run went, as `--summary-json` writes it (uvsitl.sitl.summary.run_figures)."""
        return run_figures(self.options.speedup, self.pacer, self.now_us, self.transport, self.links.zenoh_link)

    def close(self) -> None:
        """Flush and release everything (idempotent)."""
        self.links.close()
