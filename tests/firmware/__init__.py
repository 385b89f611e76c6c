"""firmware_sim: the autopilot as pure logic, flown by the rigs of tests/support without sockets or clocks."""
