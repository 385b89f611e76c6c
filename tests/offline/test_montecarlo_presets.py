"""The Monte Carlo over a preset: the hold error's RMS against its closed form, campaigns that fly
the configured environment and thrusters with a sea of its own each run, chunks that still equal whole runs, and
the command line's new figures."""

import math

import numpy as np
import pytest

from firmware_sim.control.smc import smc_design
from uvsitl.config import load_config
from uvsitl.offline.campaign import Campaign, Chunk, chunks, fly_chunk
from uvsitl.offline.montecarlo import Outcomes, summarise
from uvsitl.offline.simulate import OUTCOME, fly_group
from uvsitl.world.plant import WAVES, PlantParams

DT = 0.002
WAVY = ["environment.wave_height_m=1.5", "environment.wave_period_s=6.0", "simulate.dt=0.002"]


def pinned_hold(config, ref_depths, t_hold_s):
    """fly_group's outcomes for a vehicle pinned on a 5 m floor (a current of 50 N down, thrusters that cannot push
    up) while the reference holds at ref_depths, one a step: the error is exactly 5 - z_d every step."""
    plant = PlantParams.nominal(config.vehicle(), current_n=50.0, thrust_min_n=0.0, bottom_m=5.0)
    ref = np.column_stack((ref_depths, np.zeros_like(ref_depths), np.zeros_like(ref_depths)))
    out = np.empty((1, OUTCOME.size))
    fly_group(ref, 0.0, DT, 5.0, 0.0, smc_design(config.vehicle(), config.controller(), config.thrust()),
              plant.row.reshape((1, -1)), config.power().table, 5.0, 0.02, t_hold_s, out, np.empty((0, 10)))
    return dict(zip(OUTCOME.names, out[0], strict=True))


def test_hold_rms_of_a_constant_offset_is_the_offset(config):
    got = pinned_hold(config, np.full(500, 4.9), 0.0)
    assert got["hold_rms_m"] == pytest.approx(0.1, abs=1e-12)
    assert got["hold_error_m"] == pytest.approx(0.1, abs=1e-12)


def test_hold_rms_is_the_root_mean_square_over_the_steps_after_the_planned_arrival(config):
    # 200 steps 0.3 m off, then 100 at 0.1 m and 100 at 0.2 m: from t = 200 DT on, sqrt((0.01 + 0.04) / 2)
    depths = np.concatenate((np.full(200, 4.7), np.full(100, 4.9), np.full(100, 4.8)))
    got = pinned_hold(config, depths, 200 * DT - DT / 2)
    assert got["hold_rms_m"] == pytest.approx(math.sqrt(0.025), abs=1e-12)
    assert got["hold_error_m"] == pytest.approx(0.2, abs=1e-12)
    assert math.isnan(pinned_hold(config, depths, 1.0)["hold_rms_m"])  # no step at or after t_hold


def campaign_outcomes(campaign, runs):
    return Outcomes.from_array(fly_chunk(Chunk(campaign, 0, runs, "")))


def test_a_storm_campaign_holds_worse_than_the_pools():
    rms = {}
    for environment in ("pool", "storm"):
        config = load_config(environment=environment, overrides=["simulate.dt=0.002", "uncertainty.a=0.2"])
        rms[environment] = summarise(campaign_outcomes(Campaign(config, 2.0, 0.0, 3), 16))["hold_rms_m"]
    assert rms["storm"]["p50"] > rms["pool"]["p50"] and rms["storm"]["p95"] > rms["pool"]["p95"]


def test_every_run_has_a_sea_of_its_own_and_the_t200s_fly_when_asked():
    config = load_config(vehicle="bluerov2-heavy", overrides=WAVY)  # a = d = 0: only the sea differs run to run
    campaign = Campaign(config, 3.0, 0.0, 5)
    plants = campaign.plants(0, 6)
    assert plants.shape[1] > WAVES
    assert len({tuple(p[WAVES:]) for p in plants}) == 6
    assert np.array_equal(plants[3:], campaign.plants(3, 6))
    outcomes = campaign_outcomes(campaign, 6)
    assert len(set(outcomes.hold_rms_m)) == 6 and np.all(outcomes.hold_rms_m > 0.0)
    t200 = campaign_outcomes(Campaign(config, 3.0, 0.0, 5, ideal_thrusters=False), 6)
    assert not np.array_equal(t200.hold_rms_m, outcomes.hold_rms_m)
    assert Campaign(config, 3.0, 0.0, 5).digest("c") != Campaign(config, 3.0, 0.0, 5, False).digest("c")


def test_chunks_of_a_wavy_t200_campaign_equal_its_whole_runs():
    config = load_config(vehicle="bluerov2-heavy", environment="harbour", overrides=[*WAVY, "uncertainty.a=0.3"])
    campaign = Campaign(config, 4.0, 0.0, 9, ideal_thrusters=False)
    whole = fly_chunk(Chunk(campaign, 0, 11, ""))
    parts = chunks(campaign, 11, 4)
    assert [c.runs for c in parts] == [4, 4, 3]
    assert np.array_equal(np.concatenate([fly_chunk(c) for c in reversed(parts)][::-1]), whole, equal_nan=True)


def test_the_command_line_prints_the_new_figures(uvsitl):
    done = uvsitl("montecarlo", "--vehicle", "bluerov2-heavy", "--environment", "harbour", "--runs", "16",
                  "--target", "11", "--dt", "0.002", "--thrusters", "t200", timeout_s=600)
    assert done.returncode == 0, done.stderr
    lines = {line.split(" (")[0]: line for line in done.stdout.splitlines()}
    for figure in ("arrival_time", "overshoot", "hold_rms", "energy", "arrival_over_plan"):
        assert len(lines[figure].split()) == 6, lines[figure]  # name, unit, p5, p50, p95, max
    assert "t200 thrusters" in done.stdout and "within thrust bounds:" in done.stdout
