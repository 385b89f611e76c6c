"""YAML dive missions: a list of steps, validated with the file, line and key of every mistake.

    - depth: 5.0      # m, positive down
      hold: 10        # s to stay there once arrived (default 0)
      tolerance: 0.1  # m, how close counts as arrived (default 0.1)
    - surface: true   # back to 0 m (hold and tolerance allowed too)
    - depth: 5.0
      release: true   # drop the payload as this step starts (default false; AUTO only)

Steps become MAVLink mission items for AUTO (NAV_WAYPOINT, alt = -depth; NAV_LAND to surface; a release is
a MAV_CMD_DO_GRIPPER, param2 0, before the step's item, which ArduSub runs as that item starts) or are
flown one by one in GUIDED.
"""

from __future__ import annotations

import reprlib
from dataclasses import dataclass
from pathlib import Path

import yaml
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from gcs_tools import yaml_loader
from gcs_tools.client.mission_item import MISSION_FRAME, MissionItem
from gcs_tools.errors import GcsError

DEFAULT_TOLERANCE_M = 0.1
STEP_KEYS = ("depth", "surface", "hold", "tolerance", "release")


class MissionFileError(GcsError):
    """A mission file that cannot be read or breaks the step schema; names the file, line and key."""


@dataclass(frozen=True)
class MissionStep:
    """One step: go to depth_m (0 for surface), arrive within tolerance_m, stay hold_s, releasing the payload
    first if release; line in the file."""

    depth_m: float
    hold_s: float = 0.0
    tolerance_m: float = DEFAULT_TOLERANCE_M
    surface: bool = False
    line: int = 0
    release: bool = False

    @property
    def label(self) -> str:
        return "surface" if self.surface else f"{self.depth_m:g} m"


def _error(path: str, node: yaml.Node, message: str) -> MissionFileError:
    return MissionFileError(f"{path}:{node.start_mark.line + 1}: {message}")


def _number(path: str, where: str, node: yaml.Node, value: object, minimum: float, strict: bool, unit: str) -> float:
    number = yaml_loader.finite(value)
    if number is None or not (number > minimum if strict else number >= minimum):
        bound = f"{'>' if strict else '>='} {minimum:g} {unit}"
        raise _error(path, node, f"{where}: must be a number {bound}, not {reprlib.repr(value)}")
    return number


def _step(path: str, index: int, node: yaml.Node) -> MissionStep:
    where = f"step {index}"
    if not isinstance(node, yaml.MappingNode):
        raise _error(path, node, f"{where}: must be a mapping such as 'depth: 5.0' or 'surface: true'")
    values: dict[str, tuple[yaml.Node, object]] = {}
    for key_node, value_node in node.value:
        key = yaml_loader.construct(key_node)
        if not isinstance(key, str) or key not in STEP_KEYS:
            raise _error(path, key_node,
                         f"{where}: unknown key {reprlib.repr(key)} (known: {', '.join(STEP_KEYS)})")
        if key in values:
            raise _error(path, key_node, f"{where}: key {key!r} given twice")
        values[key] = (value_node, yaml_loader.construct(value_node))
    if ("depth" in values) == ("surface" in values):
        raise _error(path, node, f"{where}: needs exactly one of 'depth' or 'surface'")

    def number(key: str, default: float, strict: bool, unit: str) -> float:
        if key not in values:
            return default
        value_node, value = values[key]
        return _number(path, f"{where}, key '{key}'", value_node, value, 0.0, strict, unit)

    if "surface" in values:
        value_node, value = values["surface"]
        if value is not True:
            raise _error(path, value_node, f"{where}, key 'surface': must be true, not {reprlib.repr(value)}")
    release_node, release = values.get("release", (node, False))
    if not isinstance(release, bool):
        raise _error(path, release_node,
                     f"{where}, key 'release': must be true or false, not {reprlib.repr(release)}")
    return MissionStep(depth_m=number("depth", 0.0, False, "m"), hold_s=number("hold", 0.0, False, "s"),
                       tolerance_m=number("tolerance", DEFAULT_TOLERANCE_M, True, "m"),
                       surface="surface" in values, line=node.start_mark.line + 1, release=release)


def parse_mission(text: str, path: str = "<mission>") -> list[MissionStep]:
    """The steps of a mission given as YAML text; MissionFileError naming path, line and key. Anchors and
    aliases are refused (gcs_tools.yaml_loader): a mission has no use for them."""
    try:
        root = yaml_loader.compose(text)
    except yaml.YAMLError as exc:
        raise MissionFileError(f"{path}{_line(exc)}: not valid YAML: {getattr(exc, 'problem', None) or exc}") from None
    if root is None:
        raise MissionFileError(f"{path}: empty mission; expected a list of steps")
    if not isinstance(root, yaml.SequenceNode) or not root.value:
        raise _error(path, root, "a mission is a non-empty list of steps ('- depth: 5.0', '- surface: true')")
    try:
        return [_step(path, i, node) for i, node in enumerate(root.value, start=1)]
    except yaml.YAMLError as exc:  # a value PyYAML cannot build: an unknown tag, an integer too long
        raise MissionFileError(f"{path}{_line(exc)}: {getattr(exc, 'problem', None) or exc}") from None


def _line(exc: yaml.YAMLError) -> str:
    """":LINE" of a PyYAML error that knows where it happened, else ""."""
    mark = getattr(exc, "problem_mark", None)
    return f":{mark.line + 1}" if mark is not None else ""


def load_mission(path: str | Path) -> list[MissionStep]:
    """The steps of a mission file; MissionFileError when it is missing, unreadable or invalid."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionFileError(f"{path}: cannot read mission file: {getattr(exc, 'strerror', None) or exc}") from None
    return parse_mission(text, str(path))


def to_mission_item(step: MissionStep) -> MissionItem:
    """The AUTO mission item of a step: NAV_WAYPOINT (param1 hold s, param2 acceptance m, alt -depth m),
    or NAV_LAND to surface, since ArduSub reads a waypoint at alt 0 as "stay at the current depth"."""
    if step.depth_m == 0.0:
        return MissionItem(mavlink2.MAV_CMD_NAV_LAND, MISSION_FRAME)
    return MissionItem(mavlink2.MAV_CMD_NAV_WAYPOINT, MISSION_FRAME, param1=step.hold_s, param2=step.tolerance_m,
                       z=-step.depth_m)


RELEASE_ITEM = MissionItem(mavlink2.MAV_CMD_DO_GRIPPER, MISSION_FRAME, param1=1.0,
                           param2=float(mavlink2.GRIPPER_ACTION_RELEASE))


def to_mission_items(steps: list[MissionStep]) -> list[MissionItem]:
    """The AUTO mission of the steps: each step's item, after a RELEASE_ITEM when it releases the payload."""
    return [item for step in steps for item in ([RELEASE_ITEM] if step.release else []) + [to_mission_item(step)]]
