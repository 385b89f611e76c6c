"""The configuration's limits: a rule per key, the rules across keys, and for every key that is the default of a
firmware parameter, that parameter's limits as its ParamSpec states them (firmware_sim.vehicle.params), so the
configuration and a ground station's PARAM_SET are held to one table.

Each check returns the key it is about and the reason, worded for the configuration (the key, its value, what is
allowed); uvsitl.config names the file and line.
"""

from __future__ import annotations

import math
import reprlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

from firmware_sim.control.ardusub_psc import PscParams
from firmware_sim.control.energy import CURVES
from firmware_sim.estimation.ardusub_depth import READ_S
from firmware_sim.vehicle.config import STREAM_GROUPS
from firmware_sim.model import PLANNERS, SWITCHES
from firmware_sim.vehicle.param_pages import CM_PER_M, PSC_PARAMS
from firmware_sim.vehicle.params import FRESH_WATER_KGM3, MAX_THRUSTERS, ParamSpec

CONTROLLERS = ("smc", "ardusub")  # controller.kind: the paper's SMC, ArduSub's depth controller (the psc section)
SENSINGS = ("sitl", "truth")  # psc.sensing: the depth ArduSub's SITL sees, the plant's
Key = tuple[str, str]  # (section, key)
Problem = tuple[Key, str]  # the key a check is about and why it fails


def _positive(x: Any) -> bool:
    return x > 0


def _non_negative(x: Any) -> bool:
    return x >= 0


def _one_of(*choices: str) -> Callable[[Any], bool]:
    def check(x: Any) -> bool:
        return x in choices

    check.__doc__ = "one of " + ", ".join(choices)
    return check


def _endpoints(x: Any) -> bool:
    return all(isinstance(e, str) and e for e in x)


def _home_ok(x: Any) -> bool:
    """[lat, lon, alt, yaw]: four finite numbers, latitude and longitude on the globe."""
    numbers = isinstance(x, list) and len(x) == 4 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in x)
    return numbers and abs(x[0]) <= 90 and abs(x[1]) <= 180


def _choices(names: tuple[str, ...]) -> str:
    """The allowed names as a message says them: a or b; one of a, b, c."""
    return " or ".join(names) if len(names) == 2 else "one of " + ", ".join(names)


# Keys whose infinity means "none" (the shipped environment.bottom_depth .inf: no bottom); every other float
# must be finite, and NaN never passes. Their RULES still judge the sign.
UNBOUNDED: frozenset[Key] = frozenset({("environment", "bottom_depth")})

