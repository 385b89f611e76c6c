"""Planning and control, reusable as ArduPilot's libraries are: the EET planner and its trajectories, the SMC, energy, design tools, motor output."""
