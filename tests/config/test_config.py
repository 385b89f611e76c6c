"""Configuration: every bad key, type or value is one clear error naming file, line and key."""

from importlib import resources

import pytest
import yaml

from firmware_sim.vehicle.params import param_specs
from gcs_tools import yaml_loader
from uvsitl.config import SHIPPED_LOADER, ConfigError, load_config
from uvsitl.config_rules import PARAM_KEYS


def write(tmp_path, text):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return path


def test_defaults_are_the_paper_tables(config):
    v, t, c = config.vehicle(), config.thrust(), config.controller()
    assert (v.A, v.C, v.N, v.dA, v.dC, v.dN, v.d) == (89.0, 52.0, 6.0, 17.8, 10.4, 0.0, 5.0)
    assert (t.u1_n, t.u2_n, t.min_n, t.max_n) == (0.0, 46.0, -79.8, 100.0)   # min: 2 T200s in reverse (paper -100)
    assert (c.lam, c.phi, c.eta, c.switch) == (5.0, 0.1, 0.001, "sat")
    assert config.planner().xi == 0.996


@pytest.mark.parametrize("text,fragment", [
    ("vehicle:\n  A: 80\n  Q: 1\n", "c.yaml:3: unknown key 'vehicle.Q'"),
    ("vehicle:\n  C: fast\n", "c.yaml:2: 'vehicle.C' must be float"),
    ("vehicle:\n  A: -1\n", "c.yaml:2: 'vehicle.A' must be in [0.1, 100000] kg (VEH_A), got -1.0"),
    ("thrust:\n  min: 10\n  max: 5\n", "c.yaml:2: 'thrust.min' must be in [-79.8261, 0] N (THR_MIN), got 10.0"),
    ("thrust:\n  min: 0\n  max: 0\n", "c.yaml:2: thrust.min must be below thrust.max"),
    ("nonsense:\n  x: 1\n", "c.yaml:1: unknown section 'nonsense'"),
    ("vehicle: [1, 2\n", "not valid YAML"),
    ("controller:\n  switch: maybe\n", "c.yaml:2: 'controller.switch' must be sat or sign (SMC_SWITCH), got 'maybe'"),
    ("controller:\n  kind: pid\n", "c.yaml:2: 'controller.kind' must be smc or ardusub, got 'pid'"),
    ("failsafe:\n  gcs_timeout: 500\n",
     "c.yaml:2: 'failsafe.gcs_timeout' must be in [0.1, 120] s (FS_GCS_TIMEOUT), got 500.0"),
    ("streams:\n  position: 2.5\n",
     "c.yaml:2: 'streams.position' must be a whole number in 0..400 Hz (SR0_POSITION), got 2.5"),
    ("sensors:\n  water_density: 1200\n",
     "c.yaml:2: 'sensors.water_density' must be in [900, 1100] kg/m^3 (BARO_SPEC_GRAV), got 1200.0"),
    ("vehicle:\n  A: .nan\n", "must be finite"),
    ("vehicle:\n  A: .inf\n", "must be finite"),
    ("environment:\n  bottom_depth: .nan\n", "must be finite"),
    ("environment:\n  bottom_depth: -.inf\n", "'environment.bottom_depth' must be > 0 m"),
    ("sensors:\n  ideal: 1\n", "c.yaml:2: 'sensors.ideal' must be bool"),
    ("sensors:\n  accel_noise_density: -0.001\n", "'sensors.accel_noise_density' must be >= 0"),
    ("autopilot:\n  inertial_nav_tc: 0\n", "'autopilot.inertial_nav_tc' must be in [0.05, 100] s"),
    ("rangefinder:\n  min_range: 40\n", "rangefinder.min_range must be below rangefinder.max_range"),
    ("vehicle:\n  A: 1" + "0" * 399 + "\n", "c.yaml:2: 'vehicle.A' must be finite, got 10000"),
    ("vehicle: &v\n  A: 80\nenvironment: *v\n", "c.yaml:1: not valid YAML (anchors and aliases"),
    ("energy:\n  thrusters: 11\n", "c.yaml:2: 'energy.thrusters' must be in [1, 10] (outputs 5..14), got 11"),
    ("energy:\n  thrusters: 0\n", "c.yaml:2: 'energy.thrusters' must be in [1, 10] (outputs 5..14), got 0"),
])
def test_bad_files(tmp_path, text, fragment):
    with pytest.raises(ConfigError) as err:
        load_config(write(tmp_path, text))
    assert fragment in str(err.value)
    assert "\n" not in str(err.value)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read config file"):
        load_config(tmp_path / "absent.yaml")


