"""Where the repository's files are, for the tests that read them."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
MISSIONS = ROOT / "config" / "missions"