# (section, key) -> (check, what the check means), for the keys that are no firmware parameter's default
RULES: dict[Key, tuple[Callable[[Any], bool], str]] = {
    ("controller", "kind"): (_one_of(*CONTROLLERS), _choices(CONTROLLERS)),
    **{("psc", f.name): (_non_negative, ">= 0") for f in fields(PscParams)
       if f.name not in {field for field, _ in PSC_PARAMS.values()}},   # the rest are ArduSub's parameters
    ("psc", "sensing"): (_one_of(*SENSINGS), _choices(SENSINGS)),
    ("psc", "baro_noise_m"): (_non_negative, ">= 0 m"),
    ("psc", "baro_spec_grav"): (_positive, "> 0"),
    ("psc", "estimate_tc_s"): (_positive, "> 0 s"),
    ("psc", "height_delay_s"): (lambda x: 0.0 <= x < READ_S, f"in [0, {READ_S}) s"),
    ("energy", "curve"): (_one_of(*CURVES), _choices(CURVES)),
    ("energy", "thrusters"): (lambda x: 1 <= x <= MAX_THRUSTERS, f"in [1, {MAX_THRUSTERS}] (outputs 5..14)"),
    ("energy", "power_law_k"): (_positive, "> 0"),
    ("energy", "power_law_exponent"): (_positive, "> 0"),
    ("energy", "hotel_w"): (_non_negative, ">= 0"),
    ("energy", "battery_wh"): (_positive, "> 0"),
    ("uncertainty", "a"): (lambda x: 0 <= x < 1, "in [0, 1)"),
    ("uncertainty", "disturbance"): (_non_negative, ">= 0"),
    ("payload", "weight"): (_non_negative, ">= 0 N"),
    ("simulate", "dt"): (lambda x: 0 < x <= 0.1, "in (0, 0.1] s"),
    ("simulate", "settle_time"): (_non_negative, ">= 0"),
    ("sitl", "physics_hz"): (lambda x: 1 <= x <= 100_000, "in [1, 100000] Hz"),
    ("sitl", "autopilot_hz"): (lambda x: 1 <= x <= 10_000, "in [1, 10000] Hz"),
    ("sitl", "speedup"): (_positive, "> 0"),
    ("sitl", "miss_tolerance_s"): (_positive, "> 0"),
    ("sitl", "max_lag_s"): (_positive, "> 0"),
    ("sitl", "report_interval_s"): (_positive, "> 0"),
    ("sitl", "max_peers"): (lambda x: x >= 1, ">= 1"),
    ("sitl", "peer_timeout_s"): (_positive, "> 0"),
    ("sitl", "params_save_interval_s"): (_positive, "> 0"),
    ("sitl", "plain_python_max_speedup"): (lambda x: x >= 0.0, ">= 0"),
    ("sensors", "gravity"): (_positive, "> 0"),
    ("sensors", "atmosphere_pa"): (_non_negative, ">= 0"),
    ("sensors", "pressure_noise_pa"): (_non_negative, ">= 0"),
    ("sensors", "pressure_step_pa"): (_non_negative, ">= 0 (0: not quantised)"),
    ("sensors", "accel_noise_density"): (_non_negative, ">= 0"),
    ("sensors", "accel_bias_mps2"): (math.isfinite, "a finite acceleration in m/s^2"),
    ("sensors", "accel_bias_std_mps2"): (_non_negative, ">= 0"),
    ("simulate", "arrival_tolerance"): (_positive, "> 0"),
    ("zenoh", "mode"): (_one_of("peer", "client"), "peer or client"),
    ("zenoh", "listen"): (_endpoints, "a list of endpoint strings"),
    ("zenoh", "connect"): (_endpoints, "a list of endpoint strings"),
    ("zenoh", "prefix"): (lambda x: bool(x) and not any(c in x for c in "*$?#"), "a key expression without wildcards"),
    ("zenoh", "rate_hz"): (lambda x: 0 < x <= 1000, "in (0, 1000] Hz"),
    ("zenoh", "mavlink_prefix"): (lambda x: not any(c in x for c in "*$?#"),
                                  'a key expression without wildcards, or "" for none'),
    ("zenoh", "connect_timeout_s"): (_positive, "> 0"),
    ("foxglove", "rate_hz"): (lambda x: 0 < x <= 1000, "in (0, 1000] Hz"),
    ("autopilot", "battery_cells"): (lambda x: 1 <= x <= 24, "in 1..24"),
    ("autopilot", "arrival_tolerance"): (_positive, "> 0"),
    ("autopilot", "motor_dead_band_us"): (lambda x: 0 <= x < 400, "in [0, 400) us"),
    ("autopilot", "velocity_filter_alpha"): (lambda x: 0 < x < 1, "in (0, 1)"),
    ("autopilot", "accel_filter_tau"): (_positive, "> 0"),
    ("autopilot", "inertial_nav_tc"): (lambda x: 0.05 <= x <= 100, "in [0.05, 100] s"),
    ("environment", "bottom_depth"): (_positive, "> 0 m (.inf: no bottom)"),
    ("environment", "current_n"): (math.isfinite, "a finite force in N"),
    ("environment", "wave_height_m"): (lambda x: 0 <= x <= 20, "in [0, 20] m"),
    ("environment", "wave_period_s"): (lambda x: 1 <= x <= 30, "in [1, 30] s"),
    ("environment", "wave_gamma"): (lambda x: 1 <= x <= 10, "in [1, 10]"),
    ("environment", "wave_components"): (lambda x: 1 <= x <= 1000 and x == int(x), "a whole number in 1..1000"),
    ("thrusters", "dead_band_us"): (lambda x: 0 <= x < 400, "in [0, 400) us"),
    ("thrusters", "spin_up_s"): (lambda x: 0 <= x <= 10, "in [0, 10] s"),
    ("battery", "cells"): (lambda x: 1 <= x <= 24 and x == int(x), "a whole number in 1..24"),
    ("battery", "capacity_ah"): (_positive, "> 0 Ah"),
    ("battery", "internal_resistance_ohm"): (lambda x: 0 <= x <= 10, "in [0, 10] ohm"),
    ("battery", "charge"): (lambda x: 0 <= x <= 1, "in [0, 1]"),
    ("rangefinder", "noise"): (lambda x: 0 <= x < 1, "in [0, 1)"),
    ("sensors", "enclosure_warming_c"): (lambda x: 0 <= x <= 100, "in [0, 100] degC"),
    ("sensors", "enclosure_warming_s"): (_positive, "> 0 s"),
    ("position", "home"): (_home_ok, "[lat, lon, alt, yaw]: finite numbers, lat in [-90, 90] and lon in [-180, 180] "
                                     "deg, alt in m, yaw in deg"),
}


