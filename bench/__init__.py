"""Benchmarks of uvsitl, each figure a ratio against a baseline measured in the same run (`python -m bench`)."""
