"""Summarise a MAVLink tlog (`uvsitl run --tlog`, MAVProxy, QGroundControl) or an MCAP file (`uvsitl run --mcap`);
optionally plot it, write a CSV, or convert it to MCAP for Foxglove (docs/foxglove.md).

The summary: vehicle, time span, depth range, energy, mode changes and every STATUSTEXT; for an MCAP file
without a summary (a recording killed mid-run), how much of it could be read.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import numpy as np

from gcs_tools.client.telemetry import write_csv
from gcs_tools.errors import GcsError
from gcs_tools.logs.mcap_log import Recovery, write_mcap
from gcs_tools.logs.tlog_reader import TlogContents, log_messages, read_tlog


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("tlog", metavar="LOG", help="the .tlog file, or an .mcap file with a /mavlink channel")
    p.add_argument("--plot", metavar="FILE", help="write a depth/velocity/thrust plot (PNG)")
    p.add_argument("--csv", metavar="FILE", help="write time, depth, velocity, reference, goal, thrust, energy as CSV")
    p.add_argument("--mcap", metavar="FILE", help="write every frame and the Foxglove topics built from them as MCAP")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")


def summary(log: TlogContents) -> dict:
    """The figures `uvgcs log` prints (SI units, vehicle time)."""
    series = log.series
    t, depth = series.times("depth_m"), series.values("depth_m")
    energy = series.values("energy_j")
    return {
        "sysid": log.sysid,
        "messages": sum(log.counts.values()),
        "depth_samples": len(depth),
        "start_s": float(t[0]) if len(t) else None,
        "end_s": float(t[-1]) if len(t) else None,
        "max_depth_m": float(np.max(depth)) if len(depth) else None,
        "final_depth_m": float(depth[-1]) if len(depth) else None,
        "energy_j": float(energy[-1] - energy[0]) if len(energy) else None,
        "goals_m": [float(g) for g in series.values("goal_m")],
        "modes": [{"time_s": time_s, "mode": mode, "armed": armed} for time_s, mode, armed in log.modes],
        "statustexts": [{"time_s": s.time_s, "severity": s.severity_name, "text": s.text} for s in log.statustexts],
        "recovery": dataclasses.asdict(log.recovery) if log.recovery is not None else None,
    }


def format_summary(info: dict) -> str:
    """The summary as text."""
    def num(key: str, unit: str, digits: int = 2) -> str:
        return "-" if info[key] is None else f"{info[key]:.{digits}f} {unit}"

    lines = [f"vehicle sysid {info['sysid']}: {info['messages']} messages, {info['depth_samples']} depth samples",
             f"time     {num('start_s', 's')} .. {num('end_s', 's')}",
             f"depth    max {num('max_depth_m', 'm', 3)}, final {num('final_depth_m', 'm', 3)}",
             f"energy   {num('energy_j', 'J', 0)}"]
    if info["goals_m"]:
        lines.append("goals    " + ", ".join(f"{g:g} m" for g in info["goals_m"]))
    for m in info["modes"]:
        lines.append(f"mode     t={m['time_s'] or 0:8.2f} s  {m['mode']}{' armed' if m['armed'] else ''}")
    for s in info["statustexts"]:
        lines.append(f"message  t={s['time_s'] or 0:8.2f} s  [{s['severity']}] {s['text']}")
    if info["recovery"] is not None:
        lines.append(f"file     {Recovery(**info['recovery'])}")
    return "\n".join(lines)


def run(args: argparse.Namespace, config: None) -> int:
    log = read_tlog(args.tlog)
    info = summary(log)
    if args.csv:
        try:
            info["csv_rows"] = write_csv(log.series, args.csv)
        except OSError as exc:
            raise GcsError(f"cannot write CSV {args.csv}: {exc.strerror or exc}") from None
    if args.mcap:
        info["mcap_frames"] = write_mcap(log_messages(args.tlog), log.sysid, args.mcap)
    if args.plot:
        from gcs_tools.logs.plots import plot_dive  # matplotlib only when plotting: CLI startup

        plot_dive(log.series, args.plot, f"uvgcs log {args.tlog}")
    if args.json:
        print(json.dumps(info))
    else:
        print(format_summary(info))
        if args.csv:
            print(f"csv: {args.csv} ({info['csv_rows']} rows)")
        if args.mcap:
            print(f"mcap: {args.mcap} ({info['mcap_frames']} frames)")
        if args.plot:
            print(f"plot: {args.plot}")
    return 0
