"""The depth controller the flight modes fly through, one object the autopilot composes: the EET plan tracked by
the SMC (the paper's closed loop, the default) or ArduSub's AC_PosControl vertical axis
(firmware_sim.control.ardusub_psc, controller.kind ardusub).

Both fly the same goals: guidance's (a GUIDED goal, AUTO's items, SURFACE, SURFTRAK's moved goal, the hold a mode
enters with; its EET plan is what an arrival is judged against either way) and the pilot's climb rate in ALT_HOLD
and SURFTRAK. ArduSub's controller runs at the fast loop's rate with the loop's period as its dt, as ArduSub runs
it at SCHED_LOOP_RATE; its thrust is its throttle's (ardusub_psc.thrust_command_n, which the thruster model turns
back into ArduSub's PWM).
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np

from firmware_sim.control import ardusub_psc as psc
from firmware_sim.control.ardusub_psc import STATE, PscParams
from firmware_sim.flight.mode_host import ModeHost
from firmware_sim.flight.pilot import fly_pilot_rate
from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.vehicle.params import ParamTable
from firmware_sim.vehicle.scheduler import FAST_LOOP_HZ

STOPPED_MPS, STOPPED_MSS = 1e-3, 1e-2   # the shaped climb rate (m/s) and its rate (m/s^2) that count as stopped


class DepthControl(Protocol):
    """What flies the depth axis for the modes (firmware_sim.flight.flight_modes, .surftrak), and its part of a
    compiled span (firmware_sim.flight.fast_tick), which flies its quiet ticks."""

    def engage(self, host: ModeHost, t: float, pilot_limits: bool) -> None:
        """A depth-controlled mode entered, armed, at t (s); pilot_limits: the mode's are the pilot's (ALT_HOLD's
        and the modes that fly as it does), else the waypoint navigator's."""

    def track(self, host: ModeHost, t: float) -> float:
        """Thrust U (N, + down) flying guidance's goal at t (s); a hold where the vehicle is when there is none."""

    def climb(self, host: ModeHost, t: float, rate_mps: float) -> float:
        """Thrust U (N) flying the pilot's climb rate rate_mps (m/s, + down; 0: stopping, then holding) at t (s)."""

    def params_changed(self, params: ParamTable) -> None:
        """A parameter changed."""

    def quiet(self, host: ModeHost) -> bool:
        """Tracking guidance's goal at the next tick is nothing but the arithmetic fast_tick computes."""

    def span_state(self) -> SpanPart:
        """What fast_tick carries of this controller from tick to tick, and what it reads."""

    def absorb_span(self, last_s: float, period_s: float, x: np.ndarray) -> None:
        """The state a span's tick left (SpanPart's last_s, period_s and x, a STATE row)."""


class SpanPart(NamedTuple):
    """A depth controller's part of a quiet window: ArduSub's controller's state row x (STATE, in fast_tick's
    state row), its parameters q (PSC, fast_tick's psc; None: the SMC flies), when it last ran and its step dt
    (s), whether it holds by a climb rate of 0 (althold_step) rather than flying to its goal (guided_step)."""

    holds: bool
    last_s: float
    period_s: float
    x: np.ndarray
    q: np.ndarray | None


def depth_control(config: FirmwareConfig, params: ParamTable) -> DepthControl:
    """The SMC tracker, or ArduSub's depth controller when config has its parameters (config.psc)."""
    return SmcTracking() if config.psc is None else PscTracking(config.psc, params)


class SmcTracking:
    """The EET plan's reference tracked by the SMC (Eq. 44; Autopilot.smc); the pilot's rate moves the reference
    (firmware_sim.flight.pilot)."""

    def engage(self, host: ModeHost, t: float, pilot_limits: bool) -> None:
        """Nothing of its own: the integral surface starts afresh with the mode (Autopilot._enter_mode)."""

    def track(self, host: ModeHost, t: float) -> float:
        if host.guidance.plan is None:
            host.plan_goal(host.hold_depth(), t, "hold")
        z_d, v_d, a_d = host.guidance.tick_reference(t)
        return host.smc(t, z_d, v_d, a_d)

    def climb(self, host: ModeHost, t: float, rate_mps: float) -> float:
        return fly_pilot_rate(host, t, rate_mps)

    def params_changed(self, params: ParamTable) -> None:
        """Nothing of its own: the SMC's design is the autopilot's (Autopilot._rebuild_models)."""

    def quiet(self, host: ModeHost) -> bool:
        """Always: the span's SMC refuses the ticks the per-tick path must watch (at a bound, |s| beyond phi)."""
        return True

    def span_state(self) -> SpanPart:
        """Nothing of its own: the SMC's integral and design are the autopilot's."""
        return _SMC_PART

    def absorb_span(self, last_s: float, period_s: float, x: np.ndarray) -> None:
        """Nothing of its own."""


