"""The simulated world: the depth plant, thrusters and battery, waves, the sensors, the sonar, injected faults, ground truth."""
