"""firmware_sim.flight: the flight modes and the depth goals they fly."""
