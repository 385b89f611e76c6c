"""firmware_sim.estimation: depth from pressure, the inertial filter, battery, rangefinder, surface and bottom."""
