"""ArduSub's parameters that QGroundControl's Sub setup pages read beyond the failsafes: Tuning, Motors and the
joystick's, with ArduSub 4.7's defaults (measured on its SITL binary; parity-facts section 8).

QGroundControl reports a page's missing parameter as an error (APMTuningComponentSub.qml, APMSubMotorComponent.qml,
the joystick settings), so the vehicle has them all. What each one means here:

- Tuning (ATC_*, PSC_*, WPNAV_*, LOIT_*): stored and echoed, read by nothing while the depth axis is flown by the
  EET planner and the SMC (their own SMC_*, EET_*); attitude and horizontal position are not simulated. With
  ArduSub's depth controller flying (controller.kind ardusub), the PSC_* and MOT_THST_HOVER it reads are flown
  (psc_specs, defaults from the configuration's psc section) and WPNAV_SPEED_DN/UP and WPNAV_ACCEL_Z are GUIDED's
  and AUTO's limits for it;
- Motors (MOT_1..8_DIRECTION): read-only 1, the simulated thrusters being wired as FRAME_CONFIG says (MOTOR_DETECT,
  firmware_sim.flight.motor_detect, confirms it);
- joystick (JS_*, BTNn_FUNCTION, BTNn_SFUNCTION): JS_GAIN_* and JS_THR_GAIN scale MANUAL_CONTROL's throttle and the
  buttons act (firmware_sim.flight.joystick); JS_LIGHTS_STEPS is stored (no lights).
"""

from __future__ import annotations

from firmware_sim.control.ardusub_psc import PscParams, SpeedLimits
from firmware_sim.vehicle.param_spec import ParamSpec

# name -> ArduSub 4.7's default (SITL binary, sub.parm); stored, not flown (the module docstring)
TUNING_DEFAULTS: dict[str, float] = {
    "ATC_ANG_PIT_P": 6.0, "ATC_ANG_RLL_P": 6.0, "ATC_ANG_YAW_P": 6.0,
    "ATC_RAT_PIT_P": 0.135, "ATC_RAT_PIT_I": 0.09, "ATC_RAT_PIT_IMAX": 0.444, "ATC_RAT_PIT_D": 0.0036,
    "ATC_RAT_RLL_P": 0.135, "ATC_RAT_RLL_I": 0.09, "ATC_RAT_RLL_IMAX": 0.444, "ATC_RAT_RLL_D": 0.0036,
    "ATC_RAT_YAW_P": 0.18, "ATC_RAT_YAW_I": 0.018, "ATC_RAT_YAW_IMAX": 0.222, "ATC_RAT_YAW_D": 0.0,
    "PSC_POSXY_P": 2.5, "PSC_POSZ_P": 3.0, "PSC_VELXY_P": 5.0, "PSC_VELXY_I": 0.5, "PSC_VELXY_IMAX": 1000.0,
    "PSC_VELZ_P": 8.0, "PSC_ACCZ_P": 2.0, "PSC_ACCZ_I": 4.0, "PSC_ACCZ_D": 0.0, "PSC_ACCZ_IMAX": 500.0,
    "PSC_ACCZ_FLTD": 0.0, "PSC_ACCZ_FLTE": 20.0, "PSC_ACCZ_FLTT": 0.0,
    "WPNAV_SPEED": 100.0, "WPNAV_SPEED_UP": 250.0, "WPNAV_SPEED_DN": 150.0, "WPNAV_ACCEL": 250.0,
    "WPNAV_ACCEL_Z": 100.0, "WPNAV_RADIUS": 200.0,
    "LOIT_SPEED": 1250.0, "LOIT_ACC_MAX": 500.0, "LOIT_ANG_MAX": 0.0, "LOIT_BRK_ACCEL": 250.0,
    "LOIT_BRK_DELAY": 1.0, "LOIT_BRK_JERK": 500.0,
}
# ArduSub's depth controller's parameters: name -> (PscParams field, the parameter's value per unit of the field)
PSC_PARAMS: dict[str, tuple[str, float]] = {
    "PSC_POSZ_P": ("posz_p", 1.0), "PSC_JERK_Z": ("jerk_z", 1.0), "MOT_THST_HOVER": ("thst_hover", 1.0),
    **{f"PSC_VELZ_{g}": (f"velz_{g.lower()}", 1.0) for g in ("P", "I", "D", "FF")},
    "PSC_VELZ_IMAX": ("velz_imax", 100.0), "PSC_VELZ_FLTE": ("velz_flte_hz", 1.0),
    "PSC_VELZ_FLTD": ("velz_fltd_hz", 1.0),
    **{f"PSC_ACCZ_{g}": (f"accz_{g.lower()}", 1.0) for g in ("P", "I", "D", "FF", "IMAX")},
    **{f"PSC_ACCZ_FLT{g}": (f"accz_flt{g.lower()}_hz", 1.0) for g in ("T", "E", "D")},
}
# GUIDED's and AUTO's limits for it: name -> SpeedLimits field, in cm/s and cm/s^2
WPNAV_LIMITS: dict[str, str] = {"WPNAV_SPEED_DN": "down_mps", "WPNAV_SPEED_UP": "up_mps", "WPNAV_ACCEL_Z": "accel_mss"}
CM_PER_M = 100.0
THST_HOVER_RANGE = (0.125, 0.6875)  # AP_MotorsMulticopter's AP_MOTORS_THST_HOVER_MIN/MAX, which it constrains to
PSC_DOCS: dict[str, str] = {
    "PSC_POSZ_P": "1/s, ArduSub's depth controller: position P (sqrt controller)",
    "PSC_JERK_Z": "m/s^3, ArduSub's depth controller: the shaping's jerk",
    "MOT_THST_HOVER": "ArduSub's depth controller: the throttle (0..1) the acceleration PID works around",
    **{f"PSC_VELZ_{g}": f"ArduSub's depth controller: climb-rate PID's {what}" for g, what in (
        ("P", "P (1/s)"), ("I", "I (1/s^2)"), ("D", "D"), ("FF", "feed-forward"), ("IMAX", "I limit (cm/s^2)"),
        ("FLTE", "error filter (Hz)"), ("FLTD", "derivative filter (Hz)"))},
    **{f"PSC_ACCZ_{g}": f"ArduSub's depth controller: acceleration PID's {what}" for g, what in (
        ("P", "P (per-mille throttle per cm/s^2)"), ("I", "I"), ("D", "D"), ("FF", "feed-forward"),
        ("IMAX", "I limit (per-mille throttle)"), ("FLTT", "target filter (Hz)"), ("FLTE", "error filter (Hz)"),
        ("FLTD", "derivative filter (Hz)"))},
}
TUNING_MAX = 1e5                 # every tuning value is a gain, speed, acceleration or time: >= 0, finite
MOTORS = 8                       # MOT_n_DIRECTION QGC's Motors page reads
BUTTONS = 16                     # BTN0..15 (MANUAL_CONTROL's buttons)
BUTTON_FUNCTION_MAX = 108        # the last of ArduSub's JSButton functions (k_custom_6)
# BTNn_FUNCTION, BTNn_SFUNCTION defaults: ArduSub's (sub.parm), buttons as QGC maps a gamepad
BUTTON_DEFAULTS: dict[int, tuple[int, int]] = {1: (6, 0), 2: (8, 0), 3: (7, 0), 4: (4, 0), 5: (1, 0), 6: (3, 0),
                                               7: (21, 0), 8: (48, 0), 9: (23, 0), 10: (22, 0), 11: (42, 47),
                                               12: (43, 46), 13: (33, 45), 14: (32, 44)}


