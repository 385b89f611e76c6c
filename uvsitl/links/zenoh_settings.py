"""The Zenoh session's settings: the config's zenoh section overlaid by what the command line asked
(ZenohOverrides), each endpoint and key prefix checked, and the zenoh.Config they make."""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import TYPE_CHECKING

from gcs_tools.client.zenoh_keys import EndpointError, parse_endpoint, zenoh_message
from uvsitl.config import Config, ConfigError

if TYPE_CHECKING:
    import zenoh

PORT_STEP = 10                   # listen port offset per instance


@dataclass(frozen=True)
class ZenohOverrides:
    """What the command line asked of the session; None (or empty) leaves the config's zenoh section's value."""

    mode: str | None = None
    listen: tuple[str, ...] = ()     # taken as given (no instance offset)
    connect: tuple[str, ...] = ()
    prefix: str | None = None
    multicast: bool | None = None
    mavlink: bool | None = None
    mavlink_prefix: str | None = None  # "" for none


@dataclass(frozen=True)
class ZenohSettings:
    """Everything needed to open the session and name the keys, resolved from config and CLI."""

    mode: str
    listen: tuple[str, ...]
    connect: tuple[str, ...]
    multicast: bool
    prefix: str
    rate_hz: float
    mavlink_mirror: bool
    mavlink: bool                # the MAVLink link over Zenoh (uvsitl.links.zenoh_mavlink)
    mavlink_prefix: str          # its namespace, expanded; "" for none
    connect_timeout_s: float
    config_file: str
    sysid: int


def _parse_endpoint(endpoint: str) -> tuple[str, str | None, int | None, str]:
    """gcs_tools.client.zenoh_keys.parse_endpoint, its error a ConfigError as the config's other mistakes are."""
    try:
        return parse_endpoint(endpoint)
    except EndpointError as exc:
        raise ConfigError(str(exc)) from None


def check_endpoint(endpoint: str) -> str:
    """The endpoint unchanged if it reads like a Zenoh locator; else ConfigError."""
    _parse_endpoint(endpoint)
    return endpoint


def offset_endpoint(endpoint: str, offset: int) -> str:
    """The endpoint with its port moved by offset (port 0, meaning any free port, stays 0)."""
    proto, host, port, rest = _parse_endpoint(endpoint)
    if not port or offset == 0:
        return endpoint
    if port + offset > 65535:
        raise ConfigError(f"zenoh endpoint {endpoint!r}: port + {offset} for this instance is beyond 65535")
    return f"{proto}/{host}:{port + offset}{rest}"


def any_port(endpoint: str) -> bool:
    """True for an endpoint with port 0: the OS picks a free port."""
    return _parse_endpoint(endpoint)[2] == 0


def expand_prefix(template: str, sysid: int, instance: int) -> str:
    """The key prefix with {sysid} and {instance} filled in, checked to be a wildcard-free key expression
    (the empty template, a MAVLink namespace of none, stays empty)."""
    if template == "":
        return ""
    try:
        prefix = template.format(sysid=sysid, instance=instance)
    except (KeyError, IndexError, ValueError) as exc:
        raise ConfigError(f"zenoh prefix {template!r}: only {{sysid}} and {{instance}} can be filled in "
                          f"({exc})") from None
    if any(c in prefix for c in "*$?#"):
        raise ConfigError(f"zenoh prefix {prefix!r}: wildcards (* $*) and ? # are not allowed")
    import zenoh  # here, not at the top: a run without Zenoh (--no-zenoh) never loads it

    try:
        zenoh.KeyExpr(prefix)
    except zenoh.ZError:
        raise ConfigError(f"zenoh prefix {prefix!r}: not a key expression "
                          "(no empty chunks, no leading or trailing /)") from None
    return prefix


def resolve_settings(config: Config, overrides: ZenohOverrides | None, instance: int, sysid: int) -> ZenohSettings:
    """Config's zenoh section overlaid by the command line's overrides; config listen ports get +10*instance."""
    z, o = config["zenoh"], overrides or ZenohOverrides()
    listen = [check_endpoint(e) for e in o.listen] or [offset_endpoint(e, PORT_STEP * instance) for e in z["listen"]]
    connect = [check_endpoint(e) for e in (o.connect or z["connect"])]
    multicast = z["multicast"] if o.multicast is None else o.multicast
    mode = o.mode or z["mode"]
    if mode == "client":
        listen = []
        if not connect and not multicast:
            raise ConfigError("zenoh client mode needs a router: give zenoh.connect (--zenoh-connect) "
                              "or enable multicast")
    return ZenohSettings(
        mode=mode, listen=tuple(listen), connect=tuple(connect), multicast=multicast,
        prefix=expand_prefix(o.prefix or z["prefix"], sysid, instance),
        rate_hz=z["rate_hz"], mavlink_mirror=z["mavlink_mirror"],
        mavlink=z["mavlink"] if o.mavlink is None else o.mavlink,
        mavlink_prefix=expand_prefix(z["mavlink_prefix"] if o.mavlink_prefix is None else o.mavlink_prefix,
                                     sysid, instance),
        connect_timeout_s=z["connect_timeout_s"], config_file=z["config_file"], sysid=sysid,
    )


def zenoh_config(s: ZenohSettings) -> zenoh.Config:
    """The zenoh.Config for the settings: the optional JSON5 file, overridden by mode, endpoints, scouting."""
    import zenoh

    try:
        conf = zenoh.Config.from_file(s.config_file) if s.config_file else zenoh.Config()
    except zenoh.ZError as exc:
        raise ConfigError(f"zenoh.config_file {s.config_file}: {zenoh_message(exc)}") from None
    conf.insert_json5("mode", json.dumps(s.mode))
    conf.insert_json5("listen/endpoints", json.dumps(list(s.listen)))
    conf.insert_json5("connect/endpoints", json.dumps(list(s.connect)))
    conf.insert_json5("scouting/multicast/enabled", json.dumps(s.multicast))
    if s.mode == "client":
        conf.insert_json5("connect/timeout_ms", json.dumps(round(s.connect_timeout_s * 1000)))
    if any(any_port(e) for e in s.listen):
        conf.insert_json5("adminspace/enabled", "true")  # read-only: it names the ports bound for port 0
    return conf
