"""The batch kernels of the Monte-Carlo engine (plant, SMC, energy) against the plain-float paths, element by element."""

import dataclasses
import math

import numpy as np
import pytest

import uvsitl.montecarlo as mc
from firmware_sim.energy import PowerModel
from firmware_sim.smc import smc_step
from uvsitl.plant import PlantParams, acceleration, rk4_step

RUNS = 64


def random_plants(rng, vehicle, runs=RUNS, a_c=True):
    """A batch with every uncertainty term switched on, each run different."""
    return PlantParams(
        A=vehicle.A, C=vehicle.C, N=vehicle.N, a=rng.uniform(0.0, 0.75, runs),
        a_c=rng.uniform(-0.75, 0.75, runs) if a_c else None, wobble_phase=rng.uniform(0.0, 2 * math.pi, runs),
        disturbance_n=rng.uniform(0.0, 5.0, runs), phase=rng.uniform(0.0, 2 * math.pi, runs), omega=2.0,
        current_n=rng.uniform(-2.0, 2.0, runs))


def close(batch, singles, rel=1e-12, abs_=1e-12):
    assert batch.shape == (len(singles),)
    for got, want in zip(batch.tolist(), singles, strict=True):
        assert math.isclose(got, want, rel_tol=rel, abs_tol=abs_) or math.isnan(got) and math.isnan(want), (got, want)


@pytest.mark.parametrize("a_c", [True, False])
def test_batch_rk4_steps_are_the_float_steps(config, a_c):
    rng = np.random.default_rng(11)
    plants = random_plants(rng, config.vehicle(), a_c=a_c)
    z, v = rng.uniform(0.0, 20.0, RUNS), rng.uniform(-1.5, 1.5, RUNS)
    u = rng.uniform(-100.0, 100.0, RUNS)
    t = 17.25
    for _ in range(3):  # a few steps from the same start, so the in-place buffers are reused
        z_b, v_b = rk4_step(t, z, v, u, 1e-3, plants)
        singles = [rk4_step(t, float(z[i]), float(v[i]), float(u[i]), 1e-3, mc.plant_of_run(plants, i))
                   for i in range(RUNS)]
        assert isinstance(singles[0][0], float)
        close(z_b, [s[0] for s in singles])
        close(v_b, [s[1] for s in singles])
        z, v, t = z_b, v_b, t + 1e-3


def test_batch_acceleration_is_the_float_acceleration(config):
    rng = np.random.default_rng(12)
    plants = random_plants(rng, config.vehicle())
    v, u = rng.uniform(-1.5, 1.5, RUNS), rng.uniform(-100.0, 100.0, RUNS)
    got = acceleration(3.5, v, u, plants)
    close(got, [acceleration(3.5, float(v[i]), float(u[i]), mc.plant_of_run(plants, i)) for i in range(RUNS)])
    assert not np.shares_memory(got, acceleration(3.5, v, u, plants))  # a fresh array each call


def test_a_nominal_batch_steps_as_the_nominal_float_path(config):
    nominal = PlantParams.nominal(config.vehicle())
    v = np.linspace(-1.0, 1.0, 9)
    z_b, v_b = rk4_step(2.0, np.zeros(9), v, 30.0, 1e-3, nominal)
    for i in range(9):
        z_1, v_1 = rk4_step(2.0, 0.0, float(v[i]), 30.0, 1e-3, nominal)
        assert math.isclose(z_b[i], z_1, rel_tol=1e-13, abs_tol=1e-15)
        assert math.isclose(v_b[i], v_1, rel_tol=1e-13, abs_tol=1e-15)


def test_array_steps_and_times_broadcast(config):
    # bench/energy_optimum steps many pieces at once, each with its own dt, some of them empty
    plant = PlantParams.nominal(config.vehicle(), a=0.2, disturbance_n=3.0)
    dt = np.array([1e-3, 2e-3, 5e-3, 0.0])
    thrust = np.array([10.0, 0.0, -20.0, 30.0])
    with np.errstate(all="raise"):
        z_b, v_b = rk4_step(0.5, np.zeros(4), np.full(4, 0.3), thrust, dt, plant)
    for i, u in enumerate(thrust.tolist()):
        z_1, v_1 = rk4_step(0.5, 0.0, 0.3, u, float(dt[i]), plant)
        assert math.isclose(z_b[i], z_1, rel_tol=1e-12) and math.isclose(v_b[i], v_1, rel_tol=1e-12)
    assert (z_b[3], v_b[3]) == (0.0, 0.3)


@pytest.mark.parametrize("switch", ["sat", "sign"])
def test_batch_smc_is_the_float_smc(config, switch):
    vehicle, thrust = config.vehicle(), config.thrust()
    ctrl = dataclasses.replace(config.controller(), switch=switch)
    rng = np.random.default_rng(13)
    z, v = rng.uniform(0.0, 20.0, RUNS), rng.uniform(-1.5, 1.5, RUNS)
    z[:8] = 10.0  # on the surface s = 0 with v = v_d: sign(0) = 0
    v[:8] = 0.4
    z[8:16] += 30.0  # far off: both thrust bounds reached
    z[16:24] -= 30.0
    z[24] = math.nan  # a NaN state gives a NaN command on both paths, never a finite thrust
    z_d, v_d, a_d = 10.0, 0.4, -0.2
    out = smc_step(z, v, z_d, v_d, a_d, vehicle, ctrl, thrust)
    singles = [smc_step(float(z[i]), float(v[i]), z_d, v_d, a_d, vehicle, ctrl, thrust) for i in range(RUNS)]
    for name in ("thrust_n", "s", "gain_n"):
        close(getattr(out, name), [getattr(s, name) for s in singles])
    assert {thrust.min_n, thrust.max_n} <= set(out.thrust_n.tolist())


def test_batch_smc_takes_a_reference_per_vehicle(config):
    vehicle, ctrl, thrust = config.vehicle(), config.controller(), config.thrust()
    z_d, v_d, a_d = np.array([1.0, 2.0]), np.array([0.1, 0.5]), np.array([0.3, -0.3])
    out = smc_step(np.array([1.1, 1.9]), np.array([0.2, 0.4]), z_d, v_d, a_d, vehicle, ctrl, thrust)
    for i, (z, v) in enumerate(((1.1, 0.2), (1.9, 0.4))):
        single = smc_step(z, v, float(z_d[i]), float(v_d[i]), float(a_d[i]), vehicle, ctrl, thrust)
        assert math.isclose(out.thrust_n[i], single.thrust_n, rel_tol=1e-12)


@pytest.mark.parametrize("curve", ["t200_16v", "t200_12v", "power_law"])
@pytest.mark.parametrize("bound_n", [100.0, 25.0])
def test_energy_meter_sums_the_power_model(curve, bound_n):
    power = PowerModel(curve=curve, thrusters=2, hotel_w=15.0)
    rng = np.random.default_rng(14)
    history = rng.uniform(-bound_n, bound_n, (300, RUNS))
    history[:50, :4] = bound_n  # at the bound and at rest
    history[:, 4] = 0.0
    meter = mc.EnergyMeter(power, bound_n, RUNS)
    for u in history:
        meter.add(u)
    want = [sum(power.power_w(float(u)) for u in history[:, i]) * 0.002 for i in range(RUNS)]
    close(meter.energy_j(0.002), want, rel=1e-11)
