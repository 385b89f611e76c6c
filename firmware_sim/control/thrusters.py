"""What the vertical thrusters can physically give: the thrust limits the plant saturates at.

The limits come from the configured T200 tables (firmware_sim.control.energy): each table's last point is the most
one thruster gives at that voltage, forward (the stronger direction, pushing down here) or reverse (up), and
the thrusters share the thrust equally. Two T200s at 16 V: 2 x 5.25 kgf = 103.0 N down, 2 x 4.07 kgf =
79.8 N up. The power law has no maximum, so nothing limits it. The plant's kernels
(uvsitl.world.plant.held_force) clip the thrust to these limits.
"""

from __future__ import annotations

from firmware_sim.control.energy import GRAVITY, PowerModel, max_thrust_kgf


PWM_NEUTRAL_US, PWM_SPAN_US = 1500.0, 400.0  # ArduSub's motor output: 1100..1900 us
FIRST_VERTICAL_SERVO = 5   # BlueROV2: motors 5 and 6 (and 7, 8 on the heavy frame) push vertically


def motor_pwm_us(throttle: float, dead_band_us: float) -> float:
    """A thruster's PWM width (us) for throttle in [-1, 1] (+ forward): ArduSub's linear 1500 +- 400 us
    (AP_Motors6DOF), except that a non-zero throttle starts at the edge of the ESC's dead band of dead_band_us
    (us either side of 1500), so the thrust grows from zero with the throttle instead of staying off until the
    throttle passes the band (0: ArduSub's plain mapping). Plain floats: the plant's mixer runs it compiled."""
    if throttle == 0.0:
        return PWM_NEUTRAL_US
    step = min(abs(throttle), 1.0) * (PWM_SPAN_US - dead_band_us) + dead_band_us
    return PWM_NEUTRAL_US + step if throttle > 0.0 else PWM_NEUTRAL_US - step


def thrust_limits_n(power: PowerModel) -> tuple[float, float]:
    """(most reverse, most forward) total thrust (N) of power.thrusters thrusters on power.curve; (-inf, inf)
    for the power law."""
    per_kgf = power.thrusters * GRAVITY
    return (-max_thrust_kgf(power.curve, True) * per_kgf, max_thrust_kgf(power.curve, False) * per_kgf)
