"""The pieces of gcs_tools that start a simulator (as a child process): the launcher, the pytest plugin, the demo."""
