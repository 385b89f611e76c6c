"""Test helpers for the Zenoh tests: free loopback endpoints, plain peer sessions, sample collectors."""

from __future__ import annotations

import json
import re
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import zenoh

from tests.support.loopback import free_port
from tests.support.paths import DOCS
from tests.support.waiting import WAIT_S, wait_until
from uvsitl.config import load_config
from uvsitl.links.zenoh_settings import ZenohOverrides, resolve_settings
from uvsitl.links.zenoh_telemetry import ZenohTelemetry

SYSID = 7


def free_endpoint() -> str:
    """A tcp/127.0.0.1:PORT endpoint on a port that was free a moment ago."""
    return f"tcp/127.0.0.1:{free_port()}"


@contextmanager
def peer_session(connect: list[str] = (), listen: list[str] = (), mode: str = "peer") -> Iterator[zenoh.Session]:
    """A peer (or router) session on loopback with multicast scouting off, closed on exit."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("connect/endpoints", json.dumps(list(connect)))
    conf.insert_json5("listen/endpoints", json.dumps(list(listen)))
    conf.insert_json5("scouting/multicast/enabled", "false")
    with zenoh.open(conf) as session:
        yield session


class Collector:
    """Samples of a subscription (data or liveliness), stored by the callback, waited on by the test."""

    def __init__(self) -> None:
        self.samples: list[tuple[str, str, str, zenoh.SampleKind]] = []  # key, encoding, payload, kind
        self._cond = threading.Condition()
        self._decoded: dict[str, tuple[int, list[dict]]] = {}  # key -> (samples read so far, their JSON payloads)

    def __call__(self, sample: zenoh.Sample) -> None:
        with self._cond:
            self.samples.append((str(sample.key_expr), str(sample.encoding),
                                 sample.payload.to_string(), sample.kind))
            self._cond.notify_all()

    def wait_for(self, predicate: Callable[[list], bool], timeout: float = WAIT_S) -> list:
        """The samples once predicate(samples) holds; AssertionError with what came if it never does."""
        with self._cond:
            if not self._cond.wait_for(lambda: predicate(self.samples), timeout):
                raise AssertionError(f"condition not met in {timeout} s; got {self.samples[-5:]} "
                                     f"({len(self.samples)} samples)")
            return list(self.samples)

    def payloads(self, key: str) -> list[dict]:
        """The JSON payloads received on exactly key, each decoded once: a test polling a long flight's truth
        would otherwise decode every sample again on each call."""
        with self._cond:
            read, decoded = self._decoded.get(key, (0, []))
            decoded.extend([json.loads(p) for k, _, p, _ in self.samples[read:] if k == key])  # all decoded first
            self._decoded[key] = (len(self.samples), decoded)
            return list(decoded)


def subscribe(session: zenoh.Session, keyexpr: str) -> Collector:
    collector = Collector()
    session.declare_subscriber(keyexpr, collector)
    return collector


def subscribe_liveliness(session: zenoh.Session, keyexpr: str) -> Collector:
    collector = Collector()
    session.liveliness().declare_subscriber(keyexpr, collector, history=True)
    return collector


def query(session: zenoh.Session, selector: str, timeout: float = WAIT_S) -> list[dict]:
    """The JSON payloads of the ok replies to a get."""
    return [json.loads(r.ok.payload.to_string()) for r in session.get(selector, timeout=timeout) if r.ok is not None]


def snapshot(t: float) -> dict:
    """A synthetic autopilot snapshot at simulated time t (a steady 0.5 m/s descent)."""
    return {"time_s": t, "depth_m": 0.5 * t, "velocity_mps": 0.5, "accel_mps2": 0.0, "thrust_n": 30.0,
            "z_d_m": 0.5 * t, "v_d_mps": 0.5, "a_d_mps2": 0.0, "s_mps": 0.0, "mode": "GUIDED", "armed": True,
            "target_depth_m": 10.0, "energy_j": 12.0 * t, "battery_remaining_pct": 99.0,
            "battery_voltage_v": 16.0, "failsafe": None}


def make(*overrides: str, cli: ZenohOverrides | None = None, instance: int = 0) -> ZenohTelemetry:
    """A ZenohTelemetry listening on a free loopback port (unless overrides say otherwise)."""
    config = load_config(None, ["zenoh.listen=[tcp/127.0.0.1:0]", *overrides])
    return ZenohTelemetry(resolve_settings(config, cli, instance, SYSID))


def wait_matched(zt: ZenohTelemetry, kind: str = "telemetry") -> None:
    """Wait until the subscriber's declaration reached the vehicle (for telemetry, its matching listener too: no
    snapshot is put before it tells), so no sample is published into the void."""
    assert wait_until(lambda: zt._publishers[kind].matching_status.matching
                      and (kind != "telemetry" or zt._telemetry_wanted))


DOC = DOCS / "zenoh.md"


def documented_fields() -> set[str]:
    """The first-column names (`name`) of every table row in docs/zenoh.md."""
    names = set()
    for line in DOC.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^\| (`[^|]+`) \|", line)
        if m:
            names.update(re.findall(r"`([^`]+)`", m.group(1)))
    return names
