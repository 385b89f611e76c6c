"""The realistic sensors against their data sheets: the Bar30's 0.1 mbar steps, RMS noise (scaled to OSR 1024)
and 80 Hz samples held between, the accelerometer's bias and white noise; reproducible from the seed."""

import math
import statistics

import pytest

from uvsitl.world.sensors import (BLOCK_TICKS, SLOT_US, DepthSensor, DepthSensorModel, bar30_pressure, pressure_pa,
                            pressure_slot)

REALISTIC = DepthSensorModel(ideal=False, seed=7)
TICK_S = 1.0 / REALISTIC.imu_hz


def readings(model, seconds, depth_m=5.0, accel_mps2=0.0):
    sensor = DepthSensor(model)
    return [sensor.read(k * TICK_S, depth_m, 0.2, accel_mps2) for k in range(round(seconds * model.imu_hz))]


def samples(rs):
    """The distinct pressure samples of a run of readings (each is read at every tick until the next)."""
    out = {}
    for r in rs:
        out.setdefault(r.pressure_time_s, r.pressure_pa)
    return out


def test_a_reading_moves_in_the_30bas_01_mbar_steps():
    for r in readings(REALISTIC, 5.0):
        assert r.pressure_pa / 10.0 == round(r.pressure_pa / 10.0)
    assert bar30_pressure(101329.9, 0.0, 10.0) == 101330.0 and bar30_pressure(101324.9, 0.0, 10.0) == 101320.0
    assert bar30_pressure(101324.9, 0.0, 0.0) == 101324.9


def test_ardupilots_driver_samples_pressure_80_times_a_second_and_the_reading_holds_between():
    rs = readings(REALISTIC, 10.0)
    taken = samples(rs)
    assert len(taken) == 800
    slots = [pressure_slot(round(t * 1e6)) for t in taken]
    assert all(s >= 0 for s in slots) and len(set(slots)) == 800
    assert not any(s % 5 == 4 for s in slots)  # the temperature's slot: no pressure sample
    assert all(r.pressure_pa == taken[r.pressure_time_s] for r in rs)
    assert all(0.0 <= r.time_s - r.pressure_time_s < 2 * SLOT_US / 1e6 for r in rs)
    assert all(r.velocity_mps is None for r in rs)


def test_the_pressure_noise_is_the_osr_8192_rms_scaled_to_osr_1024_with_the_quantisation_on_top():
    """The default is the data sheet's 0.2 mbar at OSR 8192 times sqrt(8192 / 1024) (an estimate, uvsitl.world.sensors);
    quantising to q adds a uniform error of variance q^2/12 to the noise's."""
    assert DepthSensorModel().pressure_noise_pa == pytest.approx(20.0 * math.sqrt(8192 / 1024), abs=0.5)
    true = pressure_pa(5.0, REALISTIC)
    errors = [p - true for p in samples(readings(REALISTIC, 300.0)).values()]
    assert len(errors) == 24000
    expected = math.hypot(REALISTIC.pressure_noise_pa, REALISTIC.pressure_step_pa / math.sqrt(12.0))
    assert statistics.stdev(errors) == pytest.approx(expected, rel=0.03)
    assert abs(statistics.fmean(errors)) < 4.0 * expected / math.sqrt(len(errors)) + 1.0


def test_the_accelerometer_reads_truth_plus_its_bias_plus_the_noise_density_over_the_nyquist_band():
    """White noise of density ND sampled at 400 Hz: a sample's deviation is ND sqrt(200 Hz)."""
    model = DepthSensorModel(ideal=False, seed=3, accel_bias_mps2=0.1, accel_bias_std_mps2=0.0)
    errors = [r.accel_mps2 - 0.5 for r in readings(model, 60.0, accel_mps2=0.5)]
    sigma = 0.00098 * math.sqrt(400 / 2)
    assert model.accel_noise_mps2 == pytest.approx(sigma)
    assert statistics.stdev(errors) == pytest.approx(sigma, rel=0.03)
    assert statistics.fmean(errors) == pytest.approx(0.1, abs=4.0 * sigma / math.sqrt(len(errors)))


def test_the_drawn_bias_has_the_configured_spread():
    draws = [DepthSensorModel(ideal=False, seed=s, accel_bias_mps2=0.01).accel_bias_total_mps2 for s in range(2000)]
    assert statistics.stdev(draws) == pytest.approx(0.02, rel=0.08)
    assert statistics.fmean(draws) == pytest.approx(0.01, abs=0.002)


def test_the_noise_is_the_seeds_and_the_tick_numbers_whoever_reads_it():
    """Two sensors of one seed give the same readings; a sensor asked for a later tick first (a span's block)
    still reads each tick's draws; another seed differs."""
    seconds = 2 * BLOCK_TICKS / 400 + 1.0
    first, again = readings(REALISTIC, seconds), readings(REALISTIC, seconds)
    assert first == again
    late = DepthSensor(REALISTIC)
    late.block(BLOCK_TICKS * 2)
    k = BLOCK_TICKS + 5
    assert late.read(k * TICK_S, 5.0, 0.2).accel_mps2 == first[k].accel_mps2
    assert readings(DepthSensorModel(ideal=False, seed=8), 1.0) != first[:400]
