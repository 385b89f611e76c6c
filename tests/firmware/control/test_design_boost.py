"""The design tool's optimal boost: the best eet-boost for a dive, next to the optimal U2, in `uvsitl design`."""

import json
from dataclasses import replace

import pytest

from firmware_sim.control.design import optimal_boost
from firmware_sim.control.energy import plan_energy_j
from firmware_sim.control.planner import plan


@pytest.mark.parametrize("depth", [1.0, 2.0, 12.0])
def test_the_optimal_boost_is_feasible_consistent_and_no_worse_than_the_configured_one(boost_setup, depth):
    vehicle, thrust, power, cfg = boost_setup
    best = optimal_boost(0.0, depth, vehicle, thrust, cfg, power)
    assert thrust.u2_n < best.thrust_n <= thrust.max_n and 0.0 < best.fraction <= 1.0
    flown = plan(0.0, 0.0, depth, vehicle, thrust, replace(cfg, boost_n=best.thrust_n, boost_fraction=best.fraction))
    assert plan_energy_j(flown, power) == pytest.approx(best.energy_j, rel=1e-12)
    assert best.eet_energy_j == pytest.approx(plan_energy_j(plan(0.0, 0.0, depth, vehicle, thrust,
                                                                 replace(cfg, kind="eet")), power), rel=1e-12)
    configured = plan_energy_j(plan(0.0, 0.0, depth, vehicle, thrust, cfg), power)
    assert best.energy_j <= configured * (1.0 + 1e-6) and best.energy_j < best.eet_energy_j


def test_without_room_above_u2_there_is_no_boost(boost_setup):
    vehicle, thrust, power, cfg = boost_setup
    full = replace(thrust, u2_n=thrust.max_n)
    best = optimal_boost(0.0, 2.0, vehicle, full, cfg, power)
    assert best.fraction == 0.0 and best.thrust_n == full.u2_n and best.energy_j == best.eet_energy_j


def test_uvsitl_design_reports_the_boost_next_to_the_optimal_u2(boost_setup, uvsitl):
    vehicle, thrust, power, cfg = boost_setup
    out = uvsitl("design", "--target", "2", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["optimal_U2_n"] == pytest.approx(thrust.u2_n)
    best = optimal_boost(0.0, 2.0, vehicle, thrust, cfg, power)
    assert report["optimal_boost_thrust_n"] == pytest.approx(best.thrust_n)
    assert report["optimal_boost_fraction"] == pytest.approx(best.fraction)
    assert report["optimal_boost_energy_j"] < report["optimal_u2_eet_energy_j"]
    plain = uvsitl("design", "--target", "2")
    assert plain.returncode == 0, plain.stderr
    assert "energy-optimal boost" in plain.stdout and "eet-boost" in plain.stdout
