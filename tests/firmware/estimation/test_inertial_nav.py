"""The complementary filter against its design: the gains are those of (s + 1/TC)^3, its responses to a pressure
step and to an accelerometer bias are the closed forms of that transfer function, it does not lag a ramp, and its
noise is the steady state of its own discrete equations."""

import math
import statistics

import numpy as np
import pytest

from firmware_sim.estimation.inertial_nav import MAX_FUSE_GAP_S, inertial_gains, inertial_update

TC = 1.0
W = 1.0 / TC
GAINS = inertial_gains(TC)
DT = 0.0025


def fly(seconds, depth_of_t, imu_of_t, start=(0.0, 0.0)):
    """The estimate (t, depth, velocity, correction) each tick, fusing a sample of depth_of_t every tick."""
    depth, velocity = start
    accel = correction = 0.0
    last = sample = 0.0
    out = []
    for k in range(1, round(seconds / DT) + 1):
        t = k * DT
        depth, velocity, accel, correction, last, sample = inertial_update(
            depth, velocity, accel, correction, last, sample, t, imu_of_t(t), depth_of_t(t), t, *GAINS)
        out.append((t, depth, velocity, correction))
    return out


def test_the_gains_place_three_poles_at_minus_one_over_tc():
    for tc in (0.5, 1.0, 5.0):
        assert np.allclose(np.poly([-1.0 / tc] * 3), [1.0, *inertial_gains(tc)])


def test_a_pressure_step_the_accelerometer_does_not_see_follows_one_minus_s3_over_s_plus_w_cubed():
    """Z/Z_baro = 1 - s^3/(s+w)^3: the step response is 1 - e^(-wt) (1 - 2wt + (wt)^2/2)."""
    h = 1.0
    for t, depth, *_ in fly(8.0 * TC, lambda t: h, lambda t: 0.0):
        closed = h * (1.0 - math.exp(-W * t) * (1.0 - 2.0 * W * t + (W * t) ** 2 / 2.0))
        assert depth == pytest.approx(closed, abs=0.01 * h)


def test_an_accelerometer_bias_dies_out_as_b_t2_exp_over_2_and_is_learnt():
    """Z/A = s/(s+w)^3, so for the bias b (a step b/s) the depth error is b t^2 e^(-wt) / 2, peaking at 2 b TC^2 e^-2
    at t = 2 TC; the velocity estimate is (s + k1) Z (z' = v + k1 e), b (t + w t^2) e^(-wt); the correction
    ends at -b."""
    b = 0.05
    run = fly(12.0 * TC, lambda t: 0.0, lambda t: b)
    for t, depth, velocity, _ in run:
        assert depth == pytest.approx(b * t * t * math.exp(-W * t) / 2.0, abs=0.01 * 2 * b * TC ** 2)
        assert velocity == pytest.approx(b * (t + W * t * t) * math.exp(-W * t), abs=0.01 * b * TC)
    assert max(d for _, d, _, _ in run) == pytest.approx(2.0 * b * TC ** 2 * math.exp(-2.0), rel=0.01)
    assert run[-1][3] == pytest.approx(-b, rel=0.01)


def test_the_docs_figure_a_002_bias_costs_at_most_54_mm_of_depth():
    """docs/sitl.md: the configured bias spread, 0.02 m/s^2, at TC 1 s costs 2 * 0.02 * e^-2 = 5.4 mm, at t = 2 s."""
    run = fly(12.0 * TC, lambda t: 0.0, lambda t: 0.02)
    t_peak, peak, _, _ = max(run, key=lambda row: row[1])
    assert round(peak * 1000.0, 1) == 5.4 and t_peak == pytest.approx(2.0 * TC, abs=0.05)


def test_a_ramp_both_sensors_see_is_followed_without_lag():
    """Complementary: a depth ramp at 1 m/s (zero acceleration) started from a wrong velocity leaves no error."""
    run = fly(15.0 * TC, lambda t: 1.0 * t, lambda t: 0.0, start=(0.0, 0.0))
    t, depth, velocity, correction = run[-1]
    assert depth == pytest.approx(t, abs=1e-4) and velocity == pytest.approx(1.0, abs=1e-4)
    assert abs(correction) < 1e-4
    accelerating = fly(15.0 * TC, lambda t: 0.1 * t * t, lambda t: 0.2, start=(0.0, 0.0))
    t, depth, velocity, _ = accelerating[-1]
    assert depth == pytest.approx(0.1 * t * t, abs=1e-3) and velocity == pytest.approx(0.2 * t, abs=1e-3)


def steady_covariance(sigma_z, sigma_a):
    """The steady state P = A P A' + Q of the filter's error, one tick fusing one sample: prediction F, gain K."""
    F = np.array([[1.0, DT, 0.5 * DT * DT], [0.0, 1.0, DT], [0.0, 0.0, 1.0]])
    K = DT * np.array(GAINS)
    A = (np.eye(3) - np.outer(K, [1.0, 0.0, 0.0])) @ F
    G_a = (np.eye(3) - np.outer(K, [1.0, 0.0, 0.0])) @ np.array([0.5 * DT * DT, DT, 0.0])
    Q = sigma_z ** 2 * np.outer(K, K) + sigma_a ** 2 * np.outer(G_a, G_a)
    vec = np.linalg.solve(np.eye(9) - np.kron(A, A), Q.reshape(-1))
    return vec.reshape(3, 3)


def test_the_estimates_noise_is_its_discrete_steady_state():
    sigma_z, sigma_a = 0.006, 0.02
    rng = np.random.default_rng(5)
    n = 400_000
    z_noise, a_noise = rng.standard_normal(n) * sigma_z, rng.standard_normal(n) * sigma_a
    depth = velocity = accel = correction = last = sample = 0.0
    depths, velocities = [], []
    for k in range(n):
        t = (k + 1) * DT
        depth, velocity, accel, correction, last, sample = inertial_update(
            depth, velocity, accel, correction, last, sample, t, float(a_noise[k]), float(z_noise[k]), t, *GAINS)
        if k > 20 * TC / DT:
            depths.append(depth)
            velocities.append(velocity)
    P = steady_covariance(sigma_z, sigma_a)
    assert statistics.pstdev(depths) == pytest.approx(math.sqrt(P[0, 0]), rel=0.1)
    assert statistics.pstdev(velocities) == pytest.approx(math.sqrt(P[1, 1]), rel=0.1)
    assert math.sqrt(P[0, 0]) < sigma_z / 2  # the design's point: the estimate is quieter than the sensor


def test_a_sample_is_fused_once_and_a_long_gap_corrects_as_the_longest_allowed():
    state = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    once = inertial_update(*state, 0.01, 0.0, 1.0, 0.005, *GAINS)
    assert once[0] == pytest.approx(GAINS.k1 * 0.005) and once[5] == 0.005
    held = inertial_update(*once, 0.02, 0.0, 1.0, 0.005, *GAINS)
    dead_reckoned = once[0] + (once[1] + 0.5 * once[3] * 0.01) * 0.01  # the bias correction alone accelerates it
    assert held[0] == pytest.approx(dead_reckoned, rel=1e-12) and held[5] == 0.005  # not fused again
    late = inertial_update(*state, 5.0, 0.0, 1.0, 5.0, *GAINS)
    assert late[0] == pytest.approx(GAINS.k1 * MAX_FUSE_GAP_S)