def tuning_specs(flown: frozenset[str] = frozenset()) -> list[ParamSpec]:
    """ATC_*, PSC_*, WPNAV_*, LOIT_*: QGC's Tuning page, stored (the module docstring), but for the flown names
    (psc_specs' when ArduSub's depth controller flies)."""
    return [ParamSpec(name, default, 0.0, TUNING_MAX, False,
                      "ArduSub's attitude, position and waypoint tuning: stored for QGC's Tuning page, not flown "
                      "(the SMC flies the depth axis; attitude and horizontal position are not simulated)")
            for name, default in TUNING_DEFAULTS.items() if name not in flown]


def psc_specs(psc: PscParams, guided: SpeedLimits) -> list[ParamSpec]:
    """ArduSub's depth controller's parameters (PSC_PARAMS, AC_PosControl's and AP_MotorsMulticopter's names) at
    psc's values, and WPNAV_SPEED_DN/UP, WPNAV_ACCEL_Z (cm/s, cm/s^2) at guided's: gains, limits and filters
    >= 0, MOT_THST_HOVER within what ArduPilot constrains it to."""
    specs = []
    for name, (field, scale) in PSC_PARAMS.items():
        low, high = THST_HOVER_RANGE if name == "MOT_THST_HOVER" else (0.0, TUNING_MAX)
        specs.append(ParamSpec(name, getattr(psc, field) * scale, low, high, False, PSC_DOCS[name]))
    specs += [ParamSpec(name, getattr(guided, field) * CM_PER_M, 1.0, TUNING_MAX, False,
                        f"cm/s or cm/s^2, GUIDED's and AUTO's {field[:-4]} limit of ArduSub's depth controller")
              for name, field in WPNAV_LIMITS.items()]
    return specs


def motor_specs() -> list[ParamSpec]:
    """MOT_1..8_DIRECTION: read-only 1 (the simulated thrusters are wired as the frame says)."""
    return [ParamSpec(f"MOT_{n}_DIRECTION", 1, -1, 1, True,
                      "thruster direction: 1, the simulated thrusters are wired as FRAME_CONFIG says", True,
                      choices=(-1.0, 1.0)) for n in range(1, MOTORS + 1)]


def joystick_specs() -> list[ParamSpec]:
    """JS_* and the buttons' functions (Sub::init_joystick, transform_manual_control_to_rc_override)."""
    specs = [
        ParamSpec("JS_GAIN_DEFAULT", 0.5, 0.1, 1.0, False, "the pilot's gain at boot (scales MANUAL_CONTROL)"),
        ParamSpec("JS_GAIN_MAX", 1.0, 0.2, 1.0, False, "highest gain the gain buttons reach"),
        ParamSpec("JS_GAIN_MIN", 0.25, 0.1, 0.8, False, "lowest gain the gain buttons reach"),
        ParamSpec("JS_GAIN_STEPS", 4, 1, 10, True, "gain steps between JS_GAIN_MIN and JS_GAIN_MAX"),
        ParamSpec("JS_THR_GAIN", 1.0, 0.5, 4.0, False, "throttle gain, times the pilot's gain"),
        ParamSpec("JS_LIGHTS_STEPS", 8, 1, 10, True, "lights brightness steps (stored: no lights)"),
    ]
    for n in range(BUTTONS):
        function, shifted = BUTTON_DEFAULTS.get(n, (0, 0))
        specs += [ParamSpec(f"BTN{n}_FUNCTION", function, 0, BUTTON_FUNCTION_MAX, True,
                            f"button {n}'s function (ArduSub's JSButton numbers)"),
                  ParamSpec(f"BTN{n}_SFUNCTION", shifted, 0, BUTTON_FUNCTION_MAX, True,
                            f"button {n}'s function with the shift button held")]
    return specs
