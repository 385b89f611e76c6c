"""The SITL loads its numerical kernels before its loop runs, so no first-call pause ever lands inside it."""

import pytest

CHECK = """
from uvsitl.config import load_config
from uvsitl.world.sensors import DepthSensorModel
from uvsitl.world.build import plant_from_config
from uvsitl.sitl.warm_up import warm_up
import firmware_sim.control.smc, firmware_sim.control.trajectory, firmware_sim.estimation.battery, uvsitl.world.plant, uvsitl.sitl.fast_loop

config = load_config()
ap = warm_up(config.firmware(1), DepthSensorModel.from_section(config["sensors"], 400),
             plant_from_config(config), spans=SPANS)
assert ap.active_plan is not None and ap.snapshot()["armed"] and ap.snapshot()["mode"] == "GUIDED"
loaded = [name for name, fn in (("integrate", uvsitl.world.plant.integrate), ("smc_law", firmware_sim.control.smc.smc_law),
                                ("drain", firmware_sim.estimation.battery.drain), ("fly_quiet", uvsitl.sitl.fast_loop.fly_quiet))
          if fn.loaded]
print(",".join(loaded))
"""


@pytest.mark.parametrize("spans", [False, True])
def test_warm_up_flies_a_planned_dive_and_leaves_the_loops_kernels_loaded(python, spans):
    """Unpaced (spans) the compiled span of uvsitl.sitl.fast_loop too; paced it is never loaded (nor paid for)."""
    out = python("-c", CHECK.replace("SPANS", str(spans)), timeout_s=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["integrate,smc_law,drain" + (",fly_quiet" if spans else "")], out.stdout
