"""MAVLink messages as JSON in the mavlink2rest form that BlueOS's mavlink-server speaks over Zenoh.

A document is ``{"header": {"system_id", "component_id", "sequence"}, "message": {"type": NAME, ...}}``:
the message's fields by their MAVLink names (a field called ``type`` is ``mavtype``, since ``type`` names the
message), an enum value as ``{"type": "ENTRY_NAME"}``, a bitmask as ``{"bits": N}``, a char array as a list of
one-character strings (null-padded to its length), any other array as a list, a non-finite float as null.
Both directions go through pymavlink's message classes: a document becomes a message object, packed by
pymavlink with the sender's header, so the frame is the one that sender would have put on the wire (unsigned:
JSON carries no signature). A protocol definition shared by the vehicle (uvsitl) and the ground station.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import reprlib
from functools import cache
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mavlink2  # noqa: E402

from gcs_tools.errors import GcsError  # noqa: E402

RENAMED = {"type": "mavtype"}  # MAVLink field name -> JSON key (rust-mavlink's names)
_CLASSES = {cls.msgname: cls for cls in mavlink2.mavlink_map.values()}
_ENTRY_VALUES = {name: {entry.name: value for value, entry in enum.items()} for name, enum in mavlink2.enums.items()}
_INT_TYPES = frozenset({"int8_t", "uint8_t", "int16_t", "uint16_t", "int32_t", "uint32_t", "int64_t", "uint64_t",
                        "uint8_t_mavlink_version"})
_FLOAT_TYPES = frozenset({"float", "double"})


class MavlinkJsonError(GcsError, ValueError):
    """A document that is not a MAVLink message in the mavlink2rest form, or does not pack."""


@cache
def _shape(cls: type, name: str) -> tuple[str, int]:
    """(C type, array length or 0) of a field of a pymavlink message class."""
    return cls.fieldtypes[cls.fieldnames.index(name)], cls.array_lengths[cls.ordered_fieldnames.index(name)]


@cache
def _optional(cls: type) -> frozenset[str]:
    """The MAVLink 2 extension fields of a message class: pymavlink's constructor gives them defaults."""
    params = inspect.signature(cls.__init__).parameters.values()
    return frozenset(p.name for p in params if p.default is not inspect.Parameter.empty)


def _scalar_json(kind: str, value: Any) -> Any:
    """A number as JSON: floats as floats (null when not finite), integers as they are."""
    if kind not in _FLOAT_TYPES:
        return value
    return float(value) if math.isfinite(value) else None


def _field_json(cls: type, name: str, value: Any) -> Any:
    """One field's value as mavlink2rest writes it."""
    kind, length = _shape(cls, name)
    if kind == "char":
        text = value.decode("utf-8", "replace") if isinstance(value, (bytes, bytearray)) else str(value)
        return list(text.ljust(length, "\x00")[:length]) if length else (text[:1] or "\x00")
    if isinstance(value, (bytes, bytearray)):
        value = list(value)
    if isinstance(value, (list, tuple)):
        return [_scalar_json(kind, v) for v in value]
    if kind in _FLOAT_TYPES:
        return _scalar_json(kind, value)
    enum_name = cls.fieldenums_by_name.get(name)
    if enum_name is None:
        return value
    enum = mavlink2.enums[enum_name]
    if enum.bitmask:
        return {"bits": value}
    entry = enum.get(value)
    return {"type": entry.name} if entry is not None and not entry.name.endswith("_ENUM_END") else value


def message_document(msg: mavlink2.MAVLink_message, system_id: int, component_id: int, sequence: int) -> dict:
    """The mavlink2rest document of msg as sent with that header."""
    cls = type(msg)
    body: dict[str, Any] = {"type": msg.msgname}
    for name in cls.fieldnames:
        body[RENAMED.get(name, name)] = _field_json(cls, name, getattr(msg, name))
    return {"header": {"system_id": system_id, "component_id": component_id, "sequence": sequence}, "message": body}


def dumps(value: Any) -> bytes:
    """A document (or one of its values) as compact UTF-8 JSON, what goes on the wire."""
    return json.dumps(value, separators=(",", ":"), allow_nan=False).encode()


def encode(msg: mavlink2.MAVLink_message, system_id: int, component_id: int, sequence: int) -> bytes:
    """message_document as compact UTF-8 JSON."""
    return dumps(message_document(msg, system_id, component_id, sequence))


