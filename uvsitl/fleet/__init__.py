"""Many vehicles in one process: the event loop that flies them (host), the fleet built from `uvsitl run`'s options
with its control channel (process), and the vehicle's key on each log line (log_tag)."""
