"""Fixtures of the control tests: the eet-boost planner's setting."""

from dataclasses import replace

import pytest

from firmware_sim.control.design import optimal_cruise_thrust


@pytest.fixture(scope="session")
def boost_setup(config):
    """Vehicle, thrust at the energy-optimal U2, power, and the configured planner as eet-boost."""
    vehicle, power = config.vehicle(), config.power()
    thrust = replace(config.thrust(), u2_n=optimal_cruise_thrust(vehicle, config.thrust(), power).thrust_n)
    return vehicle, thrust, power, replace(config.planner(), kind="eet-boost")
