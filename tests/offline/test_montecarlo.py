"""The compiled Monte-Carlo engine against the scalar closed loop, run for run, and its command line."""

import dataclasses
import json
import math

import numpy as np
import pytest

import uvsitl.offline.montecarlo as mc
from firmware_sim.control.planner import plan
from firmware_sim.errors import UvsitlError
from uvsitl.offline.simulate import simulate
from uvsitl.world.plant import PLANT, PlantParams

DT = 0.002
TOL_M = 0.02


def scalar_outcome(result, thrust):
    """The engine's per-run figures, computed from one scalar simulate() result."""
    return {
        "arrival_time_s": result.arrival_time(TOL_M),
        "peak_depth_error_m": float(np.max(np.abs(result.z - result.z_d))),
        "peak_thrust_n": float(np.max(np.abs(result.thrust))),
        "energy_j": float(result.energy_j[-1]),
        "saturated": bool(np.any((result.thrust <= thrust.min_n) | (result.thrust >= thrust.max_n))),
        "overshoot_m": max(0.0, float(np.max(result.z - result.trajectory.z_target))),  # every dive here goes down
        "hold_error_m": result.summary(TOL_M)["steady_depth_error_m"],
    }


def setup(config, target=2.0, max_thrust=None):
    vehicle, ctrl, power = config.vehicle(), config.controller(), config.power()
    thrust = config.thrust() if max_thrust is None else dataclasses.replace(config.thrust(), max_n=max_thrust)
    traj = plan(0.0, 0.0, target, vehicle, thrust, config.planner())
    return traj, vehicle, ctrl, thrust, power


def test_every_run_agrees_with_the_scalar_simulation(config, monkeypatch):
    # thrust max 52 N: some runs saturate, some do not, so both branches are compared
    monkeypatch.setattr(mc, "CHUNK_RUNS", 2)  # three chunks, each shared by two threads
    traj, vehicle, ctrl, thrust, power = setup(config, max_thrust=52.0)
    plants = mc.draw_plants(7, 5, vehicle, 0.75, 5.0)
    duration = traj.duration + 1.0
    batch = mc.fly(traj, vehicle, ctrl, thrust, power, plants, DT, duration, TOL_M, workers=2)
    saturated = set()
    for i in range(5):
        single = mc.plant_of_run(plants, i)
        assert isinstance(single.a, float) and single.a_c == plants[i, PLANT.a_c]
        expected = scalar_outcome(simulate(traj, vehicle, ctrl, thrust, power, single, DT, duration), thrust)
        for name, value in expected.items():
            got = getattr(batch, name)[i]
            if name == "saturated":
                assert got == value
                saturated.add(value)
            else:
                assert (math.isnan(got) and math.isnan(value)) or math.isclose(got, value, rel_tol=1e-9,
                                                                               abs_tol=1e-9), (name, i, got, value)
    assert saturated == {True, False}
    assert np.any(np.isfinite(batch.arrival_time_s))


def test_a_run_ending_before_arrival_agrees_too(config):
    traj, vehicle, ctrl, thrust, power = setup(config, target=12.0)
    plants = mc.draw_plants(2, 2, vehicle, 0.5, 5.0)
    batch = mc.fly(traj, vehicle, ctrl, thrust, power, plants, DT, 1.0, TOL_M)
    single = simulate(traj, vehicle, ctrl, thrust, power, mc.plant_of_run(plants, 1), DT, 1.0)
    summary = single.summary(TOL_M)
    assert math.isnan(batch.arrival_time_s[1]) and math.isnan(summary["arrival_time_s"])
    assert math.isnan(summary["steady_depth_error_m"])
    assert math.isclose(batch.energy_j[1], summary["energy_j"], rel_tol=1e-9)


def test_draws_stay_within_their_bounds(config):
    plants = mc.draw_plants(3, 2000, config.vehicle(), 0.3, 4.0)
    assert plants.shape == (2000, PLANT.size)
    a, a_c, disturbance = plants[:, PLANT.a], plants[:, PLANT.a_c], plants[:, PLANT.disturbance_n]
    assert np.all((a >= 0) & (a <= 0.3)) and np.all(np.abs(a_c) <= 0.3)
    assert np.any(a_c < 0) and np.any(a_c > 0)
    assert np.all((disturbance >= 0) & (disturbance <= 4.0))
    for phase in (plants[:, PLANT.phase], plants[:, PLANT.wobble_phase]):
        assert np.all((phase >= 0) & (phase < 2 * math.pi)) and np.ptp(phase) > 6.0


def test_an_empty_batch_is_a_clear_error(config):
    traj, vehicle, ctrl, thrust, power = setup(config)
    empty = mc.draw_plants(3, 0, vehicle, 0.3, 4.0)
    with pytest.raises(UvsitlError, match="at least one run"):
        mc.fly(traj, vehicle, ctrl, thrust, power, empty, DT, 1.0, TOL_M)


