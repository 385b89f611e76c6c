"""What a flight mode asks of the vehicle it flies: its state, guidance and mission, and the few actions a
mode takes (plan or clear a depth goal, fly it or the pilot's climb rate, change mode), as ArduSub's modes reach `sub.`.

firmware_sim.autopilot.Autopilot implements it; the modes (firmware_sim.flight.flight_modes, .surftrak) and
the pilot's throttle (firmware_sim.flight.pilot) know nothing else of it.
"""

from __future__ import annotations

from typing import Protocol

from firmware_sim.control.guidance import Guidance
from firmware_sim.control.smc_watch import SmcWatch
from firmware_sim.estimation.rangefinder import RangeFilter
from firmware_sim.gcs.mission_link import MissionLink
from firmware_sim.model import PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.vehicle.modes import Mode
from firmware_sim.vehicle.outbox import Outbox
from firmware_sim.vehicle.params import ParamTable
from firmware_sim.vehicle.state import VehicleState


class ModeHost(Protocol):
    """The vehicle as its flight modes see it (the nominal models are the parameters' current ones)."""

    state: VehicleState
    params: ParamTable
    guidance: Guidance
    mission: MissionLink
    outbox: Outbox
    smc_watch: SmcWatch
    vehicle: VehicleModel
    thrust: ThrustConfig
    planner: PlannerConfig
    range_filter: RangeFilter | None
    previous_mode: Mode

    def clear_plan(self) -> None:
        """No depth goal: guidance, the pilot's reference and the SMC's integral cleared."""

    def plan_goal(self, depth_m: float, t: float, source: str, moved: bool = False) -> str | None:
        """Plan from the reference or the estimate to depth_m (m) at t (s); why not, or None."""

    def hold_depth(self) -> float:
        """The depth (m) to hold where the vehicle is, within the surface and FS_DEPTH_MAX."""

    def check_arrival(self, t: float) -> None:
        """Announce the arrival at the planned goal, once."""

    def run_mission(self, t: float) -> None:
        """AUTO: the mission's next command, flown or refused."""

    def track(self, t: float) -> float:
        """Thrust U (N) of the depth controller flying the plan's goal at t (s) (the SMC on its reference)."""

    def climb(self, t: float, rate_mps: float) -> float:
        """Thrust U (N) of the depth controller flying the pilot's climb rate rate_mps (m/s, + down) at t (s)."""

    def smc(self, t: float, z_d: float, v_d: float, a_d: float) -> float:
        """Thrust U (N) of the SMC on the reference (z_d m, v_d m/s, a_d m/s^2) at t (s)."""

    def set_mode(self, mode: Mode, reason: str) -> str | None:
        """Enter mode; why not, or None."""

    def disarm(self, reason: str) -> None:
        """Disarm, saying why."""
