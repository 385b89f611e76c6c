"""The autopilot as pure logic: EET planner, SMC, modes, parameters, missions, failsafes, MAVLink handling.

No sockets and no clocks: callers pass time and sensor readings in and get thrust and messages out.
"""
