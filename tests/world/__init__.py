"""uvsitl.world: plant, propulsion, waves, sensors, rangefinder, faults."""
