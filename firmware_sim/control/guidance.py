"""Following a planned dive: the active Trajectory, the reference on it each tick, replanning and arrival, and
the reference a pilot's climb rate moves instead (firmware_sim.flight.pilot), as AC_PosControl's target does.

A new goal is planned from the current reference (z_d, v_d) while a plan is active, so replanning
mid-dive is seamless for the SMC; with no plan it starts from the estimated depth and velocity.

Each tick's reference is the compiled trajectory.reference on the plan's table at the tick's time,
the call a shell that runs many ticks compiled (uvsitl.sitl.fast_loop) makes too, so both fly the same numbers.
"""

from __future__ import annotations

import math

from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.control.planner import plan
from firmware_sim.control.trajectory import Trajectory, reference


class Guidance:
    """The active plan (None: no depth goal), whether it has arrived, and the pilot's reference."""

    def __init__(self) -> None:
        self.plan: Trajectory | None = None
        self.target_depth_m = math.nan
        self.arrived = True
        self.pilot: list[float] | None = None  # [t s, z_d m, v_d m/s] of a pilot's climb rate, None: not flown

    def clear(self) -> None:
        """No depth goal any more (disarmed, a manual mode, the pilot flying ALT_HOLD)."""
        self.plan, self.target_depth_m, self.arrived, self.pilot = None, math.nan, True, None

    def replan(self, depth_m: float, t: float, z_est: float, v_est: float, vehicle: VehicleModel,
               thrust: ThrustConfig, planner: PlannerConfig, keep_arrival: bool = False) -> Trajectory:
        """Plan to depth_m (m) at t (s) and make it the active plan; raises PlanError and changes nothing.
        keep_arrival: a goal moved, not a new one (SURFTRAK's seafloor), so an arrival already made stands."""
        z0, v0 = (z_est, v_est) if self.plan is None else self.tick_reference(t)[:2]
        traj = plan(z0, v0, depth_m, vehicle, thrust, planner, t)
        self.plan, self.target_depth_m, self.pilot = traj, float(depth_m), None
        self.arrived = keep_arrival and self.arrived
        return traj

    def tick_reference(self, t: float) -> tuple[float, float, float]:
        """(z_d, v_d, a_d) of the active plan at t (s), for a tick or a replan: trajectory.reference, compiled."""
        return reference(self.plan.table, t)

    def check_arrival(self, t: float, depth_m: float, tolerance_m: float) -> bool:
        """True once, at the first tick after the planned arrival that finds the vehicle within tolerance."""
        if self.plan is None or self.arrived or t < self.plan.t_end \
                or abs(depth_m - self.target_depth_m) > tolerance_m:
            return False
        self.arrived = True
        return True
