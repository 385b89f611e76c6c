"""Logs and viewers: tlog and MCAP reading, the Foxglove topics, sinks and layout, plots."""