class PscTracking:
    """ArduSub's depth controller: guidance's goal as a position target shaped and flown as GUIDED's
    guided_posvelaccel_control_run does (ardusub_psc.guided_step), the pilot's rate as ModeAlthold::control_depth
    does (althold_step); its limits the mode's (PILOT_* in ALT_HOLD and the modes that fly as it does, WPNAV_*
    otherwise). Those modes hold as ModeAlthold does, a climb rate of 0 from where they were entered (init_U_controller
    there, the shaped path stopping), until a goal comes (a ground station's, SURFTRAK's seafloor); with the stick
    let go the shaped climb rate stops, and where it has stopped is the hold's goal (a hold plan, for the
    telemetry and the modes), held the same way."""

    def __init__(self, base: PscParams, params: ParamTable) -> None:
        self.base = base                 # the parameters that are no parameter of ArduPilot's (throttle_cutoff_hz)
        self.q = params.psc(base).row()
        self.x = psc.new_state(self.q)
        self.params = params
        self.pilot_limits = False        # the limits set are the pilot's
        self.goal_m = math.nan           # the goal handed to the shaping (m, down); nan: none since engaged
        self.entry_m = math.nan          # where the mode began holding when engaged (m, down): its own hold's goal
        self.rate_hold = False           # holding by a climb rate of 0 (ALT_HOLD's way), not shaping to goal_m
        self.last_s = math.nan           # when the controller last ran (s)
        self.period_s = 1.0 / FAST_LOOP_HZ   # the loop's period, its dt when it runs twice at one time

    def engage(self, host: ModeHost, t: float, pilot_limits: bool) -> None:
        """init_U_controller where the estimate is, the throttle the present thrust's (no step in the motors), the
        mode's limits set."""
        st, x = host.state, self.x
        x[STATE.throttle_in] = x[STATE.throttle_filt] = throttle_of(st.thrust_n, host.thrust.max_n, host.thrust.min_n)
        self.pilot_limits = self.rate_hold = pilot_limits
        psc.engage(self.params.psc_limits(self.pilot_limits), st.depth_m, st.velocity_mps, st.accel_mps2, self.q, x)
        self.goal_m, self.entry_m, self.last_s = math.nan, host.hold_depth(), t

    def track(self, host: ModeHost, t: float) -> float:
        g = host.guidance
        if g.plan is None:
            host.plan_goal(host.hold_depth(), t, "hold")
        if g.target_depth_m != self.goal_m:
            # the mode's own hold, or a goal now (a goal given with the mode, before its first tick, too)
            self.rate_hold = self.rate_hold and math.isnan(self.goal_m) and g.target_depth_m == self.entry_m
            self.goal_m = g.target_depth_m
            psc.set_depth_goal(self.goal_m, self.x)
        st, dt, max_n, min_n = host.state, self._dt(t), host.thrust.max_n, host.thrust.min_n
        if self.rate_hold:
            u = psc.althold_step(0.0, st.depth_m, st.velocity_mps, st.accel_mps2, dt, max_n, min_n, self.q, self.x)
        else:
            u = psc.guided_step(st.depth_m, st.velocity_mps, st.accel_mps2, dt, max_n, min_n, self.q, self.x)
        self._report(host)
        return float(u)

    def climb(self, host: ModeHost, t: float, rate_mps: float) -> float:
        g, st, x = host.guidance, host.state, self.x
        if g.pilot is None:
            host.clear_plan()
            self.goal_m = math.nan
        u = psc.althold_step(-rate_mps, st.depth_m, st.velocity_mps, st.accel_mps2, self._dt(t), host.thrust.max_n,
                             host.thrust.min_n, self.q, x)
        g.pilot = [t, -x[STATE.pos_desired], -x[STATE.vel_desired]]
        if rate_mps == 0.0 and abs(x[STATE.vel_desired]) < STOPPED_MPS and abs(x[STATE.accel_desired]) < STOPPED_MSS:
            g.pilot = None
            host.plan_goal(min(max(-x[STATE.pos_desired], 0.0), host.planner.max_depth_m), t, "hold")
            self.goal_m, self.rate_hold = g.target_depth_m, True
            psc.set_depth_goal(self.goal_m, x)
        self._report(host)
        return float(u)

    def params_changed(self, params: ParamTable) -> None:
        """The gains and the limits again from the parameters (the controller's state kept, as ArduPilot's is)."""
        self.q[:] = params.psc(self.base).row()
        limits = params.psc_limits(self.pilot_limits)
        psc.set_limits(limits.down_mps, limits.up_mps, limits.accel_mss, self.q, self.x)

    def quiet(self, host: ModeHost) -> bool:
        """The goal handed to the shaping is guidance's (a new one is set by track, in Python)."""
        return host.guidance.target_depth_m == self.goal_m

    def span_state(self) -> SpanPart:
        return SpanPart(holds=self.rate_hold, last_s=self.last_s, period_s=self.period_s, x=self.x, q=self.q)

    def absorb_span(self, last_s: float, period_s: float, x: np.ndarray) -> None:
        self.last_s, self.period_s = last_s, period_s
        self.x[:] = x

    def _dt(self, t: float) -> float:
        """The controller's step (s): the time since it last ran, or the loop's period when it runs again at once."""
        if t > self.last_s:
            self.period_s = t - self.last_s
        self.last_s = t
        return self.period_s

    def _report(self, host: ModeHost) -> None:
        """The shaped path (down positive) as the reference the telemetry reports; no sliding variable (0)."""
        st, x = host.state, self.x
        st.z_d_m, st.v_d_mps, st.a_d_mps2 = -x[STATE.pos_desired], -x[STATE.vel_desired], -x[STATE.accel_desired]
        st.s_mps = 0.0


# what an SMC's span carries of ArduSub's controller: a state row, never read, and no parameters
_SMC_PART = SpanPart(holds=False, last_s=math.nan, period_s=0.0, x=np.zeros(STATE.size), q=None)


def throttle_of(thrust_n: float, max_n: float, min_n: float) -> float:
    """The throttle (0..1, 0.5 neutral) whose thrust_command_n is thrust_n (N, + down; max_n > 0 > min_n)."""
    b = -thrust_n / max_n if thrust_n >= 0.0 else thrust_n / min_n
    return float(np.clip(0.5 + 0.5 * b, 0.0, 1.0))
