"""The parameter table: ArduPilot-style names, defaults from FirmwareConfig, limits, and PARAM_* replies.

The SIM_* parameters are the simulator's fault injection, as in ArduPilot SITL builds: they live here so a
GCS sets them with PARAM_SET and they persist, but the firmware never reads them; uvsitl.world.faults does.

Integer parameters travel as MAV_PARAM_TYPE_INT32 with the value cast to float, as ArduPilot does
(MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST); the rest as REAL32.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace

from firmware_sim.control.ardusub_psc import PscParams, SpeedLimits
from firmware_sim.vehicle.config import STREAM_GROUPS, FirmwareConfig
from firmware_sim.vehicle.param_pages import (CM_PER_M, PSC_PARAMS, WPNAV_LIMITS, joystick_specs, motor_specs,
                                              psc_specs, tuning_specs)
from firmware_sim.vehicle.param_spec import ParamSpec
from firmware_sim.model import PLANNERS, SWITCHES, ControllerConfig, PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.estimation.rangefinder import RNGFND_TYPE_MAVLINK, RNGFND_TYPE_NONE, ROTATION_PITCH_270
from firmware_sim.control.thrusters import FIRST_VERTICAL_SERVO
from firmware_sim.control.thrusters import thrust_limits_n


NOMINAL_CELL_V = 3.7                 # V, Li-ion cell, for BATT_CAPACITY from the configured Wh
FRESH_WATER_KGM3 = 1000.0            # kg/m^3, the density of BARO_SPEC_GRAV 1.0
ARMING_CHECK_ALL, ARMING_CHECK_BARO, ARMING_CHECK_BATTERY = 1, 2, 256   # AP_Arming::ArmingChecks bits
ARMING_CHECK_MAX = (1 << 23) - 1     # every bit ArduPilot defines
BATT_MONITOR_ANALOG = 4              # AP_BattMonitor type: analog voltage and current
LEAK_PIN_DEFAULT = 27                # ArduSub's LEAK1_PIN on the Navigator board BlueOS runs on
MOTOR1_FUNCTION = 33                 # SRV_Channel::k_motor1
LAST_GCS_SERVO = 14                  # QGroundControl's Sub lights page reads SERVO5..14_FUNCTION
MAX_THRUSTERS = LAST_GCS_SERVO - FIRST_VERTICAL_SERVO + 1  # vertical thrusters: one on each output 5..14
UNKNOWN_NAMES_SHOWN = 3              # a restore's unknown names are one problem naming this many of them
PARAM_ID_LEN = 16                    # characters of a MAVLink param_id


def param_specs(cfg: FirmwareConfig) -> tuple[ParamSpec, ...]:
    """Every parameter the firmware has, defaults from cfg, in index order (sorted by name as ArduPilot lists)."""
    v, t, c, pl, fs = cfg.vehicle, cfg.thrust, cfg.controller, cfg.planner, cfg.failsafe
    capacity_mah = cfg.battery_wh / (cfg.battery_cells * NOMINAL_CELL_V) * 1000.0
    reverse_n, forward_n = thrust_limits_n(cfg.power)
    specs = [
        ParamSpec("SYSID_THISMAV", cfg.sysid, 1, 255, True, "MAVLink system id (the SITL's --sysid)", True),
        ParamSpec("SYSID_MYGCS", fs.gcs_sysid, 1, 255, True, "system id of the GCS whose heartbeat counts"),
        ParamSpec("SMC_LAMBDA", c.lam, 1e-3, 100.0, False, "1/s, sliding surface slope (Eq. 38)"),
        ParamSpec("SMC_PHI", c.phi, 1e-4, 10.0, False, "m/s, boundary layer of sat(s/phi) (Eq. 47)"),
        ParamSpec("SMC_ETA", c.eta, 1e-6, 10.0, False, "m/s^2, sliding condition margin (Eq. 46)"),
        ParamSpec("SMC_SWITCH", SWITCHES.index(c.switch), 0, 1, True, "0 sat (Eq. 47), 1 sign (Eq. 45)"),
        ParamSpec("SMC_INTEGRAL", int(c.integral), 0, 1, True,
                  "1: integral sliding surface (no steady depth offset), 0: the paper's Eq. 38"),
        ParamSpec("EET_XI", pl.xi, 0.5, 0.9999, False, "acceleration ends at xi v_m (Eq. 26)"),
        ParamSpec("EET_U1", t.u1_n, -1000.0, 1000.0, False, "N, braking thrust of a descent"),
        ParamSpec("EET_U2", t.u2_n, -1000.0, 1000.0, False, "N, cruise thrust of a descent"),
        ParamSpec("EET_CONT", int(pl.continuous), 0, 1, True, "1: cruise at xi v_m (no velocity step)"),
        ParamSpec("EET_PLANNER", PLANNERS.index(pl.kind), 0, len(PLANNERS) - 1, True,
                  "0 EET, 1 time-optimal, 2 EET with a boost"),
        ParamSpec("EET_U3", pl.boost_n, -1000.0, 1000.0, False, "N, boost thrust of a descent (EET_PLANNER 2)"),
        ParamSpec("EET_BOOST_FRAC", pl.boost_fraction, 0.0, 1.0, False,
                  "boost ends this far from start to coast-to-target speed (EET_PLANNER 2)"),
        ParamSpec("THR_DZ", 100, 0, 300, True, "PWM, throttle deadzone around 1500 (ALT_HOLD pilot input)"),
        ParamSpec("PILOT_SPEED_UP", 500, 20, 500, True, "cm/s, ALT_HOLD climb rate at full stick (within reach)"),
        ParamSpec("PILOT_SPEED_DN", 0, 0, 500, True, "cm/s, ALT_HOLD descent rate at full stick (0: PILOT_SPEED_UP)"),
        ParamSpec("PILOT_ACCEL_Z", 100, 50, 500, True, "cm/s^2, ALT_HOLD acceleration to the pilot's rate"),
        ParamSpec("THR_MIN", t.min_n, max(reverse_n, -1000.0), 0.0, False,
                  "N, lower thrust bound (up), no lower than the thrusters' reverse maximum", physical=True),
        ParamSpec("THR_MAX", t.max_n, 0.0, min(forward_n, 1000.0), False,
                  "N, upper thrust bound (down), no higher than the thrusters' forward maximum", physical=True),
        ParamSpec("VEH_A", v.A, 0.1, 1e5, False, "kg, mass plus added mass A^"),
        ParamSpec("VEH_C", v.C, 1e-3, 1e5, False, "kg/m, quadratic drag C^"),
        ParamSpec("VEH_N", v.N, -1000.0, 1000.0, False, "N, net buoyancy N^ (> 0 floats)"),
        ParamSpec("VEH_DA", v.dA, 0.0, 1e5, False, "kg, bound on |A - A^|"),
        ParamSpec("VEH_DC", v.dC, 0.0, 1e5, False, "kg/m, bound on |C - C^|"),
        ParamSpec("VEH_DN", v.dN, 0.0, 1000.0, False, "N, bound on |N - N^|"),
        ParamSpec("VEH_D", v.d, 0.0, 1000.0, False, "N, bound on the disturbance"),
        ParamSpec("FS_GCS_ENABLE", fs.gcs_enable, 0, 4, True,
                  "GCS loss: 0 off, 1 warn, 2 disarm, 3 depth hold, 4 surface"),
        ParamSpec("FS_GCS_TIMEOUT", fs.gcs_timeout_s, 0.1, 120.0, False, "s, GCS heartbeat timeout"),
        ParamSpec("FS_PILOT_INPUT", fs.pilot_input, 0, 2, True, "pilot input loss: 0 off, 1 warn, 2 disarm"),
        ParamSpec("FS_PILOT_TIMEOUT", fs.pilot_timeout_s, 0.1, 3.0, False, "s, pilot input timeout"),
        ParamSpec("FS_LEAK_ENABLE", fs.leak_enable, 0, 2, True, "leak: 0 off, 1 warn, 2 surface"),
        ParamSpec("FS_EKF_ACTION", 0, 0, 2, True, "estimator failsafe: 0 off, 1 warn, 2 disarm"),
        ParamSpec("FS_EKF_THRESH", 0.8, 0.0, 10.0, False,
                  "estimator velocity (or compass) test ratio that is bad for 2 s (EKF_STATUS_REPORT)"),
        ParamSpec("FS_PRESS_ENABLE", 0, 0, 1, True, "enclosure pressure failsafe: 0 off, 1 warn"),
        ParamSpec("FS_PRESS_MAX", 105000, 0, 500000, True,
                  "Pa, the enclosure's pressure (the board barometer, SCALED_PRESSURE) that is too high"),
        ParamSpec("FS_TEMP_ENABLE", 0, 0, 1, True, "enclosure temperature failsafe: 0 off, 1 warn"),
        ParamSpec("FS_TEMP_MAX", 62, 0, 100, True,
                  "degC, the enclosure's temperature (the board barometer's, SCALED_PRESSURE) that is too high"),
        ParamSpec("FS_DEPTH_MAX", pl.max_depth_m, 0.1, pl.max_depth_m, False,
                  "m, deepest goal accepted; deeper while armed surfaces"),
        # ArduSub's own names a GCS reads (ArduSub/Parameters.cpp, AP_Arming.cpp, AP_Baro.cpp, AP_Motors6DOF.h)
        ParamSpec("ARMING_CHECK", 1, 0, ARMING_CHECK_MAX, True,
                  "pre-arm checks, ArduPilot's bitmask: 0 none, 1 all, 2 depth sensor (baro), 256 battery"),
        ParamSpec("FRAME_CONFIG", frame_config(cfg.power.thrusters), 0, 7, True,
                  "ArduSub frame: 1 BlueROV2 (2 vertical thrusters), 2 BlueROV2 Heavy (4), 7 custom; "
                  "from energy.thrusters", True),
        ParamSpec("BARO_SPEC_GRAV", cfg.depth_sensor.water_density_kgm3 / FRESH_WATER_KGM3, 0.9, 1.1, False,
                  "specific gravity the pressure-to-depth conversion assumes (1.0 fresh, 1.024 salt water)"),
        ParamSpec("SURFACE_DEPTH", -cfg.surface_depth_m * 100.0, -100.0, 0.0, False, "cm, at the surface above this"),
        ParamSpec("BATT_CAPACITY", round(capacity_mah), 0, 1e6, True, "mAh, battery capacity"),
        ParamSpec("BATT_LOW_MAH", fs.batt_low_mah, 0, 1e6, True, "mAh remaining that is low (0 off)"),
        ParamSpec("BATT_CRT_MAH", fs.batt_crt_mah, 0, 1e6, True, "mAh remaining that is critical (0 off)"),
        ParamSpec("BATT_FS_LOW_ACT", fs.batt_low_act, 0, 3, True, "low battery: 0 none, 1 warn, 2 disarm, 3 surface"),
        ParamSpec("BATT_FS_CRT_ACT", fs.batt_crt_act, 0, 3, True, "critical battery: as BATT_FS_LOW_ACT"),
        ParamSpec("BATT_LOW_VOLT", 10.5, 0.0, 100.0, False, "V, low battery under this for BATT_LOW_TIMER (0 off)"),
        ParamSpec("BATT_CRT_VOLT", 0.0, 0.0, 100.0, False, "V, critical battery under this for BATT_LOW_TIMER (0 off)"),
        ParamSpec("BATT_LOW_TIMER", 10, 0, 120, True, "s, how long the voltage must stay under its limit"),
        ParamSpec("BATT_MONITOR", BATT_MONITOR_ANALOG, 0, 30, True,
                  "battery monitor type: 4, voltage and current (the simulated battery's)", True),
        ParamSpec("LEAK1_PIN", LEAK_PIN_DEFAULT, -1, 127, True, "leak detector pin: -1 none (leaks unseen)"),
        ParamSpec("LEAK1_LOGIC", 0, 0, 1, True,
                  "leak detector's dry level: 0 low (the simulated detector reports water itself)", True),
    ]
    specs += rangefinder_specs(cfg)
    specs += [ParamSpec(f"SERVO{n}_FUNCTION", function, 0, 200, True,
                        "output function: the vertical thrusters' motors (33 + motor - 1), 0 none; from the frame",
                        True) for n, function in servo_functions(cfg.power.thrusters).items()]
    specs += sim_specs(cfg.power.thrusters, cfg.vehicle.N)
    flown = psc_specs(cfg.psc, cfg.guided_limits) if cfg.psc is not None else []
    specs += flown + tuning_specs(frozenset(s.name for s in flown)) + motor_specs() + joystick_specs()
    specs += [ParamSpec("SR0_" + g, getattr(cfg.streams, g), 0, 400, True, "Hz, stream group rate")
              for g in STREAM_GROUPS]
    return tuple(sorted(specs, key=lambda s: s.name))


def rangefinder_specs(cfg: FirmwareConfig) -> list[ParamSpec]:
    """RNGFND1_*: the downward rangefinder (AP_RangeFinder_Params, ArduSub 4.5's names in cm); the simulated
    sonar faces down, so its orientation is fixed."""
    r = cfg.rangefinder
    return [
        ParamSpec("RNGFND1_TYPE", r.type, 0, 50, True,
                  "rangefinder type: 0 none, 10 MAVLink (a Ping on BlueOS); the only types modelled, others refused",
                  choices=(RNGFND_TYPE_NONE, RNGFND_TYPE_MAVLINK)),
        ParamSpec("RNGFND1_ORIENT", ROTATION_PITCH_270, 0, 39, True, "orientation: 25 down", True),
        ParamSpec("RNGFND1_MIN_CM", round(r.min_m * 100.0), 0, 32767, True, "cm, shortest valid reading"),
        ParamSpec("RNGFND1_MAX_CM", round(r.max_m * 100.0), 0, 32767, True, "cm, longest valid reading"),
        ParamSpec("SURFTRAK_DEPTH", -50, -500, -5, True, "cm (an altitude), SURFTRAK holds range only deeper"),
    ]


def servo_functions(thrusters: int) -> dict[int, int]:
    """SERVO5..14_FUNCTION: the vertical thrusters on outputs 5 on as ArduPilot's Motor5... (SRV_Channel function
    33 is Motor1), the rest disabled (0): this vehicle has no lights, camera mount or horizontal thrusters."""
    return {n: MOTOR1_FUNCTION + n - 1 if n < FIRST_VERTICAL_SERVO + thrusters else 0
            for n in range(FIRST_VERTICAL_SERVO, LAST_GCS_SERVO + 1)}


def frame_config(thrusters: int) -> int:
    """ArduSub's FRAME_CONFIG for a vehicle with `thrusters` vertical thrusters (sub_frame_t: 1 Vectored, the
    BlueROV2, has 2; 2 Vectored_6DOF, the BlueROV2 Heavy, has 4; 7 Custom otherwise)."""
    return {2: 1, 4: 2}.get(thrusters, 7)


def sim_specs(thrusters: int, net_buoyancy_n: float) -> list[ParamSpec]:
    """The SIM_* fault parameters (ArduPilot SITL.cpp names where one fits; docs/faults.md), all off by default."""
    return [
        ParamSpec("SIM_ENGINE_FAIL", 0, 0, (1 << thrusters) - 1, True,
                  "bitmask of the vertical thrusters SIM_ENGINE_MUL applies to"),
        ParamSpec("SIM_ENGINE_MUL", 1.0, 0.0, 1.0, False, "thrust factor of the SIM_ENGINE_FAIL thrusters (0 failed)"),
        ParamSpec("SIM_BARO_RND", 0.0, 0.0, 10.0, False, "m, std dev of white noise on the depth reading"),
        ParamSpec("SIM_BARO_GLITCH", 0.0, -100.0, 100.0, False, "m, height offset of the reading (+ reads shallower)"),
        ParamSpec("SIM_BARO_DISABLE", 0, 0, 1, True, "1: depth sensor drops out (unhealthy, stale)"),
        ParamSpec("SIM_BARO_FREEZE", 0, 0, 1, True, "1: depth reading stuck at its last value, still healthy"),
        ParamSpec("SIM_CUR_N", 0.0, -1000.0, 1000.0, False, "N, steady vertical current force (+ pushes down)"),
        ParamSpec("SIM_CUR_GUST_N", 0.0, 0.0, 1000.0, False, "N, amplitude of a sinusoidal gust on SIM_CUR_N"),
        ParamSpec("SIM_CUR_GUST_T", 10.0, 0.1, 600.0, False, "s, period of the SIM_CUR_GUST_N gust"),
        ParamSpec("SIM_LEAK", 0, 0, 1, True, "1: the leak detector reports water"),
        ParamSpec("SIM_BUOYANCY", net_buoyancy_n, -1000.0, 1000.0, False,
                  "N, the plant's net buoyancy N (+ up, as SIM_Submarine); default the configured vehicle.N"),
    ]


@dataclass(frozen=True)
class CrossCheck:
    """A rule over several parameters: names it reads, holds(values) -> bool, message when it fails."""

    names: tuple[str, ...]
    holds: Callable[[Mapping[str, float]], bool]
    message: str


CROSS_CHECKS: tuple[CrossCheck, ...] = (
    CrossCheck(("THR_MIN", "THR_MAX"), lambda p: p["THR_MIN"] < p["THR_MAX"], "THR_MIN must be below THR_MAX"),
    CrossCheck(("EET_U1", "THR_MIN", "THR_MAX"), lambda p: p["THR_MIN"] <= p["EET_U1"] <= p["THR_MAX"],
               "EET_U1 must lie within THR_MIN..THR_MAX"),
    CrossCheck(("EET_U2", "THR_MIN", "THR_MAX"), lambda p: p["THR_MIN"] <= p["EET_U2"] <= p["THR_MAX"],
               "EET_U2 must lie within THR_MIN..THR_MAX"),
    CrossCheck(("EET_U2", "VEH_N"), lambda p: p["EET_U2"] > p["VEH_N"], "EET_U2 must exceed VEH_N to descend"),
    CrossCheck(("EET_U1", "VEH_N"), lambda p: p["EET_U1"] < p["VEH_N"], "EET_U1 must be below VEH_N to ascend"),
    CrossCheck(("EET_PLANNER", "EET_U3", "EET_U2", "THR_MAX"),
               lambda p: PLANNERS[int(p["EET_PLANNER"])] != "eet-boost" or p["EET_U2"] < p["EET_U3"] <= p["THR_MAX"],
               "EET_U3 must exceed EET_U2 and not exceed THR_MAX for EET_PLANNER 2"),
)


class ParamTable:
    """Current values by name with their specs; PARAM_VALUE messages; changes to persist.

    version counts every change of a value, so a reader (uvsitl.world.faults) re-reads the table only when it moved.
    """

    def __init__(self, specs: tuple[ParamSpec, ...]) -> None:
        self.specs = {s.name: s for s in specs}
        self.names = tuple(s.name for s in specs)
        self._index = {name: i for i, name in enumerate(self.names)}
        self.values: dict[str, float] = {s.name: float(s.default) for s in specs}
        self._changed: dict[str, float] = {}
        self.version = 0

    def __len__(self) -> int:
        return len(self.names)

    def problem(self, name: str, value: float) -> str | None:
        """Why setting name to value (the others as they are) is refused, or None if it is fine."""
        issue = self._own_problem(name, value)
        if issue is not None:
            return issue
        candidate = {**self.values, name: float(value)}
        return next((c.message for c in CROSS_CHECKS if not c.holds(candidate)), None)

    def _own_problem(self, name: str, value: float) -> str | None:
        """Why value is refused for name on its own (unknown, read-only, not finite, not an integer, out of range)."""
        spec = self.specs.get(name)
        if spec is None:
            return f"Unknown parameter {name}"
        if spec.read_only and value != self.values[name]:
            return f"{name} is read-only"
        if not math.isfinite(value):
            return f"{name}: not a finite number"
        if spec.integer and value != round(value):
            return f"{name}: must be an integer"
        if spec.physical and value > spec.max:
            return f"{name} {value:g} N above the thrusters' {spec.max:.1f} N"
        if spec.physical and value < spec.min:
            return f"{name} {value:g} N below the thrusters' {spec.min:.1f} N"
        if not spec.min <= value <= spec.max:
            return f"{name}: {value:g} outside {spec.min:g}..{spec.max:g}"
        if spec.choices and value not in spec.choices:
            return f"{name}: {value:g} not modelled, only {', '.join(f'{c:g}' for c in spec.choices)}"
        return None

    def set(self, name: str, value: float, persist: bool = True) -> None:
        """Store an accepted value; persist marks it for drain_changed."""
        self.values[name] = float(value)
        self.version += 1
        if persist:
            self._changed[name] = float(value)

    def restore(self, stored: Mapping[str, float]) -> list[str]:
        """Apply a stored set at boot as a whole, whatever its order; returns one problem line per refusal.

        Each value is checked on its own first (a bad one keeps its default). The cross-checks then see the
        whole set at once, so values that depend on each other (EET_U2 11.71 with EET_PLANNER 2) restore
        together. Where the set fails a cross-check as a whole, the stored names that check reads fall back to
        their defaults, the rest is kept, and the line names them first (they survive a STATUSTEXT's 50 chars).
        Unknown names, however many (a newer firmware's, a corrupt file's), are one problem: their count and
        the first UNKNOWN_NAMES_SHOWN.
        """
        problems, accepted = [], {}
        unknown = [name for name in stored if name not in self.specs]
        if unknown:
            problems.append(_unknown_problem(unknown))
        for name, value in stored.items():
            if name not in self.specs:
                continue
            issue = self._own_problem(name, float(value))
            if issue is None:
                accepted[name] = float(value)
            else:
                problems.append(issue)
        candidate = {**self.values, **accepted}
        while failing := [c for c in CROSS_CHECKS if not c.holds(candidate)]:
            offending = sorted({n for c in failing for n in c.names if n in accepted})
            if not offending:
                break           # the defaults themselves fail: nothing stored to fall back from
            for n in offending:
                del accepted[n]
                candidate[n] = float(self.specs[n].default)
            problems.append(f"{','.join(offending)} at defaults: {'; '.join(c.message for c in failing)}")
        for name, value in accepted.items():
            self.values[name] = value
            self.version += 1
        return problems

    def drain_changed(self) -> dict[str, float]:
        """Values set since the last call (to persist)."""
        out, self._changed = self._changed, {}
        return out

    def index_of(self, name: str) -> int | None:
        """param_index of name, None if there is no such parameter."""
        return self._index.get(name)

    def vehicle(self) -> VehicleModel:
        """The controller's model estimates and bounds from VEH_*."""
        p = self.values
        return VehicleModel(p["VEH_A"], p["VEH_C"], p["VEH_N"], p["VEH_DA"], p["VEH_DC"], p["VEH_DN"], p["VEH_D"])

    def thrust(self) -> ThrustConfig:
        """Designed thrusts EET_U1/U2 and bounds THR_MIN/MAX."""
        p = self.values
        return ThrustConfig(p["EET_U1"], p["EET_U2"], p["THR_MIN"], p["THR_MAX"])

    def controller(self) -> ControllerConfig:
        """SMC gains from SMC_*."""
        p = self.values
        return ControllerConfig(p["SMC_LAMBDA"], p["SMC_PHI"], p["SMC_ETA"], SWITCHES[int(p["SMC_SWITCH"])],
                                bool(p["SMC_INTEGRAL"]))

    def psc(self, base: PscParams) -> PscParams:
        """ArduSub's depth controller's parameters from PSC_* and MOT_THST_HOVER (firmware_sim.vehicle.param_pages'
        PSC_PARAMS), the rest (no parameter of ArduPilot's) base's."""
        p = self.values
        return replace(base, **{field: p[name] / scale for name, (field, scale) in PSC_PARAMS.items()})

    def psc_limits(self, pilot: bool) -> SpeedLimits:
        """The depth controller's speed and acceleration limits (m/s, m/s^2): the pilot's (PILOT_SPEED_DN, 0 meaning
        PILOT_SPEED_UP, PILOT_ACCEL_Z: ALT_HOLD and SURFTRAK) or the waypoint navigator's (WPNAV_*: GUIDED, AUTO)."""
        p = self.values
        if pilot:
            return SpeedLimits((p["PILOT_SPEED_DN"] or p["PILOT_SPEED_UP"]) / CM_PER_M, p["PILOT_SPEED_UP"] / CM_PER_M,
                               p["PILOT_ACCEL_Z"] / CM_PER_M)
        return SpeedLimits(**{field: p[name] / CM_PER_M for name, field in WPNAV_LIMITS.items()})

    def planner(self) -> PlannerConfig:
        """Planner choice and its limits from EET_* and FS_DEPTH_MAX."""
        p = self.values
        return PlannerConfig(PLANNERS[int(p["EET_PLANNER"])], p["EET_XI"], bool(p["EET_CONT"]), p["FS_DEPTH_MAX"],
                             p["EET_U3"], p["EET_BOOST_FRAC"])


def _unknown_problem(names: list[str]) -> str:
    """One line for stored names the table does not have: "Unknown parameter X", or "N unknown parameters:
    A, B, C, ..." (the count first, so it survives a STATUSTEXT's 50 characters). A name that could not be
    a MAVLink param_id (unprintable, longer than 16 characters) is shown quoted and cut short."""
    shown = [name if name.isprintable() and len(name) <= PARAM_ID_LEN else reprlib.repr(name)
             for name in names[:UNKNOWN_NAMES_SHOWN]]
    if len(names) == 1:
        return f"Unknown parameter {shown[0]}"
    return f"{len(names)} unknown parameters: {', '.join(shown)}{', ...' if len(names) > len(shown) else ''}"
