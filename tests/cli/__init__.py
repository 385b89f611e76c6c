"""uvsitl.cli: the commands as a user runs them."""
