"""The vertical thrusters and their battery as the plant's truth: ArduSub's mixing, the T200's dead
band, spin-up and voltage-dependent thrust, and a Li-ion pack that sags under the current.

The firmware commands a total force with its nominal model; the plant shares it equally over the vertical
thrusters and turns each share into a PWM width the way the firmware's motor output does
(firmware_sim.control.thrusters.motor_pwm_us, the mapping SERVO_OUTPUT_RAW reports: ArduSub's AP_Motors6DOF, 1500 us
neutral, +-400 us linear in the throttle, stepped over the ESC's dead band by autopilot.motor_dead_band_us), the
throttle being the share over the firmware's own thrust bound in its direction. Each T200 then gives:

* nothing within the ESC's dead band, +-25 us centred on 1500 us (the Blue Robotics Basic ESC's technical
  details, https://bluerobotics.com/store/thrusters/speed-controllers/besc30-r3/; a config key);
* beyond it, thrust growing linearly with the width up to the most the T200 gives at the battery's present
  voltage at 1100 / 1900 us: the last points of the measured forward and reverse tables (firmware_sim.control.energy,
  Blue Robotics' T200 Public Performance Data, September 2019) at 12 V and 16 V, interpolated linearly in the
  voltage (extrapolated outside 12-16 V: a full 4S pack is 16.8 V). Interpolated, not scaled: the usual
  scaling, thrust ~ (V/16)^2 at a fixed throttle, gives 2.95 kgf at 12 V where the table measured 3.71;
* a first-order spin-up towards that thrust with time constant spin_up_s (no published identification of the
  T200 was found; 0.1 s is an assumed figure of the order of a small BLDC propeller's, a config key);
* the electrical power of the thrust it gives from the measured power tables, interpolated in voltage the same
  way, plus the hotel load, drawn from the battery.

The battery: open-circuit voltage from the state of charge (a typical NMC Li-ion cell curve, 3.0 V empty to
4.2 V full, per cell; e.g. G. L. Plett, Battery Management Systems, Vol. I, Artech House 2015, ch. 2) times
the cells in series, less I R through the internal resistance (Blue Robotics' 4S 18 Ah pack publishes none;
0.04 ohm is typical for 4S6P of 18650 cells of ~35 mOhm each plus wiring). The load is a constant power P,
so I solves P = (Voc - I R) I. The thrust the next step gives is read at the voltage the last step left.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from firmware_sim.control.energy import GRAVITY, T200_CURVES, T200_REVERSE_CURVES, PowerModel, electrical_power_w
from firmware_sim.control.thrusters import PWM_NEUTRAL_US, PWM_SPAN_US, motor_pwm_us
from firmware_sim.jit import kernel
from firmware_sim.layout import layout

_motor_pwm_us = kernel(motor_pwm_us)  # the firmware's motor output, compiled for the plant's mixer
TABLE_LOW_V, TABLE_HIGH_V = 12.0, 16.0       # the voltages of the measured T200 tables
# the most one T200 gives (kgf) at 12 V and 16 V, forward (down here) and reverse (up): the tables' last points
MOST_FORWARD_KGF = (T200_CURVES["t200_12v"][0][-1], T200_CURVES["t200_16v"][0][-1])
MOST_REVERSE_KGF = (T200_REVERSE_CURVES["t200_12v"][0][-1], T200_REVERSE_CURVES["t200_16v"][0][-1])
# one T200's power (W) for its thrust (N) at 12 V and 16 V: the power tables of firmware_sim.control.energy's pieces
LOW_TABLE, HIGH_TABLE = (PowerModel(curve=name, thrusters=1, hotel_w=0.0).table for name in ("t200_12v", "t200_16v"))
# open-circuit voltage of one Li-ion cell (V) against its state of charge (0..1): a typical NMC curve
OCV_CHARGE = np.array([0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
OCV_CELL_V = np.array([3.00, 3.30, 3.45, 3.55, 3.61, 3.66, 3.72, 3.80, 3.88, 3.97, 4.07, 4.20])



@dataclass(frozen=True)
class Propulsion:
    """The thrusters and battery of a plant; thrusters 0 is the ideal plant (the commanded thrust, exactly).

    share_max_n / share_min_n (N): the firmware's thrust bound per thruster, the share that is full throttle;
    dead_band_us (us) around 1500 us; spin_up_s (s), 0: none; cells in series; capacity_ah (Ah);
    resistance_ohm (ohm); hotel_w (W) drawn besides the thrusters; charge: the state of charge at the start (0..1);
    motor_dead_band_us (us): the dead band the firmware's motor output steps over (firmware_sim.control.thrusters).
    The kernels read it as a float row (PROPULSION), a slice of the plant's.
    """

    thrusters: int = 0
    share_max_n: float = math.inf
    share_min_n: float = -math.inf
    dead_band_us: float = 25.0
    spin_up_s: float = 0.1
    cells: int = 4
    capacity_ah: float = 18.0
    resistance_ohm: float = 0.04
    hotel_w: float = 15.0
    charge: float = 1.0
    motor_dead_band_us: float = 0.0


class PlantState(NamedTuple):
    """What the plant's kernels carry from step to step besides depth and velocity (the row PLANT_STATE)."""

    thrust_each_n: float     # each thruster's, spun up so far
    charge: float            # the battery's state of charge (0..1)
    voltage_v: float         # its terminal voltage after the last step
    current_a: float


