"""firmware_sim.vehicle: parameters, failsafes, the task scheduler."""
