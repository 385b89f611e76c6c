"""How fast the vehicle's clock runs against the wall clock, and the GCS heartbeat rate that follows it: a
SITL S times faster than real time must see S times the heartbeats, or its GCS failsafe fires."""

from __future__ import annotations

from dataclasses import dataclass

HEARTBEAT_VEHICLE_HZ = 2.0  # twice ArduPilot's 1 Hz, so a busy host never lets FS_GCS_TIMEOUT lapse
UNMEASURED_HEARTBEAT_HZ = 20.0  # wall Hz until the rate is measured: 2 Hz of vehicle time up to 10x


@dataclass
class TimeScale:
    """Vehicle seconds per wall second (clamped 1..1000), measured from the vehicle's time_boot_ms: first
    over 0.1 s of wall time, so a fast SITL gets fast heartbeats at once, then over 0.5 s windows."""

    scale: float = 1.0
    measured: bool = False
    reference: tuple[float, float] | None = None  # (wall s, vehicle s) the next estimate starts from

    def observe(self, wall_s: float, vehicle_s: float) -> None:
        """Take one vehicle time (s since boot) received at wall_s (monotonic s); a clock gone back restarts."""
        if self.reference is None or vehicle_s < self.reference[1]:
            self.reference = (wall_s, vehicle_s)
            return
        wall0, vehicle0 = self.reference
        if wall_s - wall0 >= (0.5 if self.measured else 0.1):
            self.scale = min(max((vehicle_s - vehicle0) / (wall_s - wall0), 1.0), 1000.0)
            self.reference = (wall_s, vehicle_s)
            self.measured = True


def heartbeat_hz(time_scale: TimeScale, fixed_hz: float | None = None) -> float:
    """Wall-clock heartbeat rate: fixed_hz if given, else 2 Hz of vehicle time (20 Hz until it is measured)."""
    if fixed_hz:
        return fixed_hz
    return HEARTBEAT_VEHICLE_HZ * time_scale.scale if time_scale.measured else UNMEASURED_HEARTBEAT_HZ
