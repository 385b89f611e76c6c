"""The water around the plant: the wave spectrum and its heave decaying with depth, the steady
current, and the seafloor the vehicle rests on."""

import math

import numpy as np
import pytest

from firmware_sim.control.energy import GRAVITY
from uvsitl.config import ConfigError, load_config
from uvsitl.world.plant import PLANT, PlantParams, acceleration, integrate
from uvsitl.world.build import plant_from_config
from uvsitl.world.waves import heave_water, jonswap_m2s, significant_height_m, wave_components

DT = 1e-3


@pytest.mark.parametrize("gamma, tolerance", [(1.0, 0.005), (3.3, 0.02)])
def test_the_components_carry_the_significant_height_of_their_spectrum(gamma, tolerance):
    for hs_m, tp_s in ((0.5, 5.0), (2.0, 8.0), (4.0, 12.0)):
        components = wave_components(hs_m, tp_s, gamma, 200, seed=1)
        assert significant_height_m(components) == pytest.approx(hs_m, rel=tolerance)


def test_the_spectrum_peaks_at_the_peak_period_and_gamma_sharpens_it():
    omega = np.linspace(0.2, 3.0, 20001)
    for gamma in (1.0, 3.3):
        peak = omega[np.argmax(jonswap_m2s(omega, 2.0, 8.0, gamma))]
        assert peak == pytest.approx(2.0 * math.pi / 8.0, rel=1e-3)
    wp = 2.0 * math.pi / 8.0
    assert jonswap_m2s(np.array([wp]), 2.0, 8.0, 3.3)[0] > 2.0 * jonswap_m2s(np.array([wp]), 2.0, 8.0, 1.0)[0]


def test_components_obey_deep_water_dispersion_and_their_seed():
    components = wave_components(1.0, 8.0, 3.3, 32, seed=7)
    assert np.allclose(components[:, 2], components[:, 1] ** 2 / GRAVITY)
    assert np.array_equal(components, wave_components(1.0, 8.0, 3.3, 32, seed=7))
    assert not np.array_equal(components[:, 3], wave_components(1.0, 8.0, 3.3, 32, seed=8)[:, 3])
    assert wave_components(0.0, 8.0, 1.0, 32, seed=7).shape == (0, 4)


def test_one_components_heave_force_decays_as_exp_minus_k_z():
    amplitude, omega, phase = 0.4, 1.2, 0.3
    k = omega ** 2 / GRAVITY
    calm = PlantParams()
    wavy = PlantParams(waves=np.array([[amplitude, omega, k, phase]]))
    t_crest = (2.0 * math.pi - phase) / omega  # cos = 1, sin = 0: the water at rest, at its largest acceleration
    for z in (0.0, 1.0, 3.0, 10.0):
        w, a = heave_water(t_crest, z, wavy.row, PLANT.size)
        assert w == pytest.approx(0.0, abs=1e-12) and a == pytest.approx(amplitude * omega ** 2 * math.exp(-k * z))
        extra_n = (acceleration(t_crest, z, 0.0, 0.0, wavy.row) - acceleration(t_crest, z, 0.0, 0.0, calm.row)) * calm.A
        assert extra_n == pytest.approx(calm.A * amplitude * omega ** 2 * math.exp(-k * z))  # Morison's inertia


def test_the_wave_drag_acts_on_the_velocity_relative_to_the_water():
    amplitude, omega = 0.4, 1.2
    k = omega ** 2 / GRAVITY
    still = PlantParams(N=0.0, waves=np.array([[amplitude, omega, k, 0.0]]))  # no force but the water's
    t = math.pi / (2.0 * omega)  # sin = 1: the water moving down at its fastest, not accelerating
    w = amplitude * omega * math.exp(-k * 2.0)
    assert acceleration(t, 2.0, w, 0.0, still.row) == pytest.approx(0.0, abs=1e-12)  # moving with the water: no drag
    assert acceleration(t, 2.0, 0.0, 0.0, still.row) > 0.0  # at rest in it: dragged down


def test_a_wavy_sea_moves_a_vehicle_less_the_deeper_it_is():
    components = wave_components(2.0, 8.0, 1.0, 32, seed=0)
    p = PlantParams(N=0.0, waves=components)
    spread = []
    for depth in (2.0, 6.0, 15.0):
        z, x, depths = depth, p.start_state(), []
        v = 0.0
        for i in range(300):
            z, v, _ = integrate(i * 0.1, z, v, 0.0, DT, 100, p.row, x)
            depths.append(z)
        spread.append(np.ptp(depths))
    assert spread[0] > spread[1] > spread[2] > 0.0


def test_a_vehicle_rests_on_the_seafloor_under_full_down_thrust():
    for plant in (PlantParams(bottom_m=5.0, thrust_max_n=100.0),
                  plant_from_config(load_config(overrides=["environment.bottom_depth=5.0"]), ideal_thrusters=False)):
        x = plant.start_state()
        z, v, acc = integrate(0.0, 4.0, 0.0, 100.0, DT, 5000, plant.row, x)
        assert (z, v, acc) == (5.0, 0.0, 0.0)
        z, v, _ = integrate(5.0, z, v, 0.0, DT, 2000, plant.row, x)  # thrust off: it floats up (N > 0)
        assert z < 5.0 and v < 0.0


def test_the_environments_current_is_the_plants_steady_force(config):
    plant = plant_from_config(load_config(overrides=["environment.current_n=20.0"]))
    assert plant.current_n == 20.0 and plant_from_config(config).current_n == 0.0
    _, v, _ = integrate(0.0, 1.0, 0.0, 0.0, DT, 30000, plant.row, plant.start_state())
    assert v == pytest.approx(math.sqrt((20.0 - plant.N) / plant.C), rel=1e-6)  # sinking at the drag's balance


def test_the_default_environment_is_calm_and_leaves_the_row_as_it_was(config):
    assert plant_from_config(config).row.size == PLANT.size  # no waves: the kernels' calm path
    wavy = plant_from_config(load_config(overrides=["environment.wave_height_m=1.5", "environment.wave_gamma=3.3"]))
    assert significant_height_m(wavy.waves) == pytest.approx(1.5, rel=0.02)
    assert PlantParams.from_row(wavy.row).row.tobytes() == wavy.row.tobytes()


@pytest.mark.parametrize("setting", ["environment.wave_height_m=-1", "environment.wave_gamma=0.5",
                                     "environment.wave_components=0", "battery.charge=1.5",
                                     "thrusters.spin_up_s=-0.1", "environment.bottom_depth=0"])
def test_non_physical_environment_and_thruster_settings_are_refused(setting):
    with pytest.raises(ConfigError, match=setting.split("=")[0].split(".")[1]):
        load_config(overrides=[setting])
