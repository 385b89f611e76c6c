"""Configuration: every bad key, type or value is one clear error naming file, line and key."""

import pytest

from uvsitl.config import ConfigError, load_config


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
    ("vehicle:\n  A: -1\n", "c.yaml:2: 'vehicle.A' must be > 0"),
    ("thrust:\n  min: 10\n  max: 5\n", "thrust.min must be below thrust.max"),
    ("nonsense:\n  x: 1\n", "c.yaml:1: unknown section 'nonsense'"),
    ("vehicle: [1, 2\n", "not valid YAML"),
    ("controller:\n  switch: maybe\n", "'controller.switch' must be sat or sign"),
    ("vehicle:\n  A: .nan\n", "must be finite"),
    ("vehicle:\n  A: .inf\n", "must be finite"),
    ("environment:\n  bottom_depth: .nan\n", "must be finite"),
    ("environment:\n  bottom_depth: -.inf\n", "'environment.bottom_depth' must be > 0 m"),
    ("sensors:\n  ideal: 1\n", "c.yaml:2: 'sensors.ideal' must be bool"),
    ("sensors:\n  accel_noise_density: -0.001\n", "'sensors.accel_noise_density' must be >= 0"),
    ("autopilot:\n  inertial_nav_tc: 0\n", "'autopilot.inertial_nav_tc' must be in [0.05, 100] s"),
    ("rangefinder:\n  min_range: 40\n", "rangefinder.min_range must be below rangefinder.max_range"),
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


def test_file_then_overrides(tmp_path):
    cfg = load_config(write(tmp_path, "vehicle:\n  A: 70\n"), ["vehicle.C=40"])
    assert (cfg.vehicle().A, cfg.vehicle().C, cfg.vehicle().N) == (70.0, 40.0, 6.0)


def test_an_infinite_bottom_is_accepted_where_the_default_is_infinite(config):
    """The shipped default of environment.bottom_depth is .inf (no bottom): --set may restore it."""
    shallow = config.with_overrides(["environment.bottom_depth=20"])
    assert shallow.with_overrides(["environment.bottom_depth=.inf"])["environment"]["bottom_depth"] == float("inf")
