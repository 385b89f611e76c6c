"""`uvsitl design`'s check of Table 1's bounds against the mismatch between the firmware's model and the plant:
a table, and a WARNING naming each bound that is smaller than what it must cover."""

import json
import math

import numpy as np
import pytest

from firmware_sim.control.design import PlantMismatch, bound_checks, sag_thrust_factor
from firmware_sim.control.energy import GRAVITY
from firmware_sim.model import VehicleModel
from uvsitl.world.waves import significant_heave_force_n, wave_components


def test_battery_sag_follows_the_t200_tables():
    """T ~ V^x through Blue Robotics' 12 V and 16 V maxima; a 4S pack ends at 13.2 V."""
    x = sag_thrust_factor("t200_16v", 4)
    assert x == pytest.approx((13.2 / 16.0) ** 1.2066, rel=1e-3) and x == pytest.approx(0.793, abs=1e-3)
    assert sag_thrust_factor("t200_12v", 4) == 1.0          # 13.2 V is above the table's 12 V
    assert sag_thrust_factor("power_law", 4) == 1.0


def test_each_bound_is_checked_against_its_own_mismatch():
    checks = bound_checks(VehicleModel(), PlantMismatch(a=0.25, buoyancy_change_n=3.0, disturbance_n=4.0,
                                                        current_n=-1.5, wave_force_n=0.5, thrust_factor=0.9), 50.0)
    by_bound = {c.bound: c for c in checks}
    assert by_bound["dA"].mismatch == 0.25 * 89.0 and not by_bound["dA"].covered     # 22.25 > 17.8
    assert by_bound["dC"].mismatch == 0.25 * 52.0 and not by_bound["dC"].covered     # 13 > 10.4
    assert by_bound["dN"].mismatch == 3.0 and not by_bound["dN"].covered
    assert by_bound["d"].mismatch == pytest.approx(4.0 + 1.5 + 0.5 + 0.1 * 50.0) and not by_bound["d"].covered
    assert all(c.covered for c in bound_checks(VehicleModel(), PlantMismatch(), 50.0))


def test_the_significant_heave_force_is_twice_its_standard_deviation_and_decays_as_exp_minus_kz():
    """One component a, w: F = A a w^2 e^(-k z) in amplitude, standard deviation F / sqrt 2, so 2 sigma = sqrt 2 F."""
    a, w = 0.5, 1.2
    one = np.array([[a, w, w * w / GRAVITY, 0.0]])
    force = 89.0 * a * w * w * math.exp(-(w * w / GRAVITY) * 12.0)
    assert significant_heave_force_n(one, 12.0, 89.0) == pytest.approx(math.sqrt(2.0) * force)
    chop = wave_components(0.25, 3.0, 1.0, 32, 1)           # the harbour's: gone at the 12 m hold
    assert significant_heave_force_n(chop, 12.0, 89.0) < 0.01 * significant_heave_force_n(chop, 0.0, 89.0)


@pytest.fixture
def checks_of(uvsitl):
    """`uvsitl design --target 10 --json` (with args): its bound checks by name, and its stderr."""
    def run(*args: str) -> tuple[dict, str]:
        out = uvsitl("design", "--target", "10", "--json", *args)
        assert out.returncode == 0, out.stderr
        return {c["bound"]: c for c in json.loads(out.stdout)["bound_checks"]}, out.stderr

    return run


def test_a_too_small_bound_is_flagged_in_the_json_and_warned_on_stderr(checks_of):
    checks, stderr = checks_of("--vehicle", "bluerov2-heavy", "--set", "payload.weight=5")
    assert (checks["dN"]["value"], checks["dN"]["mismatch"], checks["dN"]["covered"]) == (3.3, 5.0, False)
    assert checks["d"]["covered"]
    assert stderr.splitlines() == [line for line in stderr.splitlines() if line.startswith("WARNING: dN")]
    assert stderr.startswith("WARNING: dN = 3.3 N is smaller than the 5.00 N of payload.weight")


def test_battery_sag_counts_only_when_the_plant_models_it(checks_of):
    """The SITL's T200s sag with the battery (thrusters.ideal false, the default); ideal thrusters do not."""
    sagging, _ = checks_of()
    ideal, stderr = checks_of("--set", "thrusters.ideal=true")
    assert sagging["d"]["mismatch"] > 10.0 and "empty battery" in sagging["d"]["source"]
    assert ideal["d"]["mismatch"] == 0.0 and ideal["d"]["covered"] and "no battery sag" in ideal["d"]["source"]
    assert "WARNING" not in stderr


def test_each_environment_adds_its_gusts_current_and_waves_to_d(checks_of):
    """d's mismatch is the gusts plus |current| plus the waves' significant heave force at the hold (10 m)."""
    ideal = ("--set", "thrusters.ideal=true")
    for name, gusts, current, hs, tp, gamma, seed in (("pool", 0.0, 0.0, 0.0, 8.0, 1.0, 0),
                                                      ("harbour", 2.0, 1.0, 0.25, 3.0, 1.0, 1),
                                                      ("open-sea", 5.0, 2.0, 2.0, 8.0, 3.3, 2),
                                                      ("storm", 10.0, 5.0, 6.0, 11.0, 1.8, 3)):
        checks, stderr = checks_of("--environment", name, *ideal)
        waves = significant_heave_force_n(wave_components(hs, tp, gamma, 32, seed), 3.0 if name == "pool" else 10.0,
                                          89.0)
        assert checks["d"]["mismatch"] == pytest.approx(gusts + current + waves), name
        assert checks["d"]["covered"] == (gusts + current + waves <= 5.0), name
        assert ("WARNING: d = 5 N" in stderr) == (not checks["d"]["covered"]), name
