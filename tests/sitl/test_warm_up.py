"""The SITL loads its numerical kernels before its loop runs, so no first-call pause ever lands inside it."""

import pytest

CHECK = """
from uvsitl.config import load_config
from uvsitl.world.sensors import DepthSensorModel
from uvsitl.world.build import plant_from_config
from uvsitl.sitl.warm_up import warm_up
import firmware_sim.control.smc, firmware_sim.control.trajectory, firmware_sim.estimation.battery, uvsitl.world.plant, uvsitl.sitl.fast_loop

for vehicle in ("paper", "bluerov2-heavy"):     # with a position source and without: ALT_HOLD's depth goal either way
    config = load_config(vehicle=vehicle)
    ap = warm_up(config.firmware(1), DepthSensorModel.from_section(config["sensors"], 400),
                 plant_from_config(config), spans=SPANS)
    assert ap.active_plan is not None and ap.snapshot()["armed"] and ap.snapshot()["mode"] == "ALT_HOLD"
    assert ap.snapshot()["target_depth_m"] == min(1.0, config["planner"]["max_depth"] / 2.0)
loaded = [name for name, fn in (("integrate", uvsitl.world.plant.integrate), ("smc_law", firmware_sim.control.smc.smc_law),
                                ("drain", firmware_sim.estimation.battery.drain), ("fly_quiet", uvsitl.sitl.fast_loop.fly_quiet))
          if fn.loaded]
print(",".join(loaded))
"""


@pytest.mark.parametrize("spans", [False, True])
def test_warm_up_flies_a_planned_dive_and_leaves_the_loops_kernels_loaded(python, spans):
    """Unpaced (spans) the compiled span of uvsitl.sitl.fast_loop too; paced it is never loaded (nor paid for). The
    throwaway dive is ALT_HOLD's, which needs no position: a vehicle without one (the BlueROV2 Heavy) warms up too."""
    out = python("-c", CHECK.replace("SPANS", str(spans)), timeout_s=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["integrate,smc_law,drain" + (",fly_quiet" if spans else "")], out.stdout