def test_a_nominal_batch_is_the_nominal_run_everywhere(config):
    traj, vehicle, ctrl, thrust, power = setup(config)
    plants = mc.draw_plants(0, 6, vehicle, 0.0, 0.0)
    duration = traj.duration + 1.0
    summary = mc.summarise(mc.fly(traj, vehicle, ctrl, thrust, power, plants, DT, duration, TOL_M))
    nominal = scalar_outcome(simulate(traj, vehicle, ctrl, thrust, power, PlantParams.nominal(vehicle), DT,
                                      duration), thrust)
    for name in mc.METRICS:
        values = list(summary[name].values())
        assert all(math.isclose(v, nominal[name], rel_tol=1e-9, abs_tol=1e-12) for v in values), name
    assert summary["within_thrust_bounds"] == 1.0 and summary["not_arrived"] == 0


def test_percentiles_are_ordered_and_plausible(config):
    traj, vehicle, ctrl, thrust, power = setup(config)
    plants = mc.draw_plants(1, 40, vehicle, 0.75, 5.0)
    outcomes = mc.fly(traj, vehicle, ctrl, thrust, power, plants, DT, traj.duration + 2.0, TOL_M)
    summary = mc.summarise(outcomes)
    for name in mc.METRICS:
        p = summary[name]
        assert p["p5"] <= p["p50"] <= p["p95"] <= p["max"], name
        assert p["p5"] < p["max"] or name == "overshoot_m", name  # the draws really differ
    assert 0.0 <= summary["within_thrust_bounds"] <= 1.0
    assert abs(summary["arrival_time_s"]["p50"] - traj.t_end) < 2.0
    assert summary["peak_thrust_n"]["p50"] >= thrust.u2_n


def test_never_arrived_runs_are_counted_not_percentiled():
    values = np.array([1.0, math.nan, 3.0])
    assert mc.percentiles(values) == pytest.approx({"p5": 1.1, "p50": 2.0, "p95": 2.9, "max": 3.0})
    assert mc.percentiles(np.array([math.nan]))["max"] is None


def run_json(uvsitl, *args):
    out = uvsitl("montecarlo", "--target", "1", "--dt", "0.005", "--json", *args)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_cli_json_plot_and_seed(uvsitl, tmp_path):
    png = tmp_path / "hist.png"
    first = run_json(uvsitl, "--runs", "20", "--seed", "5", "--uncertainty", "0.5", "--plot", str(png))
    for key in ("runs", "seed", "uncertainty", "disturbance_n", "planned_arrival_s", "within_thrust_bounds",
                "not_arrived", "vehicle_steps_per_s", *mc.METRICS):
        assert key in first, key
    for name in mc.METRICS:
        assert set(first[name]) == {"p5", "p50", "p95", "max"}
    assert first["runs"] == 20 and first["uncertainty"] == 0.5 and first["disturbance_n"] == 5.0
    assert png.stat().st_size > 10_000
    again = run_json(uvsitl, "--runs", "20", "--seed", "5", "--uncertainty", "0.5")
    assert all(again[name] == first[name] for name in mc.METRICS)


def test_the_seed_decides_the_draws(config):
    def draws(seed):
        return mc.draw_plants(seed, 3000, config.vehicle(), 0.5, 5.0)

    same, other = draws(5), draws(6)
    for column in (PLANT.a, PLANT.a_c, PLANT.wobble_phase, PLANT.disturbance_n, PLANT.phase):
        assert np.array_equal(draws(5)[:, column], same[:, column])
        assert not np.array_equal(other[:, column], same[:, column])


def test_a_runs_draw_depends_on_the_seed_and_its_index_alone(config):
    many = mc.draw_plants(5, 3000, config.vehicle(), 0.5, 5.0)
    for runs in (1, 1024, 1500):
        assert np.array_equal(mc.draw_plants(5, runs, config.vehicle(), 0.5, 5.0), many[:runs])


def test_the_chunking_does_not_change_the_outcomes(config, monkeypatch):
    traj, vehicle, ctrl, thrust, power = setup(config)
    plants = mc.draw_plants(4, 11, vehicle, 0.75, 5.0)
    whole = mc.fly(traj, vehicle, ctrl, thrust, power, plants, DT, 1.0, TOL_M)
    monkeypatch.setattr(mc, "CHUNK_RUNS", 3)
    chunked = mc.fly(traj, vehicle, ctrl, thrust, power, plants, DT, 1.0, TOL_M, workers=1)
    for name in (*mc.METRICS, "saturated"):
        assert np.array_equal(getattr(whole, name), getattr(chunked, name), equal_nan=True), name


@pytest.mark.parametrize("args, message", [
    (["--target", "2", "--runs", "0"], "--runs: must be at least 1"),
    (["--target", "2", "--runs", "-4"], "--runs: must be at least 1"),
    (["--target", "nan", "--runs", "3"], "--target: must be finite"),
    (["--target", "2", "--runs", "3", "--uncertainty", "1.5"], "must be in [0, 1)"),
    (["--target", "500", "--runs", "3"], "outside [0, 100] m"),
])
def test_bad_input_is_one_line_and_exit_2(uvsitl, args, message):
    out = uvsitl("montecarlo", *args)
    assert out.returncode == 2
    assert "Traceback" not in out.stderr and out.stdout == ""
    last = out.stderr.strip().splitlines()[-1]  # argparse prints its usage above; the error is one line
    assert message in last and last.startswith("uvsitl")
