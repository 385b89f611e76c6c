"""uvsitl.sitl: the SITL process, its loop, compiled spans, scheduler and files."""
