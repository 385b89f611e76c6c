"""One class per flight mode, as ArduSub keeps one mode_*.cpp per mode; which of them control the depth."""

from firmware_sim.flight.flight_modes import DEPTH_CONTROLLED, FLIGHT_MODES, SUPPORTED
from firmware_sim.vehicle.modes import Mode


def test_each_flown_mode_is_its_own_class_naming_the_ardusub_source_it_follows():
    assert SUPPORTED == {Mode.MANUAL, Mode.STABILIZE, Mode.ACRO, Mode.ALT_HOLD, Mode.GUIDED, Mode.AUTO, Mode.SURFACE,
                         Mode.SURFTRAK}
    assert DEPTH_CONTROLLED == {Mode.ALT_HOLD, Mode.GUIDED, Mode.AUTO, Mode.SURFACE, Mode.SURFTRAK}
    assert len({type(f) for f in FLIGHT_MODES.values()}) == len(FLIGHT_MODES)
    for mode, flight_mode in FLIGHT_MODES.items():
        source = f"mode_{mode.name.lower().replace('_', '')}.cpp"
        assert type(flight_mode).__doc__.startswith(source), (mode, type(flight_mode).__doc__)
