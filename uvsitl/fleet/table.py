"""The fleet's table of vehicles, printed once they are all flying, as it was with a process a vehicle."""

from __future__ import annotations


def table(rows: list[tuple[int, int, dict[str, str]]]) -> str:
    """One row per vehicle (system id, process id, its ready line's fields): system id, process id, UDP endpoint
    and uvgcs --connect URL over Zenoh."""
    cells = [("sysid", "pid", "mavlink", "zenoh_mavlink")] + [
        (str(sysid), str(pid), ready.get("mavlink", "-"), ready.get("zenoh_mavlink", "-"))
        for sysid, pid, ready in sorted(rows, key=lambda row: row[0])]
    widths = [max(len(r[i]) for r in cells) for i in range(4)]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in cells)
