"""One class per flight mode, as ArduSub keeps one mode_*.cpp per mode; which of them control the depth."""

from firmware_sim.vehicle.modes import DEPTH_CONTROLLED
from firmware_sim.flight.registry import MODE_CLASSES, flight_modes
from firmware_sim.vehicle.modes import Mode


def test_each_flown_mode_is_its_own_class_naming_the_ardusub_source_it_follows():
    assert set(MODE_CLASSES) == set(Mode)          # every ArduSub mode, CIRCLE, POSHOLD and MOTOR_DETECT among them
    assert DEPTH_CONTROLLED == {Mode.ALT_HOLD, Mode.GUIDED, Mode.AUTO, Mode.SURFACE, Mode.SURFTRAK, Mode.CIRCLE,
                                Mode.POSHOLD}
    modes = flight_modes()
    assert len({type(f) for f in modes.values()}) == len(modes) == len(MODE_CLASSES)
    assert all(f.mode == mode and f.controls_depth == (mode in DEPTH_CONTROLLED) for mode, f in modes.items())
    assert not set(map(id, modes.values())) & set(map(id, flight_modes().values()))  # each vehicle its own objects
    for mode, flight_mode in modes.items():
        source = f"mode_{mode.name.lower().replace('_', '')}.cpp"
        assert type(flight_mode).__doc__.startswith(source), (mode, type(flight_mode).__doc__)
