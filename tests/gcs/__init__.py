"""gcs_tools: the uvgcs commands, the client, logs and viewers, the launcher and the pytest plugin."""
