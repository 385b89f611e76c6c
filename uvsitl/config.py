"""Configuration: the shipped defaults, the --vehicle and --environment presets, a user file and --set
overrides, validated in one place.

The shipped ``config/*.yaml`` files are the schema: a key they lack is unknown, and each value must
have the type of its default (an int is accepted for a float). ``RULES`` adds the physical limits.
Every error is a ``ConfigError`` naming the file, line and key. YAML anchors and aliases are refused
(gcs_tools.yaml_loader): a configuration has no use for them.
"""

from __future__ import annotations

import copy
import math
import reprlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from firmware_sim.control.energy import CURVES, PowerModel
from firmware_sim.errors import UvsitlError
from firmware_sim.model import ControllerConfig, PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.vehicle.params import PLANNERS
from firmware_sim.control.thrusters import thrust_limits_n
from gcs_tools import yaml_loader


class ConfigError(UvsitlError):
    """A configuration file or override that is missing, malformed, unknown or non-physical; reason is the
    message without the place it names (the file and line, or the option)."""

    def __init__(self, message: str, reason: str | None = None) -> None:
        super().__init__(message)
        self.reason = message if reason is None else reason


def _positive(x: Any) -> bool:
    return x > 0


def _non_negative(x: Any) -> bool:
    return x >= 0


def _one_of(*choices: str) -> Callable[[Any], bool]:
    def check(x: Any) -> bool:
        return x in choices

    check.__doc__ = "one of " + ", ".join(choices)
    return check


def _home_ok(x: Any) -> bool:
    """[lat, lon, alt, yaw]: four finite numbers, latitude and longitude on the globe."""
    numbers = isinstance(x, list) and len(x) == 4 and all(
        isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in x)
    return numbers and abs(x[0]) <= 90 and abs(x[1]) <= 180


# Keys whose infinity means "none" (the shipped environment.bottom_depth .inf: no bottom); every other float
# must be finite, and NaN never passes. Their RULES still judge the sign.
UNBOUNDED: frozenset[tuple[str, str]] = frozenset({("environment", "bottom_depth")})

