"""The whole process under stress: hostile input, load, signals and crashes, the security docs."""
