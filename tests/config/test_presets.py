"""The shipped vehicle and environment presets: each loads and validates, overlays before --config and --set,
is listed by `uvsitl presets`, and an unknown name is one error listing the known ones."""

import pytest

from tests.support.ground_station import ALT_HOLD, GUIDED, Gcs, mavlink2
from tests.support.paths import ROOT
from uvsitl.config import ConfigError, load_config, presets

VEHICLES, ENVIRONMENTS = presets("vehicle"), presets("environment")


def test_the_named_presets_are_shipped_with_a_description():
    assert {"paper", "bluerov2-heavy"} <= set(VEHICLES)
    assert {"pool", "harbour", "open-sea", "storm"} <= set(ENVIRONMENTS)
    assert all(VEHICLES.values()) and all(ENVIRONMENTS.values())


@pytest.mark.parametrize("vehicle", [None, *VEHICLES])
@pytest.mark.parametrize("environment", [None, *ENVIRONMENTS])
def test_every_combination_loads_and_validates(vehicle, environment):
    config = load_config(vehicle=vehicle, environment=environment)
    assert config.vehicle().A > 0 and config.thrust().min_n < config.thrust().max_n


def test_paper_is_the_default():
    assert load_config(vehicle="paper").data == load_config().data


def test_environments_set_only_the_water():
    """An environment preset leaves the vehicle, its controller and the SITL alone."""
    default = load_config().data
    for name in ENVIRONMENTS:
        changed = {s for s, values in load_config(environment=name).data.items() if values != default[s]}
        assert changed <= {"sensors", "environment", "uncertainty"}, name


def test_bluerov2_heavy_is_von_benzon_with_four_thrusters():
    config = load_config(vehicle="bluerov2-heavy")
    v = config.vehicle()
    assert (v.A, v.N) == (pytest.approx(13.5 + 18.68), pytest.approx(1000 * 9.80665 * 0.0134 - 13.5 * 9.80665, abs=0.01))
    assert v.C == pytest.approx(190.0 + 33.0 / 0.5)      # linear drag folded in at the 0.5 m/s cruise
    assert config["energy"]["thrusters"] == 4
    assert config.thrust().u2_n == pytest.approx(v.N + v.C * 0.5 ** 2, abs=0.05)


def test_order_presets_then_file_then_set(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("vehicle:\n  C: 200.0\n")
    config = load_config(path, ["vehicle.N=1.5"], vehicle="bluerov2-heavy", environment="pool")
    v = config.vehicle()
    assert (v.A, v.C, v.N) == (32.18, 200.0, 1.5)
    assert config["environment"]["bottom_depth"] == 3.0


def test_error_names_the_file_and_line_that_last_set_the_key(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("thrust:\n  U2: 300.0\n")
    with pytest.raises(ConfigError, match=r"c.yaml:2: thrust.U2 must lie within"):
        load_config(path, vehicle="bluerov2-heavy")
    path.write_text("thrust:\n  max: 50.0\n")            # the preset's U2 63 N is now beyond max
    lines = (ROOT / "config/vehicles/bluerov2-heavy.yaml").read_text().splitlines()
    line = next(n for n, text in enumerate(lines, 1) if text.strip().startswith("U2:"))
    with pytest.raises(ConfigError, match=rf"vehicles/bluerov2-heavy.yaml:{line}: thrust.U2 must lie within"):
        load_config(path, vehicle="bluerov2-heavy")


def test_unknown_preset_lists_the_known_ones():
    with pytest.raises(ConfigError) as err:
        load_config(vehicle="nautilus")
    assert str(err.value) == ("--vehicle nautilus: unknown vehicle preset (known: "
                              + ", ".join(VEHICLES) + "; `uvsitl presets`)")


def test_presets_command_lists_each_with_its_description(uvsitl):
    out = uvsitl("presets")
    assert out.returncode == 0, out.stderr
    for name, description in (*VEHICLES.items(), *ENVIRONMENTS.items()):
        assert any(line.split(None, 1) == [name, description] for line in out.stdout.splitlines()), name


def test_cli_takes_presets_and_refuses_an_unknown_one(uvsitl):
    out = uvsitl("plan", "--target", "5", "--vehicle", "bluerov2-heavy", "--environment", "harbour", "--json")
    assert out.returncode == 0, out.stderr
    out = uvsitl("simulate", "--target", "1", "--environment", "atlantis")
    assert out.returncode == 2
    assert out.stderr.strip() == ("uvsitl: error: --environment atlantis: unknown environment preset (known: "
                                  + ", ".join(ENVIRONMENTS) + "; `uvsitl presets`)")


def test_uvsitl_run_flies_the_bluerov2_heavy_in_the_pool_on_its_depth_alone(running):
    """The BlueROV2 Heavy preset has no position source (a BlueROV2 under water has no GPS): no lat/lon, GUIDED
    refused as ArduSub refuses it without a position, and ALT_HOLD flies a ground station's depth target."""
    with running("--vehicle", "bluerov2-heavy", "--environment", "pool", speedup=20) as sitl, Gcs(sitl) as gcs:
        gcs.patient()
        assert gcs.read_param("FRAME_CONFIG") == 2  # 4 vertical T200s
        here = gcs.wait("GLOBAL_POSITION_INT")
        assert (here.lat, here.lon) == (0, 0) and gcs.wait("GPS_RAW_INT").fix_type == mavlink2.GPS_FIX_TYPE_NO_GPS
        gcs.arm()
        ack = gcs.command(mavlink2.MAV_CMD_DO_SET_MODE, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED)
        assert ack.result == mavlink2.MAV_RESULT_FAILED
        gcs.wait_text(lambda text: text == "Mode change failed: GUIDED requires position")
        gcs.set_mode(ALT_HOLD)
        gcs.send(mavlink2.MAVLink_set_position_target_global_int_message(     # the depth alone, as ALT_HOLD takes it
            0, gcs.target, 1, mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 0b0000_1111_1111_1011, 0, 0, -2.0, 0, 0, 0,
            0, 0, 0, 0, 0))
        gcs.wait_text(lambda text: text.startswith("Arrived at 2.0"), timeout=30)
