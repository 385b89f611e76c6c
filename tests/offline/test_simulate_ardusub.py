"""ArduSub's depth controller flown offline (controller.kind ardusub): a dive that arrives and holds, its figures
agreeing with its trace, the same plant and reference as the SMC's, a goal that comes after GUIDED has held its
stopping point, a Monte Carlo of it, and a bad kind refused with the usual error."""

import math

import numpy as np
import pytest

from uvsitl.config import ConfigError
from uvsitl.offline.campaign import Campaign, Chunk, chunks, fly_chunk
from uvsitl.offline.montecarlo import Outcomes, plant_of_run, psc_outcomes, summarise
from firmware_sim.control.planner import plan
from uvsitl.offline.simulate import OUTCOME, GuidedEntry, simulate_dive, simulate_psc
from uvsitl.world.build import plant_from_config


@pytest.fixture(scope="module")
def ardusub(config):
    return config.with_overrides(["controller.kind=ardusub"])


def test_a_guided_dive_arrives_holds_and_its_figures_agree_with_its_trace(config, ardusub):
    result = simulate_dive(ardusub, 3.0, duration_s=30.0)
    thrust = config.thrust()
    f = result.dive_figures(0.02, 20.0, thrust.min_n, thrust.max_n)
    arrived = result.t >= f["arrival_time_s"]
    assert result.controller == f["controller"] == "ardusub" and 0.0 < f["arrival_time_s"] < 20.0
    assert np.all(np.abs(result.z[arrived] - 3.0) <= 0.02) and abs(result.z[~arrived][-1] - 3.0) > 0.02
    assert f["overshoot_m"] == pytest.approx(max(np.max(result.z) - 3.0, 0.0))
    assert 0.0 < f["energy_to_arrival_j"] < f["energy_j"] == pytest.approx(result.energy_j[-1])
    assert f["hold_rms_m"] == pytest.approx(np.sqrt(np.mean((result.z[result.t >= 20.0] - 3.0) ** 2)))
    assert f["hold_rms_m"] < 0.02 and math.isfinite(f["arrival_over_plan"])
    assert thrust.min_n <= f["thrust_min_n"] and f["thrust_max_n"] <= thrust.max_n
    assert np.all(np.isnan(result.s)) and abs(result.z_d[-1] - 3.0) < 1e-6  # its own path ends at the goal


def test_it_runs_at_ardusubs_loop_on_the_smcs_plant_and_reference(config, ardusub):
    psc, smc = simulate_dive(ardusub, 5.0, duration_s=10.0), simulate_dive(config, 5.0, duration_s=10.0)
    assert np.diff(psc.t) == pytest.approx(1 / 400) and psc.t[-1] == pytest.approx(smc.t[-1])
    assert psc.trajectory.plan == smc.trajectory.plan and psc.trajectory.t_end == smc.trajectory.t_end
    assert psc.thrust[0] == 0.0 and psc.thrust[1] > 0.0  # the throttle of a loop reaches the thrusters the next


def test_the_autotest_gains_arrive_sooner_with_less_overshoot_than_the_firmwares(config, ardusub):
    """ArduPilot's sub.parm (what its SITL loads) against the firmware's defaults on the paper's 89 kg vehicle."""
    thrust = config.thrust()
    autotest = ardusub.with_overrides(["psc.accz_p=2", "psc.accz_i=4", "psc.accz_ff=0.75", "psc.jerk_z=8"])
    firmware, tuned = (simulate_dive(c, 12.0, duration_s=40.0).dive_figures(0.1, 30.0, thrust.min_n, thrust.max_n)
                       for c in (ardusub, autotest))
    assert tuned["arrival_time_s"] < firmware["arrival_time_s"] and tuned["overshoot_m"] < firmware["overshoot_m"]


