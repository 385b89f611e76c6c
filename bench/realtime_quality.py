"""Real-time quality: `uvsitl run --speedup 1` for 60 s with a ground station connected and a dive flown.

The SITL's own figures (its --summary-json at exit): autopilot tick lateness p50, p99, max and the
deadline misses. Drift, measured from outside: the vehicle's SYSTEM_TIME.time_boot_ms against the
station's monotonic clock over the run (a least-squares slope; 0 ppm is no drift). Baselines, measured in
the same run: a bare Python loop pacing itself at 400 Hz on absolute deadlines with time.sleep, and the same
loop busy-waiting instead of sleeping (no scheduler wake-up involved: what is left is the machine taking the CPU
away); and the share of CPU time the hypervisor stole during the SITL's run (/proc/stat).
The plot (bench/results/realtime_quality.png): each baseline's lateness distribution (the samples stay in
memory, not in the JSON) against the SITL's, from the histogram of every tick its summary holds.
"""

from __future__ import annotations

import os
import time

import numpy as np
from matplotlib.figure import Figure as MplFigure

from bench.common import Figure, Result, save_plot
from bench.sitl_support import Station, sitl, summary_of

SECONDS = 60.0
BASELINE_S = 10.0
SPIN_BASELINE_S = 3.0
AUTOPILOT_HZ = 400.0
TARGET_P99_MS = 0.5
TARGET_DRIFT_PPM = 1000.0  # 0.1 %: 60 ms over the minute
HISTOGRAM_TOP_MS = 100.0  # uvsitl.sitl.pacing keeps lateness in 10 us bins up to 100 ms, then one overflow bin
LATE_FLOOR_MS = 1e-3  # on the log axis, wake-ups less than 1 us late (a busy-wait's usual) are drawn at 1 us


def bare_loop_lateness_ms(seconds: float, rate_hz: float, spin: bool = False) -> np.ndarray:
    """How late (ms) each wake-up of a loop on absolute deadlines is, sleeping (or, spin, busy-waiting) to them."""
    period = 1.0 / rate_hz
    start = time.monotonic()
    late = []
    for k in range(1, int(seconds * rate_hz) + 1):
        deadline = start + k * period
        if spin:
            while time.monotonic() < deadline:
                pass
        else:
            pause = deadline - time.monotonic()
            if pause > 0:
                time.sleep(pause)
        late.append(time.monotonic() - deadline)
    return np.asarray(late) * 1e3


