"""The SITL process: plant, sensors, fixed-rate scheduler, UDP transport, Zenoh publisher and CLI."""