@dataclass(frozen=True)
class ParamKey:
    """A configuration key whose value is the default of firmware parameter param: the parameter's value is the
    key's times scale (rounded: to the whole number the firmware keeps), or, for a key of names, the index of
    its name; unit: the key's, for messages."""

    param: str
    unit: str = ""
    scale: float = 1.0
    names: tuple[str, ...] = ()
    rounded: bool = False

    def param_value(self, value: Any) -> float:
        """The parameter's value for the key's value."""
        if self.names:
            return float(self.names.index(value))
        try:
            scaled = value * self.scale
        except OverflowError:  # an integer beyond a double's range: beyond every parameter's limits
            return math.inf if value > 0 else -math.inf
        return float(round(scaled)) if self.rounded and math.isfinite(scaled) else scaled

    def meaning(self, spec: ParamSpec | None) -> str:
        """What the parameter's limits (spec; a key of names needs none) allow, in the key's terms, naming the
        parameter."""
        if self.names or spec is None:
            return f"{_choices(self.names)} ({self.param})"
        low, high = sorted((spec.min / self.scale + 0.0, spec.max / self.scale + 0.0))
        unit = f" {self.unit}" if self.unit else ""
        if spec.integer and not self.rounded:
            return f"a whole number in {low:g}..{high:g}{unit} ({self.param})"
        return f"in [{low:g}, {high:g}]{unit} ({self.param})"


# (section, key) -> its parameter; thrust.max before thrust.min, as the thrusters' forward limit is the first said
PARAM_KEYS: dict[Key, ParamKey] = {
    ("vehicle", "A"): ParamKey("VEH_A", "kg"),
    ("vehicle", "C"): ParamKey("VEH_C", "kg/m"),
    ("vehicle", "N"): ParamKey("VEH_N", "N"),
    ("vehicle", "dA"): ParamKey("VEH_DA", "kg"),
    ("vehicle", "dC"): ParamKey("VEH_DC", "kg/m"),
    ("vehicle", "dN"): ParamKey("VEH_DN", "N"),
    ("vehicle", "d"): ParamKey("VEH_D", "N"),
    ("controller", "lambda"): ParamKey("SMC_LAMBDA", "1/s"),
    ("controller", "phi"): ParamKey("SMC_PHI", "m/s"),
    ("controller", "eta"): ParamKey("SMC_ETA", "m/s^2"),
    ("controller", "xi"): ParamKey("EET_XI"),
    ("controller", "switch"): ParamKey("SMC_SWITCH", names=SWITCHES),
    ("planner", "kind"): ParamKey("EET_PLANNER", names=PLANNERS),
    ("planner", "max_depth"): ParamKey("FS_DEPTH_MAX", "m"),
    ("planner", "boost_thrust"): ParamKey("EET_U3", "N"),
    ("planner", "boost_fraction"): ParamKey("EET_BOOST_FRAC"),
    ("thrust", "U1"): ParamKey("EET_U1", "N"),
    ("thrust", "U2"): ParamKey("EET_U2", "N"),
    ("thrust", "max"): ParamKey("THR_MAX", "N"),
    ("thrust", "min"): ParamKey("THR_MIN", "N"),
    ("failsafe", "gcs_enable"): ParamKey("FS_GCS_ENABLE"),
    ("failsafe", "gcs_timeout"): ParamKey("FS_GCS_TIMEOUT", "s"),
    ("failsafe", "gcs_sysid"): ParamKey("SYSID_MYGCS"),
    ("failsafe", "pilot_input"): ParamKey("FS_PILOT_INPUT"),
    ("failsafe", "pilot_timeout"): ParamKey("FS_PILOT_TIMEOUT", "s"),
    ("failsafe", "leak_enable"): ParamKey("FS_LEAK_ENABLE"),
    ("failsafe", "batt_low_mah"): ParamKey("BATT_LOW_MAH", "mAh"),
    ("failsafe", "batt_low_act"): ParamKey("BATT_FS_LOW_ACT"),
    ("failsafe", "batt_crt_mah"): ParamKey("BATT_CRT_MAH", "mAh"),
    ("failsafe", "batt_crt_act"): ParamKey("BATT_FS_CRT_ACT"),
    **{("streams", g.lower()): ParamKey("SR0_" + g, "Hz") for g in STREAM_GROUPS},
    ("autopilot", "surface_depth"): ParamKey("SURFACE_DEPTH", "m", scale=-100.0),
    ("sensors", "water_density"): ParamKey("BARO_SPEC_GRAV", "kg/m^3", scale=1.0 / FRESH_WATER_KGM3),
    ("rangefinder", "min_range"): ParamKey("RNGFND1_MIN_CM", "m", scale=100.0, rounded=True),
    ("rangefinder", "max_range"): ParamKey("RNGFND1_MAX_CM", "m", scale=100.0, rounded=True),
    **{("psc", field): ParamKey(name, scale=scale) for name, (field, scale) in PSC_PARAMS.items()},
    ("psc", "speed_down"): ParamKey("WPNAV_SPEED_DN", "m/s", scale=CM_PER_M),
    ("psc", "speed_up"): ParamKey("WPNAV_SPEED_UP", "m/s", scale=CM_PER_M),
    ("psc", "accel"): ParamKey("WPNAV_ACCEL_Z", "m/s^2", scale=CM_PER_M),
}

