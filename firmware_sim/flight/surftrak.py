"""SURFTRAK (mode_surftrak.cpp): ALT_HOLD that holds a distance above the seafloor from the downward rangefinder,
with ArduSub's surface and bottom detector keeping the goal off both; its state (where the pilot took the
throttle, the detector) is the mode's own."""

from __future__ import annotations

from dataclasses import dataclass

from firmware_sim.estimation.rangefinder import filter_fresh, in_range
from firmware_sim.estimation.surface_bottom import Contact, detect
from firmware_sim.flight.flight_modes import ModeAltHold
from firmware_sim.flight.mode_host import ModeHost
from firmware_sim.flight.pilot import climb_rate_mps
from firmware_sim.vehicle.modes import Mode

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

    mode = Mode.SURFTRAK

    def __init__(self) -> None:
        self.hold = RangeHold()

    def enter(self, host: ModeHost, t: float) -> None:
        super().enter(host, t)
        self.hold, host.state.range_target_m = RangeHold(), None
        if not _range_ok(host):
            host.outbox.announce("statustext", "waiting for a rangefinder reading", "INFO")
        elif host.state.depth_m <= _surftrak_depth_m(host):
            host.outbox.announce("statustext", f"descend below {-_surftrak_depth_m(host):f} meters to hold range",
                                 "WARNING")

    def thrust(self, host: ModeHost, t: float) -> float:
        st, hold, rate = host.state, self.hold, climb_rate_mps(host)
        hold.contact = detect(hold.contact, t, st.depth_m, st.velocity_mps, st.thrust_n, host.thrust.max_n,
                              -host.params.values["SURFACE_DEPTH"] / 100.0)
        if rate != 0.0 or host.guidance.pilot is not None:
            if st.range_target_m is not None and hold.pilot_start_m is None:
                hold.pilot_start_m = st.depth_m
            return host.climb(t, rate)
        if st.range_target_m is not None and hold.pilot_start_m is not None:   # let go: the target follows
            _set_range_target(host, hold, st.range_target_m + hold.pilot_start_m - st.depth_m)
        if hold.contact.at_surface:
            _move_goal(host, t, max(_goal_m(host), -host.params.values["SURFACE_DEPTH"] / 100.0 + SURFACE_MARGIN_M))
            st.range_target_m = None
        elif hold.contact.at_bottom:
            _move_goal(host, t, min(_goal_m(host), st.depth_m - BOTTOM_MARGIN_M))
            st.range_target_m = None
        else:
            self._follow_seafloor(host, t)
        return host.track(t)

    def quiet(self, host: ModeHost) -> bool:
        return False

    def _follow_seafloor(self, host: ModeHost, t: float) -> None:
        """ModeSurftrak::update_surface_offset: with a good range, take the first target (the filtered range),
        then move the goal it gives once that is RANGE_MOVE_M off (RANGE_SETTLE_M once the plan has ended)."""
        st = host.state
        if not _range_ok(host):
            return
        shallowest, range_m = _surftrak_depth_m(host), host.range_filter.range_m
        if st.range_target_m is None and st.depth_m > shallowest:
            _set_range_target(host, self.hold, range_m)
        if st.range_target_m is None:
            return
        goal = min(max(st.depth_m + range_m - st.range_target_m, shallowest), host.planner.max_depth_m)
        flying = host.guidance.plan is not None and t < host.guidance.plan.t_end
        if abs(goal - _goal_m(host)) >= (RANGE_MOVE_M if flying else RANGE_SETTLE_M):
            _move_goal(host, t, goal)


def _goal_m(host: ModeHost) -> float:
    """The depth (m) the mode flies to: the plan's goal, or where the vehicle is without one."""
    return host.guidance.target_depth_m if host.guidance.plan is not None else host.state.depth_m


def _move_goal(host: ModeHost, t: float, depth_m: float) -> None:
    """Fly to depth_m (m) as a moved goal (ModeHost.plan_goal's moved), if it is not the goal already."""
    if depth_m != _goal_m(host):
        host.plan_goal(depth_m, t, "surftrak", moved=True)


def _range_ok(host: ModeHost) -> bool:
    """Sub::rangefinder_alt_ok: a configured rangefinder whose reading is within RNGFND1_MIN_CM..MAX_CM and
    whose filter took a good one within the timeout."""
    st = host.state
    return (st.rangefinder and st.range_m is not None and in_range(st.range_m, st.range_min_m, st.range_max_m)
            and filter_fresh(host.range_filter, st.time_s))


def _surftrak_depth_m(host: ModeHost) -> float:
    """SURFTRAK_DEPTH (cm, an altitude, negative) as a depth (m, positive down)."""
    return -host.params.values["SURFTRAK_DEPTH"] / 100.0


def _set_range_target(host: ModeHost, hold: RangeHold, target_m: float) -> None:
    """ModeSurftrak::set_rangefinder_target_cm: a target set only deeper than SURFTRAK_DEPTH and within the
    rangefinder's limits, announced; else reset, saying why."""
    st = host.state
    hold.pilot_start_m = None
    if st.depth_m <= _surftrak_depth_m(host):
        problem = f"descend below {-_surftrak_depth_m(host):f} meters to set rangefinder target"
    elif target_m < st.range_min_m:
        problem = "rangefinder target below minimum, ignored"
    elif target_m > st.range_max_m:
        problem = "rangefinder target above maximum, ignored"
    else:
        st.range_target_m = target_m
        host.outbox.announce("statustext", f"rangefinder target is {target_m:.2f} meters", "INFO")
        return
    st.range_target_m = None
    host.outbox.announce("statustext", problem, "WARNING")