PROPULSION = layout(Propulsion)
PLANT_STATE = layout(PlantState)


@kernel
def t200_thrust_n(pwm_us: float, voltage_v: float, dead_band_us: float) -> float:
    """Steady thrust of one T200 (N, + forward) at the width pwm_us (us) and supply voltage_v (V): 0 within the
    dead band, then linear in the width up to the 1100 / 1900 us thrust at that voltage (tables interpolated)."""
    off = pwm_us - PWM_NEUTRAL_US
    beyond = abs(off) - dead_band_us
    if beyond <= 0.0:
        return 0.0
    throttle = min(beyond / (PWM_SPAN_US - dead_band_us), 1.0)
    w = (voltage_v - TABLE_LOW_V) / (TABLE_HIGH_V - TABLE_LOW_V)
    low, high = MOST_FORWARD_KGF if off > 0.0 else MOST_REVERSE_KGF
    most_n = max(low + w * (high - low), 0.0) * GRAVITY
    return throttle * most_n if off > 0.0 else -throttle * most_n


@kernel
def t200_power_w(thrust_n: float, voltage_v: float) -> float:
    """Electrical power (W) of one T200 giving thrust_n (N) at voltage_v (V): the 12 V and 16 V tables,
    interpolated linearly in the voltage."""
    low, high = electrical_power_w(thrust_n, LOW_TABLE), electrical_power_w(thrust_n, HIGH_TABLE)
    return low + (voltage_v - TABLE_LOW_V) / (TABLE_HIGH_V - TABLE_LOW_V) * (high - low)


@kernel
def open_circuit_v(charge: float, cells: float) -> float:
    """Open-circuit voltage (V) of cells Li-ion cells in series at the state of charge charge (0..1): linear
    between the table's points and its end values beyond them, as np.interp, which allocates for a scalar."""
    c = min(max(charge, OCV_CHARGE[0]), OCV_CHARGE[-1])
    j = 0
    while j + 2 < OCV_CHARGE.size and OCV_CHARGE[j + 1] <= c:
        j += 1
    slope = (OCV_CELL_V[j + 1] - OCV_CELL_V[j]) / (OCV_CHARGE[j + 1] - OCV_CHARGE[j])
    return cells * (OCV_CELL_V[j] + slope * (c - OCV_CHARGE[j]))


@kernel
def battery_current_a(power_w: float, open_v: float, resistance_ohm: float) -> float:
    """Current (A) a constant-power load power_w (W) draws from open_v (V) behind resistance_ohm (ohm): the
    smaller root of R I^2 - Voc I + P = 0; past the most the pack can give (Voc^2 / 4R), the current of that."""
    if resistance_ohm <= 0.0:
        return power_w / open_v
    disc = open_v * open_v - 4.0 * resistance_ohm * power_w
    return (open_v - math.sqrt(max(disc, 0.0))) / (2.0 * resistance_ohm)


