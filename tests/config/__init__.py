"""uvsitl.config and the shipped presets under config/."""
