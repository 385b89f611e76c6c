"""The simulated world: the depth plant, thrusters and battery, waves, the sensors, the sonar, injected faults,
ground truth, on one simulated timeline, and the building of it from a Config."""