@kernel
def pwm_of_share(share_n: float, q: np.ndarray) -> float:
    """The firmware's motor output for one thruster's share share_n (N) of the commanded force: the share over
    the firmware's bound in its direction (q a PROPULSION row) as a throttle, through motor_pwm_us."""
    throttle = share_n / q[PROPULSION.share_max_n] if share_n >= 0.0 else share_n / -q[PROPULSION.share_min_n]
    return _motor_pwm_us(throttle, q[PROPULSION.motor_dead_band_us])


@kernel
def spun_up_n(target_n: float, thrust_n: float, dt: float, spin_up_s: float) -> float:
    """One T200's thrust (N) after a step of dt (s) from thrust_n (N) towards target_n (N): the first-order
    spin-up of time constant spin_up_s (s; 0: at once)."""
    keep = math.exp(-dt / spin_up_s) if spin_up_s > 0.0 else 0.0
    return target_n + (thrust_n - target_n) * keep


@kernel
def battery_step(power_w: float, dt: float, x: np.ndarray, q: np.ndarray) -> None:
    """The battery (q, PROPULSION) over a step of dt (s) under the constant load power_w (W): the current, the
    voltage it sags to and the charge left, in the state x (PLANT_STATE), in place."""
    resistance = q[PROPULSION.resistance_ohm]
    open_v = open_circuit_v(x[PLANT_STATE.charge], q[PROPULSION.cells])
    current = battery_current_a(power_w, open_v, resistance)
    x[PLANT_STATE.current_a], x[PLANT_STATE.voltage_v] = current, open_v - current * resistance
    x[PLANT_STATE.charge] = max(x[PLANT_STATE.charge] - current * dt / (3600.0 * q[PROPULSION.capacity_ah]), 0.0)


@kernel
def propulsion_step(command_n: float, dt: float, x: np.ndarray, q: np.ndarray) -> float:
    """The total thrust (N) the thrusters (q, PROPULSION) give over a step of dt (s) under the commanded total
    force command_n (N); the state x (PLANT_STATE) is advanced over the step: the spin-up towards the thrust at
    the present voltage, then the battery under the power that thrust draws."""
    n, each = q[PROPULSION.thrusters], PLANT_STATE.thrust_each_n
    target = t200_thrust_n(pwm_of_share(command_n / n, q), x[PLANT_STATE.voltage_v], q[PROPULSION.dead_band_us])
    x[each] = spun_up_n(target, x[each], dt, q[PROPULSION.spin_up_s])
    battery_step(n * t200_power_w(x[each], x[PLANT_STATE.voltage_v]) + q[PROPULSION.hotel_w], dt, x, q)
    return n * x[each]


@kernel
def pwm_propulsion_step(pwm_us: np.ndarray, dt: float, each_n: np.ndarray, x: np.ndarray, q: np.ndarray) -> float:
    """The total thrust (N, + down) the thrusters (q) give over a step of dt (s) when each gets its own width
    pwm_us[i] (us, what an autopilot's motor outputs send; PWM above 1500 us pushes down), rather than a share
    of a commanded force: each spins up towards its own thrust at the present voltage (each_n[i], N, advanced in
    place), the battery then carries the power they draw together. The state's thrust_each_n gets their mean, so
    the state reads as the shared path's does."""
    power, total = q[PROPULSION.hotel_w], 0.0
    for i in range(pwm_us.size):
        target = t200_thrust_n(pwm_us[i], x[PLANT_STATE.voltage_v], q[PROPULSION.dead_band_us])
        each_n[i] = spun_up_n(target, each_n[i], dt, q[PROPULSION.spin_up_s])
        power += t200_power_w(each_n[i], x[PLANT_STATE.voltage_v])
        total += each_n[i]
    x[PLANT_STATE.thrust_each_n] = total / pwm_us.size
    battery_step(power, dt, x, q)
    return total


def start_state(propulsion: Propulsion) -> np.ndarray:
    """The plant state (PLANT_STATE) at rest: thrusters stopped, the battery at its starting charge."""
    open_v = open_circuit_v.py_func(propulsion.charge, propulsion.cells)
    return PLANT_STATE.pack(PlantState(thrust_each_n=0.0, charge=propulsion.charge, voltage_v=open_v, current_a=0.0))
