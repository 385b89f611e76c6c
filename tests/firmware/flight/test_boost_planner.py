"""The firmware flies the eet-boost planner when EET_PLANNER selects it, with EET_U3 / EET_BOOST_FRAC."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.control.design import optimal_cruise_thrust
from firmware_sim.model import PLANNERS
from tests.support.firmware_rig import Rig

INT32 = mavlink2.MAV_PARAM_TYPE_INT32
ACCEPTED = mavlink2.MAV_RESULT_ACCEPTED


def test_eet_planner_2_needs_a_boost_above_u2_then_boosts_and_arrives():
    config = FirmwareConfig()
    rig = Rig(config)
    boost = PLANNERS.index("eet-boost")
    rig.set_param("EET_PLANNER", boost, INT32)
    assert rig.ap.params.values["EET_PLANNER"] == 0  # refused: EET_U3 is below the paper's U2
    assert any("EET_U3 must exceed EET_U2" in t for t in rig.texts())
    u2 = optimal_cruise_thrust(config.vehicle, config.thrust, config.power).thrust_n
    rig.set_param("EET_U2", u2)
    rig.set_param("EET_PLANNER", boost, INT32)
    assert rig.ap.params.values["EET_PLANNER"] == boost
    assert rig.arm() == ACCEPTED and rig.set_mode("GUIDED") == ACCEPTED
    rig.run(0.5)
    rig.goal_global(2.0)
    planned = rig.events_of("plan")[-1]["plan"]
    assert planned["planner"] == "eet-boost"
    first = planned["segments"][0]
    assert first["kind"] == "boost"
    assert first["thrust_n"] == pytest.approx(config.planner.boost_n, rel=1e-6)
    assert rig.run_until(lambda r: r.events_of("arrival"), timeout_s=30.0)
    rig.run(2.0)
    assert abs(rig.z - 2.0) < 0.02
