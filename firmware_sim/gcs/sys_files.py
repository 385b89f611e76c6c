"""The @SYS files this firmware serves over MAVLink FTP: what it runs periodically, for a ground station to read.

ArduPilot's @SYS has threads.txt, tasks.txt (its scheduler's tasks with their timing), dma.txt, memory.txt,
timers.txt, uarts.txt and more. Here only tasks.txt means something: the firmware's periodic work and the
rate of every stream, in Hz of simulated time (this firmware keeps no wall-clock timing, so there are no
MAX/MIN/AVG columns). The others describe hardware and threads a pure model does not have; opening them
NAKs FileNotFound.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.scheduler import FAST_LOOP, SLOW_TASKS
from firmware_sim.gcs.stream_groups import GROUPS
from firmware_sim.gcs.streams import StreamScheduler

_STREAMED = (mavlink2.MAVLINK_MSG_ID_HEARTBEAT,) + tuple(m for g in GROUPS for m in g.messages)


def tasks_txt(streams: StreamScheduler) -> bytes:
    """tasks.txt: one line per task of the scheduler table and per stream: name and rate (Hz, simulated
    time; 0 is off)."""
    rows = [(task.method.lstrip("_"), f"{task.rate_hz:g} Hz") for task in FAST_LOOP + SLOW_TASKS]
    for msg_id in _STREAMED:
        interval = streams.interval_s(msg_id)
        rate = 0.0 if math.isinf(interval) else 1.0 / interval
        rows.append((f"stream {mavlink2.mavlink_map[msg_id].msgname}", f"{rate:g} Hz"))
    return ("TasksV1 (rates in simulated time)\n" + "".join(f"{name:<40} {rate}\n" for name, rate in rows)).encode()
