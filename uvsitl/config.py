"""Configuration: the shipped defaults, the --vehicle and --environment presets, a user file and --set
overrides, validated in one place.

The shipped ``config/*.yaml`` files are the schema: a key they lack is unknown, and each value must
have the type of its default (an int is accepted for a float). uvsitl.config_rules adds the limits, those of a
key that is a firmware parameter's default from the parameter table. Every error is a ``ConfigError`` naming the
file, line and key. YAML anchors and aliases are refused (gcs_tools.yaml_loader): a configuration has no use
for them.
"""

from __future__ import annotations

import copy
import math
import reprlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from firmware_sim.control.ardusub_psc import PscParams, SpeedLimits
from firmware_sim.vehicle.config import FirmwareConfig, firmware_settings
from firmware_sim.control.energy import PowerModel
from firmware_sim.estimation.ardusub_depth import ArduSubDepth
from firmware_sim.errors import UvsitlError
from firmware_sim.model import ControllerConfig, PlannerConfig, ThrustConfig, VehicleModel
from firmware_sim.vehicle.params import param_specs
from uvsitl.config_rules import UNBOUNDED, Problem, cross_problem, name_problem, param_problem, rule_problem
from gcs_tools import yaml_loader

SHIPPED_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # the shipped files' parser: libyaml's, if PyYAML has it


class ConfigError(UvsitlError):
    """A configuration file or override that is missing, malformed, unknown or non-physical; reason is the
    message without the place it names (the file and line, or the option)."""

    def __init__(self, message: str, reason: str | None = None) -> None:
        super().__init__(message)
        self.reason = message if reason is None else reason


def _defaults() -> dict:
    """Merge every shipped config/*.yaml; a section may be defined in one file only.

    They are the project's own files, read on every command's start: with libyaml's parser where PyYAML has it
    (a tenth of the pure-Python loader's ~20 ms), without the line numbers and alias checks a user's file gets."""
    merged: dict = {}
    files = sorted((f for f in resources.files("uvsitl.defaults").iterdir() if f.name.endswith(".yaml")),
                   key=lambda f: f.name)
    for f in files:
        text = f.read_text(encoding="utf-8")
        try:
            data = yaml.load(text, Loader=SHIPPED_LOADER)
        except yaml.YAMLError:
            data = None
        if not isinstance(data, dict):  # read again as a user's file is, for its one-line error (or {} when empty)
            data, _ = _load_with_lines(text, f.name)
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

    def psc(self) -> PscParams:
        """ArduSub's depth controller's parameters (the psc section)."""
        return PscParams(**{f.name: self.data["psc"][f.name] for f in fields(PscParams)})

    def psc_limits(self) -> SpeedLimits:
        """The speeds and acceleration ArduSub's GUIDED sets for the depth controller (the psc section)."""
        p = self.data["psc"]
        return SpeedLimits(p["speed_down"], p["speed_up"], p["accel"])

    def ardusub_depth(self) -> ArduSubDepth | None:
        """The depth ArduSub's controller sees (psc.sensing): as in ArduPilot's SITL, or None: the truth."""
        p = self.data["psc"]
        if p["sensing"] == "truth":
            return None
        return ArduSubDepth(p["baro_noise_m"], p["baro_spec_grav"], p["estimate_tc_s"], p["height_delay_s"])

    def planner(self) -> PlannerConfig:
        p = self.data["planner"]
        return PlannerConfig(p["kind"], self.data["controller"]["xi"], p["continuous"], p["max_depth"],
                             p["boost_thrust"], p["boost_fraction"])

    def power(self) -> PowerModel:
        e = self.data["energy"]
        return PowerModel(e["curve"], e["thrusters"], e["power_law_k"], e["power_law_exponent"], e["hotel_w"])

    def firmware(self, sysid: int = 1) -> FirmwareConfig:
        """The firmware's configuration (its parameter defaults) for MAVLink system id sysid: the models plus the
        failsafe, streams, autopilot, sensors and rangefinder sections (the firmware converts pressure to depth
        with the hydrostatics the sensor model uses); with controller.kind ardusub, the psc section's depth
        controller."""
        ardusub = self.data["controller"]["kind"] == "ardusub"
        return FirmwareConfig(vehicle=self.vehicle(), thrust=self.thrust(), controller=self.controller(),
                              planner=self.planner(), power=self.power(), battery_wh=self.data["energy"]["battery_wh"],
                              sysid=sysid, psc=self.psc() if ardusub else None, guided_limits=self.psc_limits(),
                              **firmware_settings(self.data))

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
    """data as a Config if every limit holds (uvsitl.config_rules), else the first problem as a ConfigError."""
    problem = rule_problem(data) or name_problem(data) or _param_problem(data) or cross_problem(data)
    if problem is not None:
        key, reason = problem
        raise ConfigError(f"{where(key)}: {reason}", reason)
    return Config(data)


def _param_problem(data: dict) -> Problem | None:
    """The keys that are firmware parameters' defaults judged by the parameter table the firmware would have
    with this configuration (its thrust limits are those of its thrusters), the psc section's as ArduSub's depth
    controller's whichever controller.kind flies."""
    config = Config(data)
    firmware = replace(config.firmware(), psc=config.psc())
    return param_problem(data, {spec.name: spec for spec in param_specs(firmware)})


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
