"""Load: eight ground stations (sysids 240-247, each its own pymavlink connection and 127.0.0.1 socket) send
a heartbeat at 1 Hz and 300 requests a second each (PARAM_REQUEST_READ, COMMAND_LONG MAV_CMD_REQUEST_MESSAGE
SYSTEM_TIME, TIMESYNC in turn) while a separate measuring client flies a 12 m dive on `uvsitl run --speedup 1`.

Baseline, measured in the same run: the same dive on a fresh vehicle with a single station at 30 requests a
second, for the unloaded ack latency and tracking error. Figures: requests answered, the COMMAND_ACK ratio,
ack latency p50/p99 with and without load, the dive's max |depth - reference| (NAV_CONTROLLER_OUTPUT.alt_error
at 20 Hz) with and without load, the worst station's delivered HEARTBEAT and GLOBAL_POSITION_INT against the
vehicle's nominal rates, and the SITL's own closing summary (tick lateness, deadline misses) of both runs.

Usage: python -m bench load   (or python -m bench.load)
"""

from __future__ import annotations

import time

from bench.common import Figure, Result, print_figures
from bench.sitl_support import summary_of
from tests.support.load_rig import REQUESTS, STREAMS, DiveRun, fly_dive, percentile

DEPTH_M = 12.0
STATIONS = 8
RATE_HZ = 300.0
BASELINE_RATE_HZ = 30.0
TRACKING_FACTOR = 3.0  # as tests/reliability/test_load.py: 20 Hz samples of a sub-millimetre error
MIN_DELIVERED = 0.7


def _summary_line(run: DiveRun) -> str:
    return next(line for line in reversed(run.output) if "stopped at t=" in line)


def _latencies_ms(run: DiveRun, field: str) -> list[float]:
    return [x * 1e3 for t in run.stations for x in getattr(t, field)]


def _describe(run: DiveRun) -> dict:
    """The figures behind the JSON for one run: totals, latency percentiles, per-station tallies, summary."""
    acks, syncs = _latencies_ms(run, "ack_latency_s"), _latencies_ms(run, "timesync_rtt_s")
    return {
        "tracking_error_m": run.tracking_error_m, "final_depth_m": run.final_depth_m, "nominal_hz": run.nominal_hz,
        "sent": sum(sum(t.sent.values()) for t in run.stations),
        "answered": sum(sum(t.answered.values()) for t in run.stations),
        "ack_ms": {"p50": percentile(acks, 50), "p99": percentile(acks, 99), "max": max(acks, default=float("nan"))},
        "timesync_rtt_ms": {"p50": percentile(syncs, 50), "p99": percentile(syncs, 99)},
        "kernel_drops": {"vehicle": run.vehicle_drops, "stations": sum(t.kernel_drops for t in run.stations)},
        "stations": [{"sysid": t.sysid, "sent": dict(t.sent), "answered": dict(t.answered), "foreign": t.foreign,
                      "sim_span_s": t.sim_span_s, "streams": {k: t.streams[k] for k in STREAMS},
                      "delivered": {k: t.delivered(k, run.nominal_hz[k]) for k in STREAMS},
                      "kernel_drops": t.kernel_drops} for t in run.stations],
        "sitl_summary": summary_of(run.figures), "sitl_summary_line": _summary_line(run),
    }


def _report(loaded: dict, base: dict) -> None:
    """Printed beside the figures: totals, each station's delivered stream rates, both SITL summaries."""
    span_s = max(s["sim_span_s"] for s in loaded["stations"])
    print(f"  load: {STATIONS} stations x {RATE_HZ:g} requests/s: {loaded['sent']} sent over {span_s:.1f} s "
          f"({loaded['sent'] / span_s:.0f}/s), {loaded['answered']} answered; kernel drops {loaded['kernel_drops']}")
    for s in loaded["stations"]:
        rates = ", ".join(f"{k} {s['streams'][k]} = {s['delivered'][k]:.1%} of nominal" for k in STREAMS)
        print(f"  station {s['sysid']}: answered {s['answered']} of {s['sent']}; over {s['sim_span_s']:.1f} s: {rates}")
    print(f"  SITL under load: {loaded['sitl_summary_line']}")
    print(f"  SITL baseline:   {base['sitl_summary_line']}")


