"""A flood of bad requests is refused in full but shown at REFUSALS_SHOWN_PER_S texts a second, then counted."""

from firmware_sim.vehicle.outbox import REFUSALS_SHOWN_PER_S
from tests.support.firmware_rig import Rig


def test_a_refusal_flood_is_shown_at_a_bounded_rate_and_summarised():
    rig = Rig()
    rig.heartbeat()
    rig.clear()
    flood = 4 * REFUSALS_SHOWN_PER_S
    for _ in range(flood):
        rig.goal_global(5.0)  # in MANUAL every depth goal is refused
    assert len(rig.texts()) == REFUSALS_SHOWN_PER_S
    assert len(rig.events_of("refusal")) == REFUSALS_SHOWN_PER_S
    rig.run(1.5, gcs_heartbeat=True)
    summary = [e for e in rig.events_of("refusal") if e.get("hidden")]
    assert [e["hidden"] for e in summary] == [flood - REFUSALS_SHOWN_PER_S]
    assert any(f"{flood - REFUSALS_SHOWN_PER_S} more requests refused" in t for t in rig.texts())
    rig.goal_global(5.0)
    assert len(rig.events_of("refusal")) == REFUSALS_SHOWN_PER_S + 2  # a new second shows refusals again