def test_overrides(config):
    assert config.with_overrides(["vehicle.A=100"]).vehicle().A == 100.0
    assert config.vehicle().A == 89.0  # the original is unchanged
    with pytest.raises(ConfigError, match="expected section.key=value"):
        config.with_overrides(["vehicleA=1"])
    with pytest.raises(ConfigError, match="unknown key 'vehicle.B'"):
        config.with_overrides(["vehicle.B=1"])
    with pytest.raises(ConfigError, match="'vehicle.A' must be finite, got 10000"):
        config.with_overrides(["vehicle.A=1" + "0" * 399])


def test_file_then_overrides(tmp_path):
    cfg = load_config(write(tmp_path, "vehicle:\n  A: 70\n"), ["vehicle.C=40"])
    assert (cfg.vehicle().A, cfg.vehicle().C, cfg.vehicle().N) == (70.0, 40.0, 6.0)


def test_an_infinite_bottom_is_accepted_where_the_default_is_infinite(config):
    """The shipped default of environment.bottom_depth is .inf (no bottom): --set may restore it."""
    shallow = config.with_overrides(["environment.bottom_depth=20"])
    assert shallow.with_overrides(["environment.bottom_depth=.inf"])["environment"]["bottom_depth"] == float("inf")


@pytest.mark.parametrize("section, key", list(PARAM_KEYS))
def test_a_key_that_is_a_parameters_default_is_held_to_that_parameters_limits(config, section, key):
    """The key's value is its parameter's default in the table the firmware gets, and a value one parameter unit
    beyond the parameter's limits (a name it does not have, for a key of names) is refused naming the key, the
    parameter and the value, or for a thrust bound, the thrusters' limit. The psc section's keys are the defaults
    of the table the firmware gets when ArduSub's depth controller flies (controller.kind ardusub)."""
    p = PARAM_KEYS[(section, key)]
    config = config.with_overrides(["controller.kind=ardusub"]) if section == "psc" else config
    spec = {s.name: s for s in param_specs(config.firmware())}[p.param]
    default = config[section][key]
    assert p.param_value(default) == spec.default
    if p.names:
        bad = "nonsense"
    else:
        bad = (spec.min - 1.0) / p.scale if p.scale > 0 else (spec.max + 1.0) / p.scale
        bad = int(bad) if isinstance(default, int) else bad
    with pytest.raises(ConfigError) as err:
        config.with_overrides([f"{section}.{key}={bad!r}"])
    message = str(err.value)
    assert message.startswith(f"--set {section}.{key}: ") and "\n" not in message
    assert (spec.physical and "thrusters'" in message) or (p.param in message and f"got {bad!r}" in message)


def test_ten_vertical_thrusters_each_have_their_output_and_a_bit_of_the_engine_fault_mask(tmp_path):
    config = load_config(write(tmp_path, "energy:\n  thrusters: 10\n"))
    specs = {spec.name: spec for spec in param_specs(config.firmware())}
    assert specs["SIM_ENGINE_FAIL"].max == 2**10 - 1
    assert [n for n in range(5, 15) if specs[f"SERVO{n}_FUNCTION"].default == 33 + n - 1] == list(range(5, 15))


def test_the_shipped_files_read_by_libyaml_give_what_the_project_loader_gives():
    """The defaults are read with libyaml's parser for speed; a user's file goes through gcs_tools.yaml_loader."""
    for f in resources.files("uvsitl.defaults").iterdir():
        if f.name.endswith(".yaml"):
            text = f.read_text(encoding="utf-8")
            fast, project = yaml.load(text, Loader=SHIPPED_LOADER), yaml_loader.load(text)
            assert repr(fast) == repr(project), f.name
