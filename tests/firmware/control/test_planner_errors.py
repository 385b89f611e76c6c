"""Infeasible or non-finite plans raise PlanError with a clear message, never a math error."""

import math
from dataclasses import replace

import pytest

from firmware_sim.control.planner import plan
from firmware_sim.errors import PlanError


@pytest.mark.parametrize("z0,v0,ze,fragment", [
    (0.0, 0.0, math.nan, "target depth must be a finite number"),
    (math.inf, 0.0, 5.0, "start depth must be a finite number"),
    (0.0, math.nan, 5.0, "start velocity must be a finite number"),
    (0.0, 0.0, 150.0, "outside [0, 100] m"),
    (0.0, 0.0, -1.0, "outside [0, 100] m"),
])
def test_bad_goals(config, z0, v0, ze, fragment):
    with pytest.raises(PlanError, match=fragment.replace("[", r"\[").replace("]", r"\]")):
        plan(z0, v0, ze, config.vehicle(), config.thrust(), config.planner())


def test_u2_not_above_buoyancy(config):
    with pytest.raises(PlanError, match="cannot descend"):
        plan(0.0, 0.0, 5.0, config.vehicle(), replace(config.thrust(), u2_n=6.0), config.planner())


def test_heavy_vehicle_cannot_float_up(config):
    with pytest.raises(PlanError, match="cannot ascend"):
        plan(5.0, 0.0, 1.0, replace(config.vehicle(), N=-2.0), config.thrust(), config.planner())


def test_unknown_planner(config):
    with pytest.raises(PlanError, match="unknown planner"):
        plan(0.0, 0.0, 5.0, config.vehicle(), config.thrust(), replace(config.planner(), kind="magic"))
