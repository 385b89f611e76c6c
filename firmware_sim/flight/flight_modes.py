"""The flight modes this vehicle flies, one class per ArduSub mode_*.cpp: what entering the mode does and
what it runs each fast-loop tick (ArduSub's Mode::init and Mode::run, on the depth axis only).

A mode works through the Autopilot it is given (as ArduSub's modes reach the vehicle through `sub.`):
`navigate` runs the mode's guidance (arrival, mission, completion) and may change the mode; `thrust` then
gives the vertical thrust U (N) of the mode in force. Modes are stateless: the state is the Autopilot's.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from firmware_sim.vehicle.modes import Mode
from firmware_sim.estimation.rangefinder import filter_fresh, in_range
from firmware_sim.estimation.surface_bottom import Contact, detect

if TYPE_CHECKING:
    from firmware_sim.autopilot import Autopilot


class FlightMode:
    """A mode that passes the pilot's throttle to the vertical thrusters (no depth control)."""

    controls_depth = False

    def enter(self, ap: Autopilot, t: float) -> None:
        ap._clear_plan()

    def navigate(self, ap: Autopilot, t: float) -> None:
        """The mode's guidance each tick; nothing without depth control."""

    def thrust(self, ap: Autopilot, t: float) -> float:
        ap.smc_watch.reset()
        return ap._pilot_thrust()


class ModeManual(FlightMode):
    """mode_manual.cpp: the pilot's throttle straight to the motors."""


class ModeStabilize(FlightMode):
    """mode_stabilize.cpp: attitude held (not simulated: the vehicle has no attitude), throttle as MANUAL."""


class ModeAcro(FlightMode):
    """mode_acro.cpp: body rates from the pilot, no position estimate needed; the depth axis as MANUAL."""


class DepthMode(FlightMode):
    """A mode that holds or flies to a depth: an EET plan tracked by the SMC (the paper's closed loop)."""

    controls_depth = True

    def enter(self, ap: Autopilot, t: float) -> None:
        ap._plan_goal(ap._hold_depth(), t, "hold")

    def navigate(self, ap: Autopilot, t: float) -> None:
        ap._check_arrival(t)

    def thrust(self, ap: Autopilot, t: float) -> float:
        return ap._track(t)


class ModeAltHold(DepthMode):
    """mode_althold.cpp: holds the depth it was entered at; the pilot's throttle outside THR_DZ asks a climb
    rate (PILOT_SPEED_UP / PILOT_SPEED_DN at full stick, reached at PILOT_ACCEL_Z) that the reference depth
    follows; let go, the reference stops at PILOT_ACCEL_Z and is held there. Depth goals are flown too."""

    def thrust(self, ap: Autopilot, t: float) -> float:
        rate = ap._pilot_climb_rate_mps()
        if rate != 0.0 or ap.pilot_reference is not None:
            return ap._fly_pilot_rate(t, rate)
        return ap._track(t)


class ModeGuided(DepthMode):
    """mode_guided.cpp: holds on entry, then flies each depth goal a ground station sends."""


class ModeAuto(DepthMode):
    """mode_auto.cpp: the stored mission, item by item (firmware_sim.gcs.mission's executor)."""

    def enter(self, ap: Autopilot, t: float) -> None:
        ap.mission.enter_auto(t)
        self.navigate(ap, t)
        if ap.guidance.plan is None:
            super().enter(ap, t)

    def navigate(self, ap: Autopilot, t: float) -> None:
        super().navigate(ap, t)
        ap._run_mission(t)


class ModeSurface(DepthMode):
    """mode_surface.cpp: up to the surface; there (shallower than SURFACE_DEPTH), ALT_HOLD."""

    def enter(self, ap: Autopilot, t: float) -> None:
        ap._plan_goal(0.0, t, "surface")

    def navigate(self, ap: Autopilot, t: float) -> None:
        super().navigate(ap, t)
        if ap.guidance.arrived and ap.state.depth_m < -ap.params.values["SURFACE_DEPTH"] / 100.0:
            ap._set_mode(Mode.ALT_HOLD, "surface complete")


# SURFTRAK moves its goal once the seafloor's is this far (m) from it, while a plan is flown and once it has
# ended: well above the filtered range's noise (rangefinder.filter_range: 3.5 mm for 1 % at 8 m), the second
# what is left of the filter's lag behind a move (a climb's range catching up) once the vehicle has stopped
RANGE_MOVE_M, RANGE_SETTLE_M = 0.05, 0.01
SURFACE_MARGIN_M = 0.05   # SURFTRAK at the surface: the goal at least this far below SURFACE_DEPTH (m)
BOTTOM_MARGIN_M = 0.10    # SURFTRAK on the bottom: the goal at least this far above the depth (m)


@dataclass
class RangeHold:
    """SURFTRAK's state besides its range target (VehicleState.range_target_m, which RFTarget streams): the depth
    (m) at which the pilot took over the throttle (None: not flying it), and the surface and bottom detector."""

    pilot_start_m: float | None = None
    contact: Contact = Contact()


