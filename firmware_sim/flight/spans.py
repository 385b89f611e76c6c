"""The autopilot's side of compiled spans: which coming ticks are nothing but fast_tick's arithmetic (a quiet
window, handed out as float rows), and taking the state back once a shell has flown some of them compiled.

A shell (uvsitl.sitl.fast_loop) asks quiet_window, runs fast_tick on each tick with the plant between, and gives
the rows back to absorb_span, which leaves the firmware as tick() would have after those ticks: the scheduled
tasks due among them run there on the checkpoints their ticks left, and should one act (a failsafe), that tick
is finished as tick() finishes it and the ticks after it are void.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence
from typing import NamedTuple, Protocol

import numpy as np

from firmware_sim.control.energy import PowerTable
from firmware_sim.control.guidance import Guidance
from firmware_sim.control.smc_watch import SmcWatch
from firmware_sim.control.trajectory import SEGMENT
from firmware_sim.estimation.battery import Battery
from firmware_sim.estimation.depth_estimate import ALPHA_BETA, FILTER, DepthEstimator, FilterState
from firmware_sim.estimation.rangefinder import in_range
from firmware_sim.flight.depth_control import DepthControl
from firmware_sim.flight.fast_tick import PSC_STATE, SETTINGS, SPAN, SpanSettings, SpanState
from firmware_sim.flight.flight_modes import FlightMode
from firmware_sim.gcs.mission_link import MissionLink
from firmware_sim.gcs.streams import StreamScheduler
from firmware_sim.model import ControllerConfig
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.vehicle.outbox import Outbox
from firmware_sim.vehicle.params import ParamTable
from firmware_sim.vehicle.readings import SensorReading
from firmware_sim.vehicle.scheduler import Scheduler
from firmware_sim.vehicle.state import VehicleState

_NO_PLAN = np.zeros((1, SEGMENT.size))  # the table a disarmed SMC's quiet window hands fast_tick (never read)
# a SPAN row's battery, reference and SMC integral, each read in one call (at every checkpoint)
_BATTERY = operator.itemgetter(SPAN.energy_j, SPAN.consumed_mah, SPAN.current_a, SPAN.voltage_v)
_REFERENCE = operator.itemgetter(SPAN.z_d_m, SPAN.v_d_mps, SPAN.a_d_mps2, SPAN.s_mps)
_INTEGRAL = operator.itemgetter(SPAN.smc_integral_ms, SPAN.smc_integral_time_s)
_PSC = slice(*PSC_STATE)   # ArduSub's controller's state row in a SPAN row


class QuietWindow(NamedTuple):
    """Ticks that are nothing but fast_tick's arithmetic: those before until_s (s), on the rows state (SPAN) and
    settings (SETTINGS), the plan's table the SMC tracks (None: ArduSub's controller flies), the SMC design, the
    power table and ArduSub's controller's parameters psc (PSC; None: the SMC flies); the scheduled tasks are next
    due at tasks_due (s, task_periods apart: Scheduler.deadlines)."""

    until_s: float
    state: np.ndarray
    settings: np.ndarray
    table: np.ndarray | None
    design: np.ndarray
    power: PowerTable
    psc: np.ndarray | None
    tasks_due: np.ndarray
    task_periods: np.ndarray


class SpanHost(Protocol):
    """The autopilot as its spans see it: the parts fast_tick computes and the tick it would run instead."""

    config: FirmwareConfig
    state: VehicleState
    params: ParamTable
    guidance: Guidance
    estimator: DepthEstimator
    battery: Battery
    mission: MissionLink
    outbox: Outbox
    scheduler: Scheduler
    smc_watch: SmcWatch
    streams: StreamScheduler
    controller: ControllerConfig
    design: np.ndarray
    streaming: bool
    last_tick_s: float | None
    thrust_cmd_n: float
    smc_integral: tuple[float, float]
    depth_control: DepthControl

    def flight_mode(self) -> FlightMode:
        """The mode in force."""

    def after_scheduled(self) -> Sequence[Callable[[SensorReading], None]]:
        """The fast-loop tasks that follow the scheduled ones in a tick."""


class Spans:
    """quiet_window and absorb_span for one autopilot, with the settings row cached while what makes it stands,
    and the state row a span left while nothing but spans has run since: a tick moves the last tick's time off
    the row's, a message calls forget."""

    def __init__(self, host: SpanHost) -> None:
        self.host = host
        # the settings row, with what it was made of (remade when that changes)
        self._settings: tuple[tuple, np.ndarray | None] = ((), None)
        # the state row absorb_span took whole: the firmware's numbers, as quiet_window would pack them again
        self._absorbed: np.ndarray | None = None

    def forget(self) -> None:
        """A message is about to change the firmware: the state row kept is void."""
        self._absorbed = None

    def quiet_window(self, next_tick_s: float) -> QuietWindow | None:
        """The ticks from next_tick_s (s) on that fast_tick may run instead of tick(), for readings as the last's
        (healthy, no leak, a perfect velocity or an accelerometer); None when the tick at next_tick_s needs tick().

        Such ticks come before the next stream deadline (streaming; else absorb_span catches the deadlines
        up) or refusal-count roll, with no mission upload running, disarmed or tracking a plan with nothing
        else to do (the mode's quiet: GUIDED, ALT_HOLD with the stick neutral, AUTO or SURFACE before the
        arrival) by the SMC or ArduSub's controller (the depth controller's quiet: its goal set). fast_tick
        refuses the ticks it cannot do alone; the scheduled tasks due among them absorb_span runs afterwards.
        """
        ap = self.host
        st, g, est = ap.state, ap.guidance, ap.estimator
        until = min(ap.streams.next_due_s if ap.streaming else math.inf, ap.outbox.next_summary_s())
        estimate = est.filter_state
        if (until <= next_tick_s or ap.last_tick_s is None or estimate.time_s is None or not ap.mission.quiet
                or est.source == ALPHA_BETA):
            return None
        if st.rangefinder and st.range_m is not None and in_range(st.range_m, st.range_min_m, st.range_max_m):
            return None   # each good reading feeds the range filter SURFTRAK follows, which fast_tick does not run
        tracking, control = st.armed, ap.depth_control
        if tracking and (g.plan is None or not ap.flight_mode().quiet(ap) or not control.quiet(ap)):
            return None
        bat = ap.battery
        integral, integral_s = ap.smc_integral
        part = control.span_state()
        kept = self._absorbed
        fresh = kept is not None and kept[SPAN.time_s] == ap.last_tick_s  # no tick since the span that left it
        state = kept.copy() if fresh else SPAN.pack(SpanState(
            time_s=ap.last_tick_s, thrust_n=st.thrust_n, estimate=estimate, energy_j=bat.energy_j,
            consumed_mah=bat.consumed_mah, current_a=bat.current_a, voltage_v=bat.voltage_v, z_d_m=st.z_d_m,
            v_d_mps=st.v_d_mps, a_d_mps2=st.a_d_mps2, s_mps=st.s_mps, pressure_pa=st.pressure_pa,
            smc_integral_ms=integral, smc_integral_time_s=integral_s, psc_last_s=part.last_s,
            psc_period_s=part.period_s, psc=part.x))
        key = (ap.params.version, g.plan, g.arrived, tracking, est.source, part.holds)
        if self._settings[0] != key:
            ctrl = ap.controller
            settings = SETTINGS.pack(SpanSettings(
                filter=est.filter_settings(), capacity_mah=ap.params.values["BATT_CAPACITY"], cells=bat.cells,
                tracking=tracking, arrive_from_s=g.plan.t_end if tracking and not g.arrived else math.inf,
                target_m=g.target_depth_m, tolerance_m=ap.config.arrival_tolerance_m,
                watch_phi_mps=ctrl.phi if ctrl.switch == "sat" else math.inf, psc_holds=part.holds))
            self._settings = key, settings
        tasks_due, task_periods = ap.scheduler.deadlines()
        table = None if part.q is not None else g.plan.table if tracking else _NO_PLAN
        return QuietWindow(until_s=until, state=state, settings=self._settings[1], table=table, design=ap.design,
                           power=bat.power.table, psc=part.q, tasks_due=np.array(tasks_due),
                           task_periods=np.array(task_periods))

    def absorb_span(self, window: QuietWindow, first_tick_s: Callable[[float], float],
                    checkpoints: np.ndarray) -> int | None:
        """Take back the state of a quiet_window after fast_tick ran at least one of its ticks: what tick()
        would have left after the last of them. first_tick_s(t) is the time (s) of the shell's first tick at or
        after t: not streaming, the stream deadlines the ticks passed advance as at those ticks.

        checkpoints (fast_tick's SPAN rows, in order) are the ticks at which the scheduled tasks were due: they
        run here, on each row. Should they act at one (a failsafe: anything announced, the mode, arming, plan
        or stick changed), that tick is finished as tick() would have and its index returned: the ticks
        after it are void. None: the whole span stands."""
        ap = self.host
        st, g, out = ap.state, ap.guidance, ap.outbox
        self._absorbed = None
        for j, row in enumerate(checkpoints):
            t = self._take_state(row)
            before = (len(out.events), len(out.messages), st.armed, st.mode, g.plan, st.pilot_z, g.pilot)
            ap.scheduler.run_due(t)
            if (len(out.events), len(out.messages), st.armed, st.mode, g.plan, st.pilot_z, g.pilot) != before:
                self._catch_up_streams(t, first_tick_s, through_t=False)  # that tick's own: its stream task's
                reading = SensorReading(t, st.pressure_pa, st.temperature_c, st.velocity_mps)
                for task in ap.after_scheduled():
                    task(reading)
                return j
        self._catch_up_streams(self._take_state(window.state), first_tick_s, through_t=True)
        self._absorbed = window.state
        return None

    def _take_state(self, row: np.ndarray) -> float:
        """The firmware's state from a fast_tick row (SPAN), at the row's tick time (returned, s); the stream
        deadlines are _catch_up_streams' (the scheduled tasks run on the row do not read them)."""
        r = row.tolist()  # read by index, not unpacked into a SpanState: this runs at every checkpoint
        t = r[SPAN.time_s]
        estimate = FilterState._make(r[SPAN.estimate:SPAN.estimate + FILTER.size])
        ap = self.host
        st, bat = ap.state, ap.battery
        ap.outbox.now_s = ap.last_tick_s = t
        ap.outbox.roll_second()
        ap.estimator.filter_state = estimate
        st.time_s, st.pressure_pa = t, r[SPAN.pressure_pa]
        st.depth_m, st.velocity_mps, st.accel_mps2 = estimate.depth_m, estimate.velocity_mps, estimate.accel_mps2
        st.depth_healthy, st.leak = True, False
        battery = _BATTERY(r)
        bat.energy_j, bat.consumed_mah, bat.current_a, bat.voltage_v = battery
        st.energy_j, st.consumed_mah, st.current_a, st.voltage_v = battery
        st.thrust_n = ap.thrust_cmd_n = r[SPAN.thrust_n]
        if st.armed:
            st.z_d_m, st.v_d_mps, st.a_d_mps2, st.s_mps = _REFERENCE(r)
            if not math.isnan(r[SPAN.smc_integral_time_s]):   # else no SMC tick grew it (ArduSub's controller flew)
                ap.smc_integral = _INTEGRAL(r)
            ap.depth_control.absorb_span(r[SPAN.psc_last_s], r[SPAN.psc_period_s], row[_PSC])
        ap.smc_watch.reset()
        return t

    def _catch_up_streams(self, t: float, first_tick_s: Callable[[float], float], through_t: bool) -> None:
        """Not streaming, the stream deadlines of the ticks flown before t (s; through_t: and at t) advanced as
        those ticks would have (StreamScheduler.catch_up); streaming, the span ended before the next of them."""
        if not self.host.streaming:
            self.host.streams.catch_up(t, first_tick_s, through_t)