# Checks across keys: (keys it concerns, check on the whole config, message)
CROSS_RULES: list[tuple[tuple[str, ...], Callable[[dict], bool], str]] = [
    (("thrust.min", "thrust.max"), lambda c: c["thrust"]["min"] < c["thrust"]["max"], "thrust.min must be below thrust.max"),
    (("thrust.U2",), lambda c: c["thrust"]["min"] <= c["thrust"]["U2"] <= c["thrust"]["max"],
     "thrust.U2 must lie within [thrust.min, thrust.max]"),
    (("thrust.U1",), lambda c: c["thrust"]["min"] <= c["thrust"]["U1"] <= c["thrust"]["max"],
     "thrust.U1 must lie within [thrust.min, thrust.max]"),
    (("planner.kind", "planner.boost_thrust"), lambda c: c["planner"]["kind"] != "eet-boost"
     or c["thrust"]["U2"] < c["planner"]["boost_thrust"] <= c["thrust"]["max"],
     "planner.kind eet-boost needs thrust.U2 < planner.boost_thrust <= thrust.max (pair it with the "
     "energy-optimal U2 that `uvsitl design` gives, e.g. --set thrust.U2=11.71)"),
    (("rangefinder.min_range", "rangefinder.max_range"),
     lambda c: c["rangefinder"]["min_range"] < c["rangefinder"]["max_range"],
     "rangefinder.min_range must be below rangefinder.max_range"),
]


def rule_problem(data: dict) -> Problem | None:
    """The first key of RULES whose value breaks its rule, and why."""
    for (section, key), (check, meaning) in RULES.items():
        value = data[section][key]
        if not check(value):
            return (section, key), f"'{section}.{key}' must be {meaning}, got {reprlib.repr(value)}"
    return None


def name_problem(data: dict) -> Problem | None:
    """The first key of names (PARAM_KEYS) set to a name it does not have: the parameter table is built from
    the names, so they are checked before it."""
    for (section, key), p in PARAM_KEYS.items():
        value = data[section][key]
        if p.names and value not in p.names:
            return (section, key), f"'{section}.{key}' must be {p.meaning(None)}, got {reprlib.repr(value)}"
    return None


def param_problem(data: dict, specs: Mapping[str, ParamSpec]) -> Problem | None:
    """The first key of PARAM_KEYS whose value is beyond its parameter's spec (of the parameter table this
    configuration gives the firmware): out of min..max, not a whole number for an integer, not one of its
    choices; a thrust bound beyond what the thrusters give says so."""
    for (section, key), p in PARAM_KEYS.items():
        value, spec = data[section][key], specs[p.param]
        v = p.param_value(value)
        whole = not spec.integer or p.rounded or (math.isfinite(v) and v == round(v))
        if whole and spec.min <= v <= spec.max and (not spec.choices or v in spec.choices):
            continue
        beyond = _beyond_thrusters(f"{section}.{key}", value, spec, p.unit, data["energy"]) if spec.physical else None
        return (section, key), beyond or f"'{section}.{key}' must be {p.meaning(spec)}, got {reprlib.repr(value)}"
    return None


def _beyond_thrusters(name: str, value: float, spec: ParamSpec, unit: str, energy: dict) -> str | None:
    """The message for a thrust bound beyond what the energy section's thrusters give (None when the bound it
    crosses is not theirs): a physical parameter's bound away from zero is the thrusters', its other bound, 0,
    the direction the thrust pushes."""
    which = f"{energy['thrusters']} x {energy['curve']}"
    if value > spec.max and spec.max != 0.0:
        return f"{name} {value:g} {unit} above the thrusters' {spec.max:.1f} {unit} ({which})"
    if value < spec.min and spec.min != 0.0:
        return f"{name} {value:g} {unit} below the thrusters' {spec.min:.1f} {unit} ({which} in reverse)"
    return None


def cross_problem(data: dict) -> Problem | None:
    """The first rule of CROSS_RULES the values break, with the first key it concerns."""
    for keys, check, message in CROSS_RULES:
        if not check(data):
            section, _, key = keys[0].partition(".")
            return (section, key), message
    return None