@pytest.mark.parametrize("override, fragment", [
    ("controller.kind=pid", "--set controller.kind: 'controller.kind' must be smc or ardusub, got 'pid'"),
    ("psc.accz_p=-1", "--set psc.accz_p: 'psc.accz_p' must be in [0, 100000] (PSC_ACCZ_P), got -1.0"),
    ("psc.thst_hover=1", "'psc.thst_hover' must be in [0.125, 0.6875] (MOT_THST_HOVER)"),   # ArduPilot's bounds
    ("psc.speed_down=0", "'psc.speed_down' must be in [0.01, 1000] m/s (WPNAV_SPEED_DN)"),
    ("psc.throttle_cutoff_hz=-1", "'psc.throttle_cutoff_hz' must be >= 0"),          # no parameter of ArduPilot's
])
def test_a_bad_controller_setting_is_the_loaders_one_line_error(config, override, fragment):
    with pytest.raises(ConfigError) as err:
        config.with_overrides([override])
    assert fragment in str(err.value) and "\n" not in str(err.value)


def test_a_monte_carlo_of_arduSubs_controller_gives_each_runs_own_dive(config):
    """A campaign with controller.kind ardusub: each run's outcomes are its plant's offline dive's, its own chunk."""
    wavy = config.with_overrides(["controller.kind=ardusub", "uncertainty.a=0.3", "environment.wave_height_m=0.5",
                                  "simulate.settle_time=20.0", "simulate.arrival_tolerance=0.1"])
    campaign = Campaign(wavy, 4.0, 0.0, 7, ideal_thrusters=False)
    rows = fly_chunk(Chunk(campaign, 0, 3, ""))
    assert rows.shape == (3, OUTCOME.size) and len({tuple(r) for r in rows}) == 3  # a plant and sea each
    sim = wavy["simulate"]
    again = simulate_psc(campaign.trajectory(), wavy.psc(), wavy.psc_limits(), wavy.thrust(), wavy.power(),
                         plant_of_run(campaign.plants(0, 3), 1), sim["dt"], campaign.duration_s())
    np.testing.assert_array_equal(rows[1], psc_outcomes(again, wavy.thrust(), sim["arrival_tolerance"]))
    s = summarise(Outcomes.from_array(rows), campaign.trajectory().t_end)
    assert s["not_arrived"] < 3 and 0.0 < s["energy_j"]["p50"]
    assert s["hold_rms_m"]["p50"] < wavy["environment"]["wave_height_m"]  # it holds, in its waves
    assert chunks(campaign, 3)[0].key != chunks(Campaign(config, 4.0, 0.0, 7, ideal_thrusters=False), 3)[0].key


def test_a_goal_after_guided_held_its_stopping_point_flies_from_that_hold(ardusub):
    """On the truth (no sensing), an entry held for no time with the throttle the controller starts from anyway is
    the dive without an entry, bit for bit, and after MANUAL (its throttle 0) the goal's integrator pushes down
    from the start; held 1 s after MANUAL, the dive starts at the goal from where that hold left the vehicle, and
    arrives as late at the most."""
    traj = plan(0.0, 0.0, 4.0, ardusub.vehicle(), ardusub.thrust(), ardusub.planner())
    args = (ardusub.psc(), ardusub.psc_limits(), ardusub.thrust(), ardusub.power(), plant_from_config(ardusub),
            ardusub["simulate"]["dt"], 20.0)
    fresh = simulate_psc(traj, *args, t_start_s=5.0)
    same = simulate_psc(traj, *args, t_start_s=5.0, entry=GuidedEntry(0.0, 0.0, 0.0, 0.5))
    assert np.array_equal(fresh.z, same.z) and np.array_equal(fresh.thrust, same.thrust)
    after_manual = simulate_psc(traj, *args, t_start_s=5.0, entry=GuidedEntry(0.0, 0.0, 0.0))
    assert after_manual.thrust[40] > fresh.thrust[40] + 5.0  # N down, 0.1 s in (the throttle filter between)
    with pytest.raises(ValueError, match="held_s"):
        GuidedEntry(0.0, 0.0, -1.0)
    held = simulate_psc(traj, *args, t_start_s=5.0, entry=GuidedEntry(0.0, 0.0, 1.0))
    assert held.t[0] == 5.0 and len(held.t) == len(fresh.t)
    assert held.thrust[0] > 1.0  # N down: the hold's last throttle, the integrator still pushing
    arrival = [r.t[np.argmax(np.abs(r.z - 4.0) < 0.05)] for r in (fresh, held)]
    assert arrival[1] <= arrival[0] + 0.05 and abs(held.z[-1] - 4.0) < 0.05