def run() -> Result:
    began = time.perf_counter()
    base_run = fly_dive(DEPTH_M, 1.0, stations=1, rate_hz=BASELINE_RATE_HZ)
    load_run = fly_dive(DEPTH_M, 1.0, stations=STATIONS, rate_hz=RATE_HZ)
    base, loaded = _describe(base_run), _describe(load_run)
    _report(loaded, base)
    commands = sum(t.sent["command"] for t in load_run.stations)
    acks = sum(t.answered["command"] for t in load_run.stations)
    lost_allowed = loaded["kernel_drops"]["stations"]
    all_answered = all(t.sent[k] - t.kernel_drops <= t.answered[k] <= t.sent[k] and t.foreign == 0
                       for t in load_run.stations for k in REQUESTS) and load_run.vehicle_drops == 0
    worst = {k: min(s["delivered"][k] for s in loaded["stations"]) for k in STREAMS}
    ratio = load_run.tracking_error_m / base_run.tracking_error_m
    b_ack, l_ack = base["ack_ms"], loaded["ack_ms"]
    b_sum, l_sum = base["sitl_summary"], loaded["sitl_summary"]
    no_load = f"1 station at {BASELINE_RATE_HZ:g}/s"
    figures = [
        Figure("requests answered", loaded["answered"] / loaded["sent"], f"({loaded['answered']} of {loaded['sent']})",
               "every one, each on its own link", f"all (loss only up to {lost_allowed} kernel drops at stations)",
               all_answered),
        Figure("COMMAND_ACK per COMMAND_LONG", acks / commands, f"({acks} of {commands})", "1 ack per command", "= 1",
               acks == commands),
        Figure("ack latency p50 under load", l_ack["p50"], "ms", f"{no_load}: {b_ack['p50']:.3f} ms", "report", None),
        Figure("ack latency p99 under load", l_ack["p99"], "ms", f"{no_load}: {b_ack['p99']:.3f} ms", "report", None),
        Figure("max |depth - reference| under load", load_run.tracking_error_m * 1e3, "mm",
               f"{no_load}: {base_run.tracking_error_m * 1e3:.3f} mm", f"<= {TRACKING_FACTOR:g}x baseline",
               ratio <= TRACKING_FACTOR),
        *(Figure(f"{k} delivered, worst station", worst[k], "of nominal",
                 f"{load_run.nominal_hz[k]:.3g} Hz simulated", f">= {MIN_DELIVERED:.0%}", worst[k] >= MIN_DELIVERED)
          for k in STREAMS),
        Figure("SITL deadline misses under load", l_sum["deadline_misses"], f"of {l_sum['ticks']}",
               f"{no_load}: {b_sum['deadline_misses']} of {b_sum['ticks']}", "report", None),
        Figure("SITL tick lateness p99 under load", l_sum["lateness_p99_ms"], "ms",
               f"{no_load}: {b_sum['lateness_p99_ms']:.3f} ms", "report", None),
    ]
    notes = ["tick lateness p99 of 100 ms is the SITL histogram's overflow bin (>= 100 ms)"] \
        if l_sum["lateness_p99_ms"] >= 100.0 else []
    details = {"stations": STATIONS, "rate_hz": RATE_HZ, "depth_m": DEPTH_M, "loaded": loaded, "baseline": base}
    return Result("load", figures, details, notes, time.perf_counter() - began)


if __name__ == "__main__":
    result = run()
    print_figures(result)
    for note in result.notes:
        print(f"  note: {note}")
