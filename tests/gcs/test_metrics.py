"""Step metrics, the result table and the progress bar: pure functions on recorded samples."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from gcs_tools import DepthState, StatusText
from gcs_tools.client.flight import find_plan
from gcs_tools.client.metrics import format_table, overshoot_m, settled_at, step_result
from gcs_tools.client.progress import DepthProgress, fraction
from gcs_tools.client.telemetry import TelemetrySeries


def series_of(times, depths, energies=None):
    s = TelemetrySeries()
    for i, (t, z) in enumerate(zip(times, depths)):
        s.add("depth_m", t, z)
        if energies is not None:
            s.add("energy_j", t, energies[i])
    return s


def test_settled_at_is_the_last_entry_into_the_band():
    t = np.arange(6.0)
    assert settled_at(t, np.array([0, 4.95, 5.2, 5.05, 5.0, 5.0]), 5.0, 0.1) == 3.0
    assert settled_at(t, np.array([0, 1, 2, 3, 4, 4.5]), 5.0, 0.1) is None
    assert settled_at(t, np.full(6, 5.0), 5.0, 0.1) == 0.0


def test_overshoot_follows_the_direction_of_travel():
    assert overshoot_m(np.array([0, 3, 5.3, 5.0]), 0.0, 5.0) == pytest.approx(0.3)
    assert overshoot_m(np.array([5, 1, -0.0, 0.2]), 5.0, 0.2) == pytest.approx(0.2)   # ascent past 0.2 m to 0 m
    assert overshoot_m(np.array([0, 2, 4]), 0.0, 5.0) == 0.0


def test_step_result_and_table():
    s = series_of([0, 1, 2, 3, 4], [0.0, 2.0, 4.0, 5.02, 5.0], [100, 150, 200, 230, 240])
    r = step_result(s, "5 m", 5.0, 0.1, 0.0, 4.0, 3.5)
    assert (r.travel_s, r.planned_s, r.energy_j, r.reached) == (3.0, 3.5, 140, True)
    assert r.overshoot_m == pytest.approx(0.02) and r.error_m == 0.0
    missed = step_result(s, "9 m", 9.0, 0.1, 0.0, 4.0, None)
    assert not missed.reached and missed.to_dict()["travel_s"] is None
    table = format_table([r, missed]).splitlines()
    assert table[0].split()[:2] == ["step", "goal"]
    assert table[1].split()[:3] == ["1", "5", "m"] and "yes" in table[1] and "NO" in table[2]


def test_find_plan_matches_the_goal():
    texts = [StatusText(1.0, 6, "Plan 12.00 m: arrive in 13.4 s"), StatusText(1.0, 6, "Reached command #1"),
             StatusText(2.0, 6, "Plan 0.00 m: arrive in 39.2 s")]
    assert find_plan(texts, 0.0) == (2, 39.2)
    assert find_plan(texts, 12.0) == (0, 13.4)
    assert find_plan(texts, 5.0) is None


def test_progress_plain_text_prints_each_tenth_once():
    out = io.StringIO()
    bar = DepthProgress("step 1 10 m", 0.0, 10.0, out, tty=False)
    for z in np.linspace(0.0, 10.0, 101):
        bar(DepthState(float(z), float(z), 0.5))
    bar.close()
    lines = out.getvalue().splitlines()
    assert len(lines) == 11 and lines[-1].count("#") == 30
    assert fraction(5.0, 5.0, 3.0) == 1.0 and fraction(10.0, 0.0, 2.5) == 0.75
    assert not math.isnan(fraction(0.0, 1.0, float("inf")))
