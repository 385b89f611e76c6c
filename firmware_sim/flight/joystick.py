"""The pilot's joystick as ArduSub reads MANUAL_CONTROL (ArduSub/joystick.cpp): the gain that scales the throttle, and
the buttons' functions (BTNn_FUNCTION, BTNn_SFUNCTION with the shift button held).

The throttle z (0..1000, 500 neutral) becomes the RC throttle channel transform_manual_control_to_rc_override sets,
z * s + 1500 - 500 * s us with s = 0.8 * gain * JS_THR_GAIN, within 1100..1900 us; the modes read it back in z units
(1100 us is 0, 0.8 us a unit), so at the default gain of 0.5 full stick is 1700 us, half of the thrust or climb
rate. The gain starts at JS_GAIN_DEFAULT within JS_GAIN_MIN..MAX (Sub::init_joystick) and the gain buttons step it.

Buttons act as handle_jsbutton_press: every message while pressed, the gain ones only on the press. Arming, the
modes and the gain act; the functions of what this vehicle has not (camera mount, lights, relays, servos, trims,
input hold, video switch) do nothing, as on a vehicle without them, so InputHold and RollPitch stay 0.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from firmware_sim.vehicle.modes import Mode

SHIFT, ARM_TOGGLE, ARM, DISARM = 1, 2, 3, 4
MODE_BUTTONS: dict[int, Mode] = {5: Mode.MANUAL, 6: Mode.STABILIZE, 7: Mode.ALT_HOLD, 8: Mode.POSHOLD, 9: Mode.AUTO,
                                 10: Mode.CIRCLE, 11: Mode.GUIDED, 12: Mode.ACRO, 13: Mode.SURFTRAK}
GAIN_TOGGLE, GAIN_INC, GAIN_DEC = 41, 42, 43
BUTTONS = 16
PWM_MIN_US, PWM_MAX_US, PWM_PER_Z = 1100, 1900, 0.8


@dataclass(frozen=True)
class Press:
    """One pressed button's function, and whether it was pressed in the last message too (held)."""

    function: int
    held: bool


def initial_gain(p: Mapping[str, float]) -> float:
    """Sub::init_joystick's gain: JS_GAIN_DEFAULT within JS_GAIN_MIN..MAX (or, with several steps and a default
    outside them, the step nearest their middle), within 0.1..1."""
    low, high, steps = p["JS_GAIN_MIN"], p["JS_GAIN_MAX"], int(p["JS_GAIN_STEPS"])
    if steps == 1 or low - 0.01 < p["JS_GAIN_DEFAULT"] < high + 0.01:
        gain = min(max(p["JS_GAIN_DEFAULT"], low), high)
    else:
        gain = low + (steps // 2 - 1) * (high - low) / (steps - 1)
    return min(max(gain, 0.1), 1.0)


def throttle_z(z: int, gain: float, throttle_gain: float) -> float:
    """The throttle channel (z units, 0..1000) of MANUAL_CONTROL's z at this gain."""
    scale = PWM_PER_Z * gain * throttle_gain
    pwm = min(max(int(z * scale + 1500 - 500 * scale), PWM_MIN_US), PWM_MAX_US)   # the int16 of ArduSub's C
    return (pwm - PWM_MIN_US) / PWM_PER_Z


class Joystick:
    """The gain and the buttons pressed in the last message."""

    def __init__(self, p: Mapping[str, float]) -> None:
        self.gain = initial_gain(p)
        self._pressed = 0
        self._low_gain = False   # GAIN_TOGGLE's state

    def presses(self, buttons: int, p: Mapping[str, float]) -> list[Press]:
        """The functions of the buttons pressed in a MANUAL_CONTROL's buttons (bit n is button n), shifted while a
        shift button is among them."""
        pressed = [n for n in range(BUTTONS) if buttons & (1 << n)]
        shift = any(int(p[f"BTN{n}_FUNCTION"]) == SHIFT for n in pressed)
        key = "SFUNCTION" if shift else "FUNCTION"
        out = [Press(int(p[f"BTN{n}_{key}"]), bool(self._pressed & (1 << n))) for n in pressed]
        self._pressed = buttons
        return out

    def step_gain(self, function: int, p: Mapping[str, float]) -> str | None:
        """A gain button's new gain (k_gain_toggle, k_gain_inc, k_gain_dec) and ArduSub's text for it; None for any
        other function."""
        if function == GAIN_TOGGLE:
            self._low_gain = not self._low_gain
            self.gain = 0.5 if self._low_gain else 1.0
            return f"#Gain: {self.gain * 100:2.0f}%"
        if function not in (GAIN_INC, GAIN_DEC):
            return None
        low, high, steps = p["JS_GAIN_MIN"], p["JS_GAIN_MAX"], int(p["JS_GAIN_STEPS"])
        if steps == 1:
            self.gain = min(max(p["JS_GAIN_DEFAULT"], low), high)
        else:
            step = (high - low) / (steps - 1)
            self.gain = min(max(self.gain + (step if function == GAIN_INC else -step), low), high)
        return f"#Gain is {self.gain * 100:2.0f}%"
