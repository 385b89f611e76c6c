"""A stored parameter set is restored as a whole: values that depend on each other come back
together whatever their order in the file, and a set that is invalid as a whole falls back by name."""

import itertools
import json

import pytest

from firmware_sim.vehicle.config import FirmwareConfig
from firmware_sim.model import ThrustConfig
from firmware_sim.vehicle.params import CROSS_CHECKS, ParamTable, param_specs
from tests.support.ground_station import Gcs

# Bounds inside the thrusters' limits with room on both sides, so every pair of a cross-check can be moved.
CONFIG = FirmwareConfig(thrust=ThrustConfig(u1_n=0.0, u2_n=46.0, min_n=-20.0, max_n=60.0))

# Sets valid as a whole where at least one order of setting them one by one is refused; keyed by the
# cross-checked pair each one moves.
DEPENDENT_SETS = {
    ("THR_MAX", "EET_U2"): {"THR_MAX": 40.0, "EET_U2": 30.0},
    ("THR_MIN", "EET_U1"): {"THR_MIN": -40.0, "EET_U1": -30.0},
    ("THR_MIN", "THR_MAX"): {"THR_MIN": -15.0, "THR_MAX": 8.0, "EET_U2": 7.0},
    ("EET_U2", "VEH_N"): {"VEH_N": 50.0, "EET_U2": 55.0},
    ("EET_U1", "VEH_N"): {"VEH_N": 20.0, "EET_U1": 15.0},
    ("EET_PLANNER", "EET_U2"): {"EET_U2": 11.71, "EET_PLANNER": 2},
    ("EET_PLANNER", "EET_U3"): {"EET_U3": 50.0, "EET_PLANNER": 2},
    ("EET_U3", "EET_U2"): {"EET_PLANNER": 2, "EET_U2": 10.0, "EET_U3": 15.0},
    ("EET_U3", "THR_MAX"): {"EET_PLANNER": 2, "EET_U3": 58.0, "THR_MAX": 59.0, "EET_U2": 57.0},
}


def table() -> ParamTable:
    return ParamTable(param_specs(CONFIG))


def one_by_one_refused(values: dict) -> bool:
    """True if some order of PARAM_SETs from the defaults refuses one of the values."""
    for order in itertools.permutations(values):
        t = table()
        for name in order:
            if t.problem(name, values[name]) is not None:
                return True
            t.set(name, values[name])
    return False


def test_every_cross_checked_pair_has_a_set_here():
    pairs = {frozenset(p) for p in DEPENDENT_SETS}
    for check in CROSS_CHECKS:
        assert any(pair <= set(check.names) for pair in pairs), check.message


@pytest.mark.parametrize("pair", DEPENDENT_SETS, ids="-".join)
def test_a_dependent_set_restores_in_every_order(pair):
    values = DEPENDENT_SETS[pair]
    assert one_by_one_refused(values)          # the set really depends on its order one value at a time
    for order in itertools.permutations(values):
        t = table()
        assert t.restore({name: values[name] for name in order}) == []
        assert {name: t.values[name] for name in values} == values


def test_a_set_invalid_as_a_whole_falls_back_by_name_and_keeps_the_rest():
    t = table()
    defaults = dict(t.values)
    problems = t.restore({"EET_U3": 10.0, "EET_PLANNER": 2, "SMC_LAMBDA": 4.0, "VEH_A": -5.0})
    assert t.values["SMC_LAMBDA"] == 4.0
    assert t.values["EET_PLANNER"] == defaults["EET_PLANNER"] and t.values["EET_U3"] == defaults["EET_U3"]
    assert t.values["VEH_A"] == defaults["VEH_A"]
    assert any(p.startswith("EET_PLANNER,EET_U3 at defaults") and "EET_U3 must exceed EET_U2" in p for p in problems)
    assert any(p.startswith("VEH_A:") for p in problems)


def test_unknown_names_are_one_problem_however_many_and_the_known_ones_are_restored():
    t = table()
    unknown = {f"NOPE_{i}": 1.0 for i in range(10_000)}
    problems = t.restore({**unknown, "SMC_LAMBDA": 4.0, "VEH_A": -5.0})
    assert problems[0] == f"{len(unknown)} unknown parameters: NOPE_0, NOPE_1, NOPE_2, ..." and len(problems) == 2
    assert problems[1].startswith("VEH_A:") and t.values["SMC_LAMBDA"] == 4.0
    assert table().restore({"NOPE": 1.0}) == ["Unknown parameter NOPE"]


def test_the_readme_boost_recipe_survives_a_restart_of_the_real_sitl(running, tmp_path):
    path = tmp_path / "sub.json"
    with running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert gcs.set_param("EET_U2", 11.71) == pytest.approx(11.71)
        assert gcs.set_param("EET_PLANNER", 2) == 2
    assert json.loads(path.read_text())["params"] == {"EET_PLANNER": 2.0, "EET_U2": pytest.approx(11.71)}
    with running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert read_param(gcs, "EET_PLANNER") == 2 and read_param(gcs, "EET_U2") == pytest.approx(11.71)


def test_an_invalid_stored_set_is_reported_by_name_and_the_file_is_not_rewritten(running, tmp_path):
    path = tmp_path / "sub.json"
    path.write_text(json.dumps({"format": "uvsitl-params", "version": 1, "mission": [],
                                "params": {"EET_PLANNER": 2, "EET_U3": 10.0, "SMC_LAMBDA": 4.0}}))
    before = path.read_bytes()
    with running("--params-file", str(path)) as sitl, Gcs(sitl) as gcs:
        assert read_param(gcs, "SMC_LAMBDA") == 4.0 and read_param(gcs, "EET_PLANNER") == 0
    assert any("EET_PLANNER,EET_U3 at defaults" in line for line in sitl.output)
    assert path.read_bytes() == before


def read_param(gcs: Gcs, name: str) -> float:
    gcs.conn.mav.param_request_read_send(1, 1, name.encode(), -1)
    return gcs.wait("PARAM_VALUE", lambda m: m.param_id == name).param_value
