"""Flying the vehicle: the flight modes and the compiled fast-loop tick."""
