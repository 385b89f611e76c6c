"""Ground-station library and the `uvgcs` CLI: scripted dive missions, monitoring, logs and plots."""
