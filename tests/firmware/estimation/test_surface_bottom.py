"""ArduSub's surface and bottom detector as SURFTRAK reads it (surface_bottom_detector.cpp)."""

from firmware_sim.estimation.surface_bottom import Contact, detect

MAX_N = 20.0
SURFACE_M = 0.1


def test_the_surface_is_shallower_than_surface_depth_and_left_only_5_cm_deeper():
    at = detect(Contact(), 0.0, 0.09, 0.0, 0.0, MAX_N, SURFACE_M)
    assert at.at_surface and not at.at_bottom
    assert detect(at, 0.1, 0.14, 0.0, 0.0, MAX_N, SURFACE_M).at_surface        # within the 5 cm buffer
    assert not detect(at, 0.1, 0.16, 0.0, 0.0, MAX_N, SURFACE_M).at_surface
    assert not detect(Contact(), 0.0, 0.14, 0.0, 0.0, MAX_N, SURFACE_M).at_surface


def test_the_bottom_is_full_downward_thrust_on_a_stationary_vehicle_for_a_second():
    c = Contact()
    for k in range(11):   # 1.0 s at 10 Hz
        c = detect(c, k * 0.1, 20.0, 0.01, MAX_N, MAX_N, SURFACE_M)
        assert c.at_bottom == (k == 10), k
    assert not detect(c, 1.1, 20.0, 0.2, MAX_N, MAX_N, SURFACE_M).at_bottom      # moving: not on the bottom
    assert not detect(c, 1.1, 20.0, 0.0, MAX_N - 1.0, MAX_N, SURFACE_M).at_bottom   # not pushing
