"""The SITL's Foxglove view and MCAP log: the autopilot's snapshots, events and plans on the topics of
gcs_tools.logs.foxglove_topics, and (MCAP only) every MAVLink frame, sent or received; for a physics process
(`uvsitl physics`), the plant's truth on /vehicle/truth instead.

The fixed-rate loop only hands samples to a publisher thread (uvsitl.links.handoff), which encodes them and
logs them to the server and the file (gcs_tools.logs.foxglove_sinks); a slow client or disk never slows the
loop. /vehicle/state goes out at foxglove.rate_hz of simulated time; log times are the wall clock when
the loop handed the sample over, as the tlog stamps frames. docs/foxglove.md has the topics.

The MCAP file is flushed every FLUSH_PERIOD_S of simulated time: the loop queues a flush behind the samples
of that period, the thread closes the file's chunk when it gets there, so a SIGKILL loses only the samples
of the last period (and those still queued), whatever the speedup.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from pathlib import Path

from gcs_tools.logs import foxglove_topics as topics
from uvsitl.config import ConfigError
from uvsitl.links.handoff import own_lane
from uvsitl.links.publishing import SimRate, to_json

log = logging.getLogger("uvsitl.foxglove")

FLUSH_PERIOD_S = 0.25  # s of simulated time between MCAP flushes, decided at each /vehicle/state sample (rate_hz)
_FLUSH = "flush"  # the hand-off's kind for a flush of the MCAP file

# snapshot keys /vehicle/state carries unchanged
_STATE_KEYS = ("time_s", "depth_m", "z_d_m", "velocity_mps", "v_d_mps", "a_d_mps2", "thrust_n", "s_mps",
               "energy_j", "battery_remaining_pct", "battery_voltage_v", "mode", "armed")


def state_message(snapshot: dict, bound_fields: dict[str, float | None]) -> dict:
    """/vehicle/state from an autopilot snapshot and the bound fields (gcs_tools.logs.foxglove_topics.bounds)."""
    return {**{k: snapshot[k] for k in _STATE_KEYS}, **bound_fields}


class FoxglovePublisher:
    """The topics named (a vehicle's by default) on a Foxglove server at `server` (host, port) and/or in the MCAP
    file `mcap`."""

    def __init__(self, server: tuple[str, int] | None, mcap: Path | None, rate_hz: float,
                 names: Sequence[str] = topics.TOPICS) -> None:
        """Bind the server and create the file: ConfigError (one line) if either fails."""
        from gcs_tools.logs.foxglove_sinks import FoxgloveSinks, SinkError  # foxglove's library (~6 MB, ~0.05 s
        # to load) only in a process that serves a view or writes a file
        try:
            self._sinks = FoxgloveSinks(server, mcap, name="uvsitl", topics=names)
        except SinkError as exc:
            raise ConfigError(str(exc)) from None
        self._server = server
        self._rate = SimRate(rate_hz)
        self._truth_rate = SimRate(rate_hz)
        self._flush_rate = SimRate(1.0 / FLUSH_PERIOD_S) if mcap is not None else None
        self._bounds = topics.bounds({})
        self._handoff = own_lane("foxglove publisher", self._deliver, log)

    def endpoint(self) -> str | None:
        """The server's ws:// URL as bound (None without a server), for the ready line."""
        if self._server is None:
            return None
        host = self._server[0]
        return f"ws://{f'[{host}]' if ':' in host else host}:{self._sinks.port}"

    def set_params(self, params: dict[str, float]) -> None:
        """Take the thrust bounds and the boundary layer the state carries from the parameter values."""
        self._bounds = topics.bounds(params)

    def publish_telemetry(self, snapshot: dict) -> None:
        """Queue /vehicle/state when due at rate_hz of snapshot["time_s"], then a flush of the MCAP file when one
        is due (every FLUSH_PERIOD_S of it)."""
        if self._rate.due(snapshot["time_s"]):
            self._handoff.put(topics.STATE, (time.time_ns(), state_message(snapshot, self._bounds)))
        self._maybe_flush(snapshot["time_s"])

    def publish_truth(self, sample: dict) -> None:
        """Queue /vehicle/truth (a physics process's plant state) when due at rate_hz of sample["time_s"], then a
        flush of the MCAP file when one is due."""
        if self._truth_rate.due(sample["time_s"]):
            self._handoff.put(topics.TRUTH, (time.time_ns(), sample))
        self._maybe_flush(sample["time_s"])

    def _maybe_flush(self, time_s: float) -> None:
        """A flush of the MCAP file behind the samples queued, when one is due at time_s (s simulated)."""
        if self._flush_rate is not None and self._flush_rate.due(time_s):
            self._handoff.put(_FLUSH, None)

    def publish_events(self, events: list[dict]) -> None:
        """Queue each event: "plan" events on /vehicle/plan, the others on /vehicle/events."""
        now_ns = time.time_ns()
        for event in events:
            self._handoff.put(topics.PLAN if event.get("type") == "plan" else topics.EVENTS, (now_ns, event))

    def record_frame(self, frame: bytes) -> None:
        """Queue one raw MAVLink frame for the MCAP's /mavlink channel, stamped now."""
        self._handoff.put(topics.MAVLINK, (time.time_ns(), frame))

    def _deliver(self, topic: str, item: tuple[int, object] | None) -> None:
        if topic == _FLUSH:
            self._sinks.flush()
            return
        log_time_ns, payload = item
        if topic == topics.MAVLINK:
            self._sinks.log_frame(payload, log_time_ns)
        else:
            self._sinks.log(topic, to_json(payload), log_time_ns)

    def close(self) -> None:
        """Log everything queued, then stop the server and finish the MCAP file; safe to call twice."""
        self._handoff.close()
        self._sinks.close()