class ModeSurftrak(ModeAltHold):
    """mode_surftrak.cpp: ALT_HOLD that keeps the distance above the seafloor it had once deeper than
    SURFTRAK_DEPTH with a good range (in RNGFND1_MIN_CM..MAX_CM, low-passed as ArduSub's terrain offset): the
    goal is the seafloor (depth + filtered range) less the target, never shallower than SURFTRAK_DEPTH, moved
    (no new plan announced, the SMC integral kept) once it is RANGE_MOVE_M off, RANGE_SETTLE_M at rest. The
    pilot's throttle flies as in ALT_HOLD; where the pilot lets go, the target moves by the depth the pilot
    changed. At the surface or on the bottom the goal is kept off it and the target reset. Without a good range
    it holds depth."""

    def enter(self, ap: Autopilot, t: float) -> None:
        super().enter(ap, t)
        ap.range_hold, ap.state.range_target_m = RangeHold(), None
        if not _range_ok(ap):
            ap._announce("statustext", "waiting for a rangefinder reading", "INFO")
        elif ap.state.depth_m <= _surftrak_depth_m(ap):
            ap._announce("statustext", f"descend below {-_surftrak_depth_m(ap):f} meters to hold range", "WARNING")

    def thrust(self, ap: Autopilot, t: float) -> float:
        st, hold, rate = ap.state, ap.range_hold, ap._pilot_climb_rate_mps()
        hold.contact = detect(hold.contact, t, st.depth_m, st.velocity_mps, st.thrust_n, ap.thrust.max_n,
                              -ap.params.values["SURFACE_DEPTH"] / 100.0)
        if rate != 0.0 or ap.pilot_reference is not None:
            if st.range_target_m is not None and hold.pilot_start_m is None:
                hold.pilot_start_m = st.depth_m
            return ap._fly_pilot_rate(t, rate)
        if st.range_target_m is not None and hold.pilot_start_m is not None:   # let go: the target follows
            _set_range_target(ap, st.range_target_m + hold.pilot_start_m - st.depth_m)
        if hold.contact.at_surface:
            _move_goal(ap, t, max(_goal_m(ap), -ap.params.values["SURFACE_DEPTH"] / 100.0 + SURFACE_MARGIN_M))
            st.range_target_m = None
        elif hold.contact.at_bottom:
            _move_goal(ap, t, min(_goal_m(ap), st.depth_m - BOTTOM_MARGIN_M))
            st.range_target_m = None
        else:
            self._follow_seafloor(ap, t)
        return ap._track(t)

    @staticmethod
    def _follow_seafloor(ap: Autopilot, t: float) -> None:
        """ModeSurftrak::update_surface_offset: with a good range, take the first target (the filtered range),
        then move the goal it gives once that is RANGE_MOVE_M off (RANGE_SETTLE_M once the plan has ended)."""
        st = ap.state
        if not _range_ok(ap):
            return
        shallowest, range_m = _surftrak_depth_m(ap), ap.range_filter.range_m
        if st.range_target_m is None and st.depth_m > shallowest:
            _set_range_target(ap, range_m)
        if st.range_target_m is None:
            return
        goal = min(max(st.depth_m + range_m - st.range_target_m, shallowest), ap.planner.max_depth_m)
        flying = ap.guidance.plan is not None and t < ap.guidance.plan.t_end
        if abs(goal - _goal_m(ap)) >= (RANGE_MOVE_M if flying else RANGE_SETTLE_M):
            _move_goal(ap, t, goal)


def _goal_m(ap: Autopilot) -> float:
    """The depth (m) the mode flies to: the plan's goal, or where the vehicle is without one."""
    return ap.guidance.target_depth_m if ap.guidance.plan is not None else ap.state.depth_m


def _move_goal(ap: Autopilot, t: float, depth_m: float) -> None:
    """Fly to depth_m (m) as a moved goal (Autopilot._plan_goal's moved), if it is not the goal already."""
    if depth_m != _goal_m(ap):
        ap._plan_goal(depth_m, t, "surftrak", moved=True)


def _range_ok(ap: Autopilot) -> bool:
    """Sub::rangefinder_alt_ok: a configured rangefinder whose reading is within RNGFND1_MIN_CM..MAX_CM and
    whose filter took a good one within the timeout."""
    st = ap.state
    return (st.rangefinder and st.range_m is not None and in_range(st.range_m, st.range_min_m, st.range_max_m)
            and filter_fresh(ap.range_filter, st.time_s))


def _surftrak_depth_m(ap: Autopilot) -> float:
    """SURFTRAK_DEPTH (cm, an altitude, negative) as a depth (m, positive down)."""
    return -ap.params.values["SURFTRAK_DEPTH"] / 100.0


def _set_range_target(ap: Autopilot, target_m: float) -> None:
    """ModeSurftrak::set_rangefinder_target_cm: a target set only deeper than SURFTRAK_DEPTH and within the
    rangefinder's limits, announced; else reset, saying why."""
    st = ap.state
    ap.range_hold.pilot_start_m = None
    if st.depth_m <= _surftrak_depth_m(ap):
        problem = f"descend below {-_surftrak_depth_m(ap):f} meters to set rangefinder target"
    elif target_m < st.range_min_m:
        problem = "rangefinder target below minimum, ignored"
    elif target_m > st.range_max_m:
        problem = "rangefinder target above maximum, ignored"
    else:
        st.range_target_m = target_m
        ap._announce("statustext", f"rangefinder target is {target_m:.2f} meters", "INFO")
        return
    st.range_target_m = None
    ap._announce("statustext", problem, "WARNING")


FLIGHT_MODES: dict[Mode, FlightMode] = {
    Mode.MANUAL: ModeManual(), Mode.STABILIZE: ModeStabilize(), Mode.ACRO: ModeAcro(),
    Mode.ALT_HOLD: ModeAltHold(), Mode.GUIDED: ModeGuided(), Mode.AUTO: ModeAuto(), Mode.SURFACE: ModeSurface(),
    Mode.SURFTRAK: ModeSurftrak(),
}
# The other ArduSub modes (CIRCLE, POSHOLD, MOTOR_DETECT) need sensors this vehicle lacks.
SUPPORTED: frozenset[Mode] = frozenset(FLIGHT_MODES)
DEPTH_CONTROLLED: frozenset[Mode] = frozenset(m for m, f in FLIGHT_MODES.items() if f.controls_depth)
