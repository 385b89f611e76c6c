"""The flight modes this vehicle flies, one class per ArduSub mode_*.cpp: what entering the mode does and
what it runs each fast-loop tick (ArduSub's Mode::init and Mode::run, on the depth axis only).

Each vehicle has its own mode objects (flight_modes()), which keep whatever state is the mode's own and fly
through the ModeHost the vehicle implements (firmware_sim.flight.mode_host), as ArduSub's modes reach the
vehicle through `sub.`: `navigate` runs the mode's guidance (arrival, mission, completion) and may change the
mode; `thrust` then gives the vertical thrust U (N) of the mode in force; `quiet` says whether this tick is
nothing but tracking the plan, so a compiled span may fly it (firmware_sim.flight.spans).
"""

from __future__ import annotations

from firmware_sim.flight.mode_host import ModeHost
from firmware_sim.flight.pilot import climb_rate_mps, pilot_thrust
from firmware_sim.vehicle.modes import DEPTH_CONTROLLED, Mode


class FlightMode:
    """A mode that passes the pilot's throttle to the vertical thrusters (no depth control)."""

    mode: Mode
    pilot_limits = False   # the depth controller's limits are the pilot's (ModeAlthold::init), else WPNAV_*

    @property
    def controls_depth(self) -> bool:
        return self.mode in DEPTH_CONTROLLED

    def enter(self, host: ModeHost, t: float) -> None:
        host.clear_plan()

    def navigate(self, host: ModeHost, t: float) -> None:
        """The mode's guidance each tick; nothing without depth control."""

    def thrust(self, host: ModeHost, t: float) -> float:
        host.smc_watch.reset()
        return pilot_thrust(host.state.pilot_z, host.thrust)

    def quiet(self, host: ModeHost) -> bool:
        """This tick is the goal flown by the depth controller and nothing else (armed, with a plan)."""
        return False


class ModeManual(FlightMode):
    """mode_manual.cpp: the pilot's throttle straight to the motors."""

    mode = Mode.MANUAL


class ModeStabilize(FlightMode):
    """mode_stabilize.cpp: attitude held (not simulated: the vehicle has no attitude), throttle as MANUAL."""

    mode = Mode.STABILIZE


class ModeAcro(FlightMode):
    """mode_acro.cpp: body rates from the pilot, no position estimate needed; the depth axis as MANUAL."""

    mode = Mode.ACRO


class DepthMode(FlightMode):
    """A mode that holds or flies to a depth: an EET plan tracked by the SMC (the paper's closed loop), or ArduSub's
    depth controller flying its goal (firmware_sim.flight.depth_control)."""

    def enter(self, host: ModeHost, t: float) -> None:
        host.plan_goal(host.hold_depth(), t, "hold")

    def navigate(self, host: ModeHost, t: float) -> None:
        host.check_arrival(t)

    def thrust(self, host: ModeHost, t: float) -> float:
        return host.track(t)


class ModeAltHold(DepthMode):
    """mode_althold.cpp: holds the depth it was entered at; the pilot's throttle outside THR_DZ asks a climb
    rate (PILOT_SPEED_UP / PILOT_SPEED_DN at full stick, reached at PILOT_ACCEL_Z) that the reference depth
    follows; let go, the reference stops at PILOT_ACCEL_Z and is held there. Depth goals are flown too."""

    mode = Mode.ALT_HOLD
    pilot_limits = True

    def thrust(self, host: ModeHost, t: float) -> float:
        rate = climb_rate_mps(host)
        if rate != 0.0 or host.guidance.pilot is not None:
            return host.climb(t, rate)
        return host.track(t)

    def quiet(self, host: ModeHost) -> bool:
        return host.guidance.pilot is None and climb_rate_mps(host) == 0.0


class ModeGuided(DepthMode):
    """mode_guided.cpp: holds on entry, then flies each depth goal a ground station sends."""

    mode = Mode.GUIDED

    def quiet(self, host: ModeHost) -> bool:
        return True


class ModeAuto(DepthMode):
    """mode_auto.cpp: the stored mission, item by item (firmware_sim.gcs.mission's executor)."""

    mode = Mode.AUTO

    def enter(self, host: ModeHost, t: float) -> None:
        host.mission.enter_auto(t)
        self.navigate(host, t)
        if host.guidance.plan is None:
            super().enter(host, t)

    def navigate(self, host: ModeHost, t: float) -> None:
        super().navigate(host, t)
        host.run_mission(t)

    def quiet(self, host: ModeHost) -> bool:
        return not host.guidance.arrived and host.mission.awaiting_arrival


class ModeSurface(DepthMode):
    """mode_surface.cpp: up to the surface; there (shallower than SURFACE_DEPTH), ALT_HOLD."""

    mode = Mode.SURFACE

    def enter(self, host: ModeHost, t: float) -> None:
        host.plan_goal(0.0, t, "surface")

    def navigate(self, host: ModeHost, t: float) -> None:
        super().navigate(host, t)
        if host.guidance.arrived and host.state.depth_m < -host.params.values["SURFACE_DEPTH"] / 100.0:
            host.set_mode(Mode.ALT_HOLD, "surface complete")

    def quiet(self, host: ModeHost) -> bool:
        return not host.guidance.arrived
