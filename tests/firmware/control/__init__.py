"""firmware_sim.control: planner, SMC, energy, guidance, thrust limits and the design tool."""
