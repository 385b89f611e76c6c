"""ArduSub's SITL depth against the source it stands for: the SITL's noise within its bound and its depth in whole
centimetres, readings ten times a second, the ground pressure re-zeroed at the surface whenever ArduSub reads above
it (so it ratchets to the lowest reading), a hold read that much deep, and the compiled kernel equal to its Python."""

import numpy as np
import pytest

from firmware_sim.control.energy import GRAVITY
from firmware_sim.estimation.ardusub_depth import (ESTIMATE, FIRMWARE_PA_PER_M, READ_S, SITL_SEA_DENSITY_KGM3,
                                                   ArduSubDepth, estimate_step, sitl_depth_m, start_estimate,
                                                   uniform_noise)
from firmware_sim.jit import plain_python

LOOP_S = 0.0025  # ArduSub's 400 Hz loop


def fly(settings: ArduSubDepth, depth_of_t, seconds: float, x: np.ndarray | None = None):
    """(time, estimate depth, reading, ground pressure) each loop of a vehicle at depth_of_t (no acceleration)."""
    row = settings.row()
    x = start_estimate(0.0, depth_of_t(0.0), 0.0, settings) if x is None else x
    out = []
    for k in range(round(seconds / LOOP_S)):
        t = k * LOOP_S
        depth, _ = estimate_step(t, depth_of_t(t), 0.0, row, x)
        out.append((t, depth, x[ESTIMATE.reading_m], x[ESTIMATE.ground_pa]))
    return np.array(out)


def test_the_noise_is_uniform_within_its_bound_and_repeats_from_its_seed():
    draws, rng = [], 1.0
    for _ in range(20000):
        u, rng = uniform_noise(rng)
        draws.append(u)
    assert -1.0 <= min(draws) < -0.99 and 0.99 < max(draws) < 1.0
    assert np.mean(draws) == pytest.approx(0.0, abs=0.02) and np.std(draws) == pytest.approx(1 / np.sqrt(3), rel=0.02)
    assert uniform_noise(1.0) == uniform_noise(1.0) != uniform_noise(2.0)


def test_the_sitl_takes_its_depth_in_whole_centimetres_towards_the_surface():
    assert [sitl_depth_m(z) for z in (12.0079, 0.0049, -0.0049, -0.013)] == pytest.approx([12.0, 0.0, 0.0, -0.01])


def test_at_the_surface_the_ground_pressure_ratchets_to_the_lowest_reading_and_a_hold_reads_that_deep():
    settings = ArduSubDepth(noise_m=0.02)
    untouched = start_estimate(0.0, 0.0, 0.0, settings)
    untouched[ESTIMATE.ground_pa] = 0.0  # calibrated on the truth: the ratchet has all to do
    surface = fly(settings, lambda t: 0.0, 60.0, untouched)
    ground_m = surface[:, 3] / (SITL_SEA_DENSITY_KGM3 * GRAVITY)
    assert np.all(np.diff(ground_m) <= 0.0)  # only ever lower
    assert -0.02 <= ground_m[-1] < -0.019  # the noise's lower bound, after 600 readings
    held = fly(settings, lambda t: 12.0, 60.0)
    scale = SITL_SEA_DENSITY_KGM3 * GRAVITY / (FIRMWARE_PA_PER_M * settings.spec_grav)
    assert np.mean(held[:, 1]) == pytest.approx(scale * (12.0 + 0.02), abs=0.002)  # ~2.8 cm deep of the truth


def test_readings_come_ten_times_a_second_and_the_estimate_smooths_their_noise():
    held = fly(ArduSubDepth(noise_m=0.02), lambda t: 5.0, 30.0)
    changes = held[1:, 0][np.diff(held[:, 2]) != 0.0]
    assert np.diff(changes).min() == pytest.approx(READ_S, abs=LOOP_S)
    late = held[held[:, 0] > 10.0]
    assert np.std(late[:, 1]) < 0.5 * np.std(late[:, 2])


def test_the_compiled_kernel_is_its_python():
    settings, depth = ArduSubDepth(noise_m=0.02, tc_s=1.5, seed=7), lambda t: 3.0 + 0.2 * np.sin(2.0 * t)
    compiled = fly(settings, depth, 5.0)
    with plain_python():
        plain = fly(settings, depth, 5.0)
    assert np.array_equal(compiled, plain)


def test_the_estimate_leads_a_steady_descent_by_the_height_delay_and_not_a_hold():
    """EKF3 fuses a reading against its state height_delay_s before the read, the SITL's barometer has no delay: at a
    steady rate the estimate reads that much of the travel deeper (to within a 400 Hz tick), at rest no deeper."""
    rate = 1.3

    def late(delay_s: float, depth_of_t) -> np.ndarray:
        flown = fly(ArduSubDepth(noise_m=0.0, height_delay_s=delay_s), depth_of_t, 30.0)
        return flown[flown[:, 0] > 25.0, 1]

    descent = lambda t: 2.0 + rate * t
    lead = late(0.045, descent) - late(0.0, descent)
    assert np.mean(lead) == pytest.approx(rate * 0.045, abs=rate * LOOP_S)
    assert np.mean(late(0.045, lambda t: 5.0) - late(0.0, lambda t: 5.0)) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("delay_s", [-0.01, READ_S])
def test_a_height_delay_outside_a_reading_period_is_refused(delay_s):
    with pytest.raises(ValueError, match="height_delay_s"):
        ArduSubDepth(height_delay_s=delay_s)
