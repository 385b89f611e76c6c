"""What the vehicle does when a failsafe fires (the actions of ArduSub/failsafe.cpp), and what the failsafe monitor
(firmware_sim.vehicle.failsafe) is given to look at: the autopilot's scheduled failsafe task composes them."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

from firmware_sim.estimation.battery import Battery
from firmware_sim.vehicle import failsafe as fs
from firmware_sim.vehicle.failsafe import FailsafeInputs, Trip
from firmware_sim.vehicle.modes import DEPTH_CONTROLLED, Mode
from firmware_sim.vehicle.outbox import Outbox
from firmware_sim.vehicle.state import VehicleState


class FailsafeHost(Protocol):
    """The vehicle as a failsafe's action sees it."""

    state: VehicleState
    outbox: Outbox

    def set_mode(self, mode: Mode, reason: str) -> str | None:
        """Enter mode, saying why not; why not, or None."""

    def disarm(self, reason: str) -> None:
        """Disarm, saying why."""


def fill_inputs(x: FailsafeInputs, t: float, st: VehicleState, p: Mapping[str, float], battery: Battery) -> None:
    """The monitor's inputs at t (s) from the vehicle's state, parameters and battery (in place: it runs at 10 Hz)."""
    x.now_s, x.armed, x.depth_m, x.depth_healthy = t, st.armed, st.depth_m, st.depth_healthy
    x.leak = st.leak and p["LEAK1_PIN"] != -1   # no detector connected, no leak seen
    x.remaining_mah = p["BATT_CAPACITY"] - battery.consumed_mah
    x.voltage_v, x.consumed_mah = battery.voltage_v, battery.consumed_mah
    x.ekf_velocity, x.ekf_compass = st.ekf.velocity, st.ekf.compass
    x.enclosure_pa, x.enclosure_c = st.enclosure_pa, st.enclosure_c


def apply_failsafe(host: FailsafeHost, trip: Trip) -> None:
    """A failsafe's text (an event alone when it has none: the EKF's, inside its warning period) and action; a
    refused mode change has said why (set_mode)."""
    kind = "statustext" if trip.kind.endswith("_warning") else "failsafe"
    if trip.text:
        host.outbox.announce(kind, trip.text, trip.severity, failsafe=trip.kind, action=trip.action)
    else:
        host.outbox.event(kind, f"{trip.kind} failsafe", trip.severity, failsafe=trip.kind, action=trip.action)
    if trip.action in (fs.NEUTRAL, fs.NEUTRAL_DISARM):
        host.state.pilot_z = 500.0
    if trip.action in (fs.DISARM, fs.NEUTRAL_DISARM):
        host.disarm(f"{trip.kind} failsafe")
    elif trip.action in (fs.HOLD, fs.SURFACE):
        mode = Mode.ALT_HOLD if trip.action == fs.HOLD else Mode.SURFACE
        problem = host.set_mode(mode, f"{trip.kind} failsafe")
        if problem is not None and trip.disarm_if_refused:
            host.disarm(f"{trip.kind} failsafe, {mode.name} failed")
    elif trip.action == fs.MANUAL and host.state.mode in DEPTH_CONTROLLED:
        host.set_mode(Mode.MANUAL, "bad depth")
