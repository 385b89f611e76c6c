"""The loop's hand-off to a publisher thread: in order, an urgent sample ahead of those waiting, a lossy stream's
limit, everything queued delivered by close()."""

import logging
import threading

from tests.support.waiting import WAIT_S
from uvsitl.links.handoff import Handoff

log = logging.getLogger("tests.handoff")


def held_lane(first_delivered: threading.Event, release: threading.Event):
    """A hand-off whose lane records what it delivers and holds its first delivery until release is set."""
    delivered: list[str] = []

    def deliver(kind: str, item: str) -> None:
        if not delivered:
            first_delivered.set()
            release.wait(WAIT_S)
        delivered.append(item)

    handoff = Handoff("test hand-off", log)
    return handoff, handoff.lane("test", deliver, log), delivered


def test_an_urgent_sample_goes_ahead_of_those_waiting_and_the_rest_keep_their_order():
    first, release = threading.Event(), threading.Event()
    handoff, lane, delivered = held_lane(first, release)
    lane.put("frame", "s0")
    assert first.wait(WAIT_S)  # the thread holds s0: what follows waits in the queue
    for item in ("s1", "s2", "s3"):
        lane.put("frame", item)
    lane.put("frame", "reply", urgent=True)
    lane.put("frame", "s4")
    release.set()
    handoff.close()
    assert delivered == ["s0", "reply", "s1", "s2", "s3", "s4"]
    assert lane.dropped == 0


def test_a_sample_over_its_limit_is_dropped_and_counted_while_an_urgent_one_still_goes():
    first, release = threading.Event(), threading.Event()
    handoff, lane, delivered = held_lane(first, release)
    lane.put("frame", "s0")
    assert first.wait(WAIT_S)
    for i in range(1, 6):
        lane.put("frame", f"s{i}", limit=2)  # two wait, three dropped
    lane.put("frame", "reply", urgent=True)
    release.set()
    handoff.close()
    assert delivered == ["s0", "reply", "s1", "s2"]
    assert lane.dropped == 3
