"""uvsitl as another autopilot's physics: its plant and water served to a real ArduPilot SITL over ArduPilot's
JSON interface (`uvsitl physics`), in lockstep, the truth published as `uvsitl run` publishes its own."""
