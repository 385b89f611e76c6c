"""The firmware rig with the SITL's fault layer: the plant receives FaultInjector.force_n, the firmware its readings.

Same composition as uvsitl.sitl.vehicle's loop (uvsitl.world.plant.integrate under a zero-order-hold force, one
DepthSensor wrapped by uvsitl.world.faults.FaultInjector), without sockets or clocks; SIM_* faults are set by
PARAM_SET from the rig's pymavlink GCS, as a ground station would.
"""

from __future__ import annotations

from tests.support.firmware_rig import Rig
from uvsitl.world.faults import FaultInjector
from uvsitl.world.plant import integrate
from uvsitl.world.sensors import DepthSensor, DepthSensorModel


class FaultRig(Rig):
    """Rig whose step goes through uvsitl.world.faults (physics_steps RK4 steps per autopilot tick)."""

    def __init__(self, **kw) -> None:
        super().__init__(**kw)
        self.faults = FaultInjector(DepthSensor(DepthSensorModel()), self.ap, self.config.power.thrusters,
                                     self.config.vehicle.N)

    def step(self) -> None:
        self.thrust = self.ap.tick(self.faults.read(self.t, self.z, self.v))
        self.trace.append((self.t, self.z, self.v, self.thrust))
        h = self.dt / self.physics_steps
        self.z, self.v, _ = integrate(self.t, self.z, self.v, self.faults.force_n(self.thrust, self.t), h,
                                      self.physics_steps, self.plant.row, self.plant_state)
        self.k += 1
        self.t = self.k * self.dt
        self._drain()
