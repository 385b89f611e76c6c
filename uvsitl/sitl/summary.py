"""How a run went: its figures (what `--summary-json` writes) and the one line logged at exit."""

from __future__ import annotations

from typing import TYPE_CHECKING

from uvsitl.links import rx_drops
from uvsitl.links.mavlink_udp import MavlinkUdp
from uvsitl.sitl.pacing import LatenessStats, Pacer
from uvsitl.world.timeline import US_PER_S

if TYPE_CHECKING:  # zenoh loads only when a session opens
    from uvsitl.links.zenoh_mavlink import ZenohMavlink

SUMMARY_VERSION = 1  # of the --summary-json document


def run_figures(speedup: float | None, pacer: Pacer | None, now_us: int, transport: MavlinkUdp,
            zenoh_link: ZenohMavlink | None) -> dict:
    """Simulated time (s) up to now_us, the real-time factor, tick lateness when paced (speedup not None) and the
    frames in and out over UDP (transport) and Zenoh (zenoh_link)."""
    rtf = pacer.real_time_factor(now_us) if pacer is not None else 0.0
    return {"version": SUMMARY_VERSION, "simulated_s": now_us / US_PER_S, "speedup": speedup,
            "real_time_factor": rtf, "lateness": lateness_figures(pacer) if speedup is not None else None,
            "frames": frame_figures(transport, zenoh_link)}


def lateness_figures(pacer: Pacer | None) -> dict:
    """Tick lateness (ms) with the histogram of every tick: [lower edge ms, count] of each non-empty 0.01 ms bin,
    the last bin holding all from 100 ms (all zero before the loop ran: no pacer)."""
    st, slips = (pacer.stats, pacer.slips) if pacer is not None else (LatenessStats(), 0)
    bin_ms = st.bin_s * 1e3
    return {"p50_ms": round(st.percentile_s(50) * 1e3, 6), "p99_ms": round(st.percentile_s(99) * 1e3, 6),
            "max_ms": round(st.max_s * 1e3, 6), "ticks": st.count, "deadline_misses": st.misses,
            "re_anchored": slips, "bin_ms": bin_ms,
            "histogram": [[round(i * bin_ms, 6), n] for i, n in enumerate(st.bins) if n]}


def frame_figures(transport: MavlinkUdp, zenoh_link: ZenohMavlink | None) -> dict:
    """The frames received, sent and dropped (by reason) over UDP, and over Zenoh when that link is on."""
    t = transport
    out = {"received": t.rx_frames, "sent": t.tx_frames, "datagrams_sent": t.tx_datagrams,
           "bad_dropped": t.rx_bad, "dropped_by_reason": {r: n for r, n in t.dropped.items() if n},
           "socket_errors": t.os_errors, "withheld_from_absent": t.tx_withheld}
    if zenoh_link is not None:
        z = zenoh_link
        out["zenoh"] = {"received": z.rx_frames, "sent": z.tx_frames, "inbox_overflow": z.rx_overflow,
                        "publisher_dropped": z.tx_dropped}
    return out


def summary_line(figures: dict) -> str:
    """The run's figures as the one line logged at exit."""
    late, frames = figures["lateness"], figures["frames"]
    timing = (f"; tick lateness p50 {late['p50_ms']:.3f} ms, p99 {late['p99_ms']:.3f} ms, "
              f"max {late['max_ms']:.3f} ms; deadline misses {late['deadline_misses']} of {late['ticks']}; "
              f"re-anchored {late['re_anchored']} times" if late else "")
    return (f"stopped at t={figures['simulated_s']:.3f} s simulated, real-time factor "
            f"{figures['real_time_factor']:.1f}x{timing}; bad frames dropped {frames['bad_dropped']} "
            f"({rx_drops.summary(frames['dropped_by_reason'])}); frames received {frames['received']}, "
            f"sent {frames['sent']} in {frames['datagrams_sent']} datagrams ({frames['withheld_from_absent']} withheld from "
            f"stations not there), socket errors {frames['socket_errors']}"
            + (f"; over Zenoh: frames received {z['received']}, sent {z['sent']}"
               if (z := frames.get("zenoh")) else ""))