# (section, key) -> (check, what the check means)
RULES: dict[tuple[str, str], tuple[Callable[[Any], bool], str]] = {
    ("vehicle", "A"): (_positive, "> 0"),
    ("vehicle", "C"): (_positive, "> 0"),
    ("vehicle", "dA"): (_non_negative, ">= 0"),
    ("vehicle", "dC"): (_non_negative, ">= 0"),
    ("vehicle", "dN"): (_non_negative, ">= 0"),
    ("vehicle", "d"): (_non_negative, ">= 0"),
    ("controller", "lambda"): (_positive, "> 0"),
    ("controller", "phi"): (_positive, "> 0"),
    ("controller", "eta"): (_positive, "> 0"),
    ("controller", "xi"): (lambda x: 0 < x < 1, "in (0, 1)"),
    ("controller", "switch"): (_one_of("sat", "sign"), "sat or sign"),
    ("planner", "kind"): (_one_of(*PLANNERS), "one of " + ", ".join(PLANNERS)),
    ("planner", "max_depth"): (_positive, "> 0"),
    ("planner", "boost_thrust"): (math.isfinite, "a finite thrust in N"),
    ("planner", "boost_fraction"): (lambda x: 0 <= x <= 1, "in [0, 1]"),
    ("energy", "curve"): (_one_of(*CURVES), " or ".join(CURVES)),
    ("energy", "thrusters"): (lambda x: x >= 1, ">= 1"),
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
    ("sensors", "water_density"): (_positive, "> 0"),
    ("sensors", "gravity"): (_positive, "> 0"),
    ("sensors", "atmosphere_pa"): (_non_negative, ">= 0"),
    ("sensors", "pressure_noise_pa"): (_non_negative, ">= 0"),
    ("sensors", "pressure_step_pa"): (_non_negative, ">= 0 (0: not quantised)"),
    ("sensors", "accel_noise_density"): (_non_negative, ">= 0"),
    ("sensors", "accel_bias_mps2"): (math.isfinite, "a finite acceleration in m/s^2"),
    ("sensors", "accel_bias_std_mps2"): (_non_negative, ">= 0"),
    ("sensors", "enclosure_warming_c"): (lambda x: 0 <= x <= 100, "in [0, 100] degC"),
    ("sensors", "enclosure_warming_s"): (_positive, "> 0 s"),
    ("simulate", "arrival_tolerance"): (_positive, "> 0"),
    ("zenoh", "mode"): (_one_of("peer", "client"), "peer or client"),
    ("zenoh", "listen"): (lambda x: all(isinstance(e, str) and e for e in x), "a list of endpoint strings"),
    ("zenoh", "connect"): (lambda x: all(isinstance(e, str) and e for e in x), "a list of endpoint strings"),
    ("zenoh", "prefix"): (lambda x: bool(x) and not any(c in x for c in "*$?#"), "a key expression without wildcards"),
    ("zenoh", "rate_hz"): (lambda x: 0 < x <= 1000, "in (0, 1000] Hz"),
    ("zenoh", "mavlink_prefix"): (lambda x: not any(c in x for c in "*$?#"),
                                  'a key expression without wildcards, or "" for none'),
    ("zenoh", "connect_timeout_s"): (_positive, "> 0"),
    ("foxglove", "rate_hz"): (lambda x: 0 < x <= 1000, "in (0, 1000] Hz"),
    ("failsafe", "gcs_enable"): (lambda x: 0 <= x <= 4, "in 0..4"),
    ("failsafe", "gcs_timeout"): (lambda x: 0.1 <= x <= 120, "in [0.1, 120] s"),
    ("failsafe", "gcs_sysid"): (lambda x: 1 <= x <= 255, "in 1..255"),
    ("failsafe", "pilot_input"): (lambda x: 0 <= x <= 2, "in 0..2"),
    ("failsafe", "pilot_timeout"): (lambda x: 0.1 <= x <= 3, "in [0.1, 3] s"),
    ("failsafe", "leak_enable"): (lambda x: 0 <= x <= 2, "in 0..2"),
    ("failsafe", "batt_low_mah"): (_non_negative, ">= 0"),
    ("failsafe", "batt_low_act"): (lambda x: 0 <= x <= 3, "in 0..3"),
    ("failsafe", "batt_crt_mah"): (_non_negative, ">= 0"),
    ("failsafe", "batt_crt_act"): (lambda x: 0 <= x <= 3, "in 0..3"),
    **{("streams", k): (lambda x: 0 <= x <= 400 and x == int(x), "a whole number of Hz in [0, 400]")
       for k in ("raw_sens", "ext_stat", "rc_chan", "raw_ctrl", "position", "extra1", "extra2", "extra3",
                 "params", "adsb")},
    ("autopilot", "battery_cells"): (lambda x: 1 <= x <= 24, "in 1..24"),
    ("autopilot", "arrival_tolerance"): (_positive, "> 0"),
    ("autopilot", "motor_dead_band_us"): (lambda x: 0 <= x < 400, "in [0, 400) us"),
    ("autopilot", "surface_depth"): (lambda x: 0 <= x <= 1, "in [0, 1] m"),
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
    ("rangefinder", "min_range"): (_non_negative, ">= 0 m"),
    ("rangefinder", "max_range"): (lambda x: 0 < x <= 327.67, "in (0, 327.67] m (RNGFND1_MAX_CM)"),
    ("rangefinder", "noise"): (lambda x: 0 <= x < 1, "in [0, 1)"),
    ("position", "home"): (_home_ok, "[lat, lon, alt, yaw]: finite numbers, lat in [-90, 90] and lon in [-180, 180] "
                                     "deg, alt in m, yaw in deg"),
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


def _defaults() -> dict:
    """Merge every shipped config/*.yaml; a section may be defined in one file only."""
    merged: dict = {}
    files = sorted((f for f in resources.files("uvsitl.defaults").iterdir() if f.name.endswith(".yaml")),
                   key=lambda f: f.name)
    for f in files:
        data, _ = _load_with_lines(f.read_text(encoding="utf-8"), f.name)
        for section, values in data.items():
            if section in merged:
                raise ConfigError(f"{f.name}: section '{section}' is already defined by another shipped file")
            merged[section] = values
    return merged


def _load_with_lines(text: str, source: str) -> tuple[dict, dict[tuple[str, ...], int]]:
    """Parse YAML text into a dict and a map from key path to its line number (1-based)."""
    try:
        node = yaml_loader.compose(text)
        data = None if node is None else yaml_loader.construct(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"{source}:{mark.line + 1}" if mark is not None else source
        raise ConfigError(f"{where}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    lines: dict[tuple[str, ...], int] = {}

    def walk(n: Any, path: tuple[str, ...]) -> None:
        if isinstance(n, yaml.MappingNode):
            for key_node, value_node in n.value:
                key_path = (*path, str(key_node.value))
                lines[key_path] = key_node.start_mark.line + 1
                walk(value_node, key_path)

    walk(node, ())
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: the top level must be a mapping of sections")
    return data, lines


def _type_ok(value: Any, default: Any) -> bool:
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, type(default))


def _merge(base: dict, overlay: dict, where: Callable[[tuple[str, ...]], str]) -> None:
    """Merge overlay into base in place, checking section and key names and value types."""
    for section, values in overlay.items():
        if section not in base:
            raise ConfigError(f"{where((section,))}: unknown section {reprlib.repr(section)} "
                              f"(known: {', '.join(base)})")
        if not isinstance(values, dict):
            raise ConfigError(f"{where((section,))}: section '{section}' must be a mapping")
        for key, value in values.items():
            path = (section, str(key))
            if key not in base[section]:
                raise ConfigError(
                    f"{where(path)}: unknown key {reprlib.repr(f'{section}.{key}')} (known: {', '.join(base[section])})"
                )
            default = base[section][key]
            if not _type_ok(value, default):
                raise ConfigError(
                    f"{where(path)}: '{section}.{key}' must be {type(default).__name__}, got {reprlib.repr(value)}"
                )
            if isinstance(default, float):
                number = yaml_loader.finite(value)  # None for NaN, inf and integers beyond a float's range
                unbounded = path in UNBOUNDED and isinstance(value, float) and math.isinf(value)
                if number is None and not unbounded:
                    raise ConfigError(f"{where(path)}: '{section}.{key}' must be finite, got {reprlib.repr(value)}")
                value = value if unbounded else number
            base[section][key] = value


@dataclass(frozen=True)
class Config:
    """A validated configuration: ``data[section][key]`` plus typed views for the firmware."""

    data: dict

    def __getitem__(self, section: str) -> dict:
        return self.data[section]

    def vehicle(self) -> VehicleModel:
        return VehicleModel(**self.data["vehicle"])

    def thrust(self) -> ThrustConfig:
        t = self.data["thrust"]
        return ThrustConfig(t["U1"], t["U2"], t["min"], t["max"])

    def controller(self) -> ControllerConfig:
        c = self.data["controller"]
        return ControllerConfig(c["lambda"], c["phi"], c["eta"], c["switch"], c["integral"])

    def planner(self) -> PlannerConfig:
        p = self.data["planner"]
        return PlannerConfig(p["kind"], self.data["controller"]["xi"], p["continuous"], p["max_depth"],
                             p["boost_thrust"], p["boost_fraction"])

    def power(self) -> PowerModel:
        e = self.data["energy"]
        return PowerModel(e["curve"], e["thrusters"], e["power_law_k"], e["power_law_exponent"], e["hotel_w"])

    def with_overrides(self, overrides: Iterable[str], option: str | None = None) -> Config:
        """A copy with ``section.key=value`` overrides applied and validated; errors name ``option`` when given
        (the command-line option the overrides stand for), else the ``--set`` key."""
        data = copy.deepcopy(self.data)
        where = (lambda p: option) if option else (lambda p: "--set " + ".".join(p))
        _merge(data, _parse_overrides(overrides), where)
        return _validated(data, where)


def _parse_overrides(overrides: Iterable[str]) -> dict:
    out: dict[str, dict] = {}
    for item in overrides:
        name, sep, raw = item.partition("=")
        section, dot, key = name.strip().partition(".")
        if not sep or not dot or not section or not key:
            raise ConfigError(f"--set {item}: expected section.key=value")
        try:
            value = yaml_loader.load(raw) if raw.strip() else raw
        except yaml.YAMLError:
            value = raw
        out.setdefault(section, {})[key] = value
    return out


def _validated(data: dict, where: Callable[[tuple[str, ...]], str]) -> Config:
    for (section, key), (check, meaning) in RULES.items():
        value = data[section][key]
        if not check(value):
            reason = f"'{section}.{key}' must be {meaning}, got {reprlib.repr(value)}"
            raise ConfigError(f"{where((section, key))}: {reason}", reason)
    for keys, check, message in CROSS_RULES:
        if not check(data):
            raise ConfigError(f"{where(tuple(keys[0].split('.')))}: {message}", message)
    config = Config(data)
    problem = _beyond_thrusters(config)
    if problem is not None:
        key, message = problem
        raise ConfigError(f"{where(('thrust', key))}: {message}", message)
    return config


def _beyond_thrusters(config: Config) -> tuple[str, str] | None:
    """(thrust key, message) when a thrust bound is beyond what the energy.thrusters can give, else None."""
    reverse_n, forward_n = thrust_limits_n(config.power())
    t, e = config["thrust"], config["energy"]
    which = f"{e['thrusters']} x {e['curve']}"
    if t["max"] > forward_n:
        return "max", f"thrust.max {t['max']:g} N above the thrusters' {forward_n:.1f} N ({which})"
    if t["min"] < reverse_n:
        return "min", f"thrust.min {t['min']:g} N below the thrusters' {reverse_n:.1f} N ({which} in reverse)"
    return None


PRESET_KINDS: dict[str, str] = {"vehicle": "vehicles", "environment": "environments"}  # kind -> folder in config/


def presets(kind: str) -> dict[str, str]:
    """The shipped presets of a kind (vehicle, environment): name -> its file's first comment line, sorted."""
    folder = resources.files("uvsitl.defaults") / PRESET_KINDS[kind]
    out = {}
    for f in sorted((f for f in folder.iterdir() if f.name.endswith(".yaml")), key=lambda f: f.name):
        first_line = (f.read_text(encoding="utf-8").splitlines() or [""])[0]
        out[f.name.removesuffix(".yaml")] = first_line.lstrip("# ").strip()
    return out


def _preset_source(kind: str, name: str) -> tuple[str, str]:
    """(text, source name) of the preset file config/<kind>s/<name>.yaml; ConfigError listing the known ones."""
    known = presets(kind)
    if name not in known:
        raise ConfigError(f"--{kind} {name}: unknown {kind} preset (known: {', '.join(known)}; `uvsitl presets`)")
    folder = PRESET_KINDS[kind]
    return (resources.files("uvsitl.defaults") / folder / f"{name}.yaml").read_text(encoding="utf-8"), \
        f"{folder}/{name}.yaml"


def load_config(path: str | Path | None = None, overrides: Iterable[str] = (), vehicle: str | None = None,
                environment: str | None = None) -> Config:
    """The shipped defaults, overlaid by the vehicle and environment presets (names of config/vehicles/*.yaml,
    config/environments/*.yaml), then by the YAML file at path (if any), then by overrides.

    An error names the file and line that last set the key it is about."""
    data = _defaults()
    places: dict[tuple[str, ...], str] = {}
    sources = [_preset_source(kind, name) for kind, name in (("vehicle", vehicle), ("environment", environment))
               if name is not None]
    if path is not None:
        try:
            sources.append((Path(path).read_text(encoding="utf-8"), str(path)))
        except OSError as exc:
            raise ConfigError(f"{path}: cannot read config file ({exc.strerror})") from None
    for text, source in sources:
        layer, lines = _load_with_lines(text, source)

        def where(p: tuple[str, ...], source: str = source, lines: dict = lines) -> str:
            line = lines.get(p) or lines.get(p[:1])
            return f"{source}:{line}" if line else source

        _merge(data, layer, where)
        places.update({p: where(p) for p in lines})
    config = _validated(data, lambda p: places.get(p) or places.get(p[:1]) or "shipped defaults")
    return config.with_overrides(overrides) if overrides else config