def _enum_value(enum_name: str, value: Any, where: str) -> int:
    """An enum field from {"type": NAME}, {"bits": N}, "A | B" or a plain number."""
    if isinstance(value, dict) and set(value) == {"type"} and isinstance(value["type"], str):
        found = _ENTRY_VALUES[enum_name].get(value["type"])
        if found is None:
            raise MavlinkJsonError(f"{where}: {value['type']!r} is not a {enum_name}")
        return found
    if isinstance(value, dict) and set(value) == {"bits"}:
        return _number(value["bits"], True, where)
    if isinstance(value, str) and mavlink2.enums[enum_name].bitmask:
        return sum(_enum_value(enum_name, {"type": part.strip()}, where) for part in value.split("|") if part.strip())
    return _number(value, True, where)


def _number(value: Any, integer: bool, where: str) -> int | float:
    """A field's number: an int for an integer field, a float (NaN for null) for a float one."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not (value is None and not integer):
        raise MavlinkJsonError(f"{where}: expected a number, got {reprlib.repr(value)}")
    if value is None:
        return math.nan
    if integer:
        if isinstance(value, float) and not value.is_integer():
            raise MavlinkJsonError(f"{where}: expected an integer, got {value!r}")
        return int(value)
    try:
        return float(value)
    except OverflowError:  # JSON integers have any number of digits; a double ends near 1.8e308
        raise MavlinkJsonError(f"{where}: {reprlib.repr(value)} is beyond a float's range") from None


def _field_value(cls: type, name: str, value: Any) -> Any:
    """One field from its JSON value, in the type pymavlink packs."""
    where = f"{cls.msgname}.{name}"
    kind, length = _shape(cls, name)
    if kind == "char":
        if isinstance(value, list) and all(isinstance(c, str) for c in value):
            value = "".join(value)
        if not isinstance(value, str):
            raise MavlinkJsonError(f"{where}: expected text or a list of characters")
        try:
            data = value.encode("utf-8")
        except UnicodeEncodeError:  # a lone surrogate ("\ud800"), which JSON's \u escapes can spell
            raise MavlinkJsonError(f"{where}: text with a lone surrogate is not UTF-8") from None
        return data[:length].rstrip(b"\x00") if length else data[:1] or b"\x00"
    integer = kind in _INT_TYPES
    enum_name = cls.fieldenums_by_name.get(name)
    if length:
        if not isinstance(value, list) or len(value) > length:
            raise MavlinkJsonError(f"{where}: expected a list of at most {length} numbers")
        return [_number(v, integer, where) for v in value] + [0] * (length - len(value))
    return _enum_value(enum_name, value, where) if enum_name else _number(value, integer, where)


def parse_document(doc: Any) -> tuple[tuple[int, int, int], mavlink2.MAVLink_message]:
    """((system_id, component_id, sequence), message) of a mavlink2rest document; MavlinkJsonError if it is
    not one. Every field but MAVLink 2 extensions must be present."""
    if not isinstance(doc, dict) or not isinstance(doc.get("header"), dict) or not isinstance(doc.get("message"), dict):
        raise MavlinkJsonError('expected {"header": {...}, "message": {"type": NAME, ...}}')
    header, body = doc["header"], doc["message"]
    ids = tuple(_number(header.get(k, 0), True, f"header.{k}")
                for k in ("system_id", "component_id", "sequence"))
    if not all(0 <= v <= 255 for v in ids):
        raise MavlinkJsonError(f"header {ids}: system_id, component_id and sequence must be in 0..255")
    cls = _CLASSES.get(body.get("type")) if isinstance(body.get("type"), str) else None
    if cls is None:
        raise MavlinkJsonError(f"message type {body.get('type')!r}: not a message of the ardupilotmega dialect")
    values = []
    for name in cls.fieldnames:
        key = RENAMED.get(name, name)
        if key not in body and name not in _optional(cls):
            raise MavlinkJsonError(f"{cls.msgname}: field {key!r} missing")
        values.append(_field_value(cls, name, body[key]) if key in body else 0)
    return ids, cls(*values)


def frame(doc_bytes: bytes) -> bytes:
    """The MAVLink 2 frame (unsigned) a mavlink2rest JSON document stands for, packed by pymavlink with its
    header; MavlinkJsonError if the bytes are not such a document or its values do not fit the fields."""
    try:
        doc = json.loads(doc_bytes)
    except (ValueError, RecursionError) as exc:  # RecursionError: nesting deeper than json parses
        raise MavlinkJsonError(f"not JSON: {exc}") from None
    (system_id, component_id, sequence), msg = parse_document(doc)
    encoder = mavlink2.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
    encoder.seq = sequence
    try:
        return bytes(msg.pack(encoder))
    except Exception as exc:  # noqa: BLE001 - struct and pymavlink raise assorted errors on out-of-range values
        raise MavlinkJsonError(f"{msg.msgname}: values do not fit its fields ({exc})") from None