def _cpu_jiffies() -> tuple[int, int] | None:
    """(steal, total) CPU jiffies of all cores so far, from /proc/stat (None where there is none)."""
    try:
        with open("/proc/stat", encoding="ascii") as stat:
            fields = [int(x) for x in stat.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (fields[7] if len(fields) > 7 else 0), sum(fields[:8])


def _percentiles(late_ms: np.ndarray) -> dict[str, float]:
    return {"p50_ms": float(np.percentile(late_ms, 50)), "p99_ms": float(np.percentile(late_ms, 99)),
            "max_ms": float(late_ms.max())}


def _exceedance(late_ms: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The complementary CDF: sorted lateness (ms, floored at LATE_FLOOR_MS) and the share at least that late."""
    x = np.maximum(np.sort(late_ms), LATE_FLOOR_MS)
    return x, 1.0 - np.arange(x.size) / x.size


def _histogram_exceedance(histogram: list[list[float]]) -> tuple[np.ndarray, np.ndarray]:
    """The complementary CDF of a lateness histogram ([lower edge ms, count] of each non-empty bin): each
    edge (floored at LATE_FLOOR_MS) and the share of ticks at least that late."""
    edges, counts = (np.asarray(x, dtype=float) for x in zip(*histogram, strict=True))
    return np.maximum(edges, LATE_FLOOR_MS), np.cumsum(counts[::-1])[::-1] / counts.sum()


def plot_lateness(baselines: dict[str, np.ndarray], histogram: list[list[float]], title: str) -> MplFigure:
    """How late the 400 Hz wake-ups were (ms): each baseline's samples and the SITL's tick histogram as
    complementary CDFs on log axes, and the p99 target, so the reader sees where the machine's stalls begin."""
    fig = MplFigure(figsize=(8.5, 5.5), layout="constrained")
    ax = fig.subplots()
    for label, late_ms in baselines.items():
        ax.plot(*_exceedance(late_ms), lw=1.2, label=f"{label} ({late_ms.size} wake-ups)")
    ticks = int(sum(n for _, n in histogram))
    ax.step(*_histogram_exceedance(histogram), where="post", color="k", lw=1.2,
            label=f"uvsitl run --speedup 1, autopilot ticks ({ticks}; 10 us bins)")
    ax.axvline(TARGET_P99_MS, color="tab:red", ls="--", lw=1, label=f"p99 target {TARGET_P99_MS:g} ms")
    ax.axhline(0.01, color="tab:gray", ls=":", lw=1, label="1 % of wake-ups (p99)")
    ax.set(xscale="log", yscale="log", xlabel=f"lateness (ms; under {LATE_FLOOR_MS * 1e3:g} us drawn at it)",
           ylabel="share of wake-ups at least this late", title=title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    return fig


def run() -> Result:
    began = time.perf_counter()
    sleep_ms = bare_loop_lateness_ms(BASELINE_S, AUTOPILOT_HZ)
    spin_ms = bare_loop_lateness_ms(SPIN_BASELINE_S, AUTOPILOT_HZ, spin=True)
    baseline, spinning = _percentiles(sleep_ms), _percentiles(spin_ms)
    jiffies = _cpu_jiffies()
    proc = sitl("1", SECONDS)
    with proc:
        station = Station(proc.mavlink_url)
        try:
            station.arm_guided()
            station.dive_to(5.0)
            stamps = []
            deadline = time.monotonic() + SECONDS + 30.0
            while proc._proc.poll() is None and time.monotonic() < deadline:
                try:
                    at, msg = station.wait("SYSTEM_TIME", timeout=1.0)
                except TimeoutError:
                    continue
                stamps.append((at, msg.time_boot_ms / 1e3))
        finally:
            station.close()
    summary = summary_of(proc.figures)
    after = _cpu_jiffies()
    steal = (after[0] - jiffies[0]) / max(1, after[1] - jiffies[1]) if jiffies and after else None
    wall, boot = (np.asarray(x) for x in zip(*stamps, strict=True))
    slope = float(np.polyfit(wall - wall[0], boot - boot[0], 1)[0])
    drift_ppm = (slope - 1.0) * 1e6
    details = {"summary": summary, "drift_ppm": drift_ppm, "system_time_samples": len(stamps),
               "bare_python_loop_400hz": baseline, "busy_wait_loop_400hz": spinning, "cpu_steal_share": steal}
    ref = (f"bare Python sleep loop at 400 Hz: p50 {baseline['p50_ms']:.3f} ms, p99 {baseline['p99_ms']:.3f} ms, "
           f"max {baseline['max_ms']:.3f} ms; busy-wait loop p99 {spinning['p99_ms']:.3f} ms")
    p99 = summary["lateness_p99_ms"]
    figures = [
        Figure("autopilot tick lateness p50", summary["lateness_p50_ms"], "ms", ref, "report", None),
        Figure("autopilot tick lateness p99", p99, "ms", ref, f"< {TARGET_P99_MS:g} ms", p99 < TARGET_P99_MS),
        Figure("autopilot tick lateness max", summary["lateness_max_ms"], "ms", ref, "report", None),
        Figure("p99 lateness / bare loop p99", p99 / baseline["p99_ms"], "x", ref, "report", None),
        Figure("deadline misses", summary["deadline_misses"], f"of {summary['ticks']}", ref, "report", None),
        Figure("clock drift (SYSTEM_TIME vs station)", drift_ppm, "ppm", "the station's monotonic clock",
               f"|drift| < {TARGET_DRIFT_PPM:g} ppm", abs(drift_ppm) < TARGET_DRIFT_PPM),
    ]
    notes = [f"p99 lateness is the SITL histogram's overflow bin: at least {HISTOGRAM_TOP_MS:g} ms"] \
        if p99 >= HISTOGRAM_TOP_MS else []
    if spinning["p99_ms"] >= TARGET_P99_MS:
        stolen = "" if steal is None else f"; the hypervisor stole {steal:.1%} of the CPU time during the run"
        notes.append(f"at this load (average {os.getloadavg()[0]:.2f}) the machine cannot hold a {TARGET_P99_MS:g} ms "
                     f"p99: even a busy-wait loop, which never sleeps, was {spinning['p99_ms']:.1f} ms late at p99"
                     f"{stolen}")
    steal_text = "" if steal is None else f", hypervisor steal {steal:.1%}"
    figure = plot_lateness({"bare Python sleep loop": sleep_ms, "busy-wait loop": spin_ms},
                           proc.figures["lateness"]["histogram"],
                           f"lateness of each 400 Hz wake-up, load average {os.getloadavg()[0]:.2f}{steal_text}")
    plot = save_plot(figure, "realtime_quality")
    return Result("realtime_quality", figures, details, notes, time.perf_counter() - began, plot=plot)
