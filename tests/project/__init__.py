"""The repository's own files: docs/paper.md against the code, the Makefile's choice of Python."""
