"""docs/sitl.md's "What a ground station finds" table from the parity test's last run: the JSON that
tests/conformance/test_ardusub_parity.py writes, as a markdown table on stdout.

    python tests/support/parity_table.py [out/parity.json] > table.md
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

DEFAULT_JSON = Path(__file__).resolve().parents[1] / "out" / "parity.json"
CELL_CHARS = 160  # longer values are cut, the JSON has them whole


def cell(value: Any) -> str:
    """A value as a table cell: lists joined, dicts as key: value, nothing as a dash, | escaped."""
    if value is None:
        text = "-"
    elif isinstance(value, bool):
        text = "yes" if value else "no"
    elif isinstance(value, list):
        text = ", ".join(cell(v) for v in value) if value else "none"
        text = f"[{text}]" if any(isinstance(v, list) for v in value) else text
    elif isinstance(value, dict):
        text = "; ".join(f"{k}: {cell(v)}" for k, v in value.items())
    else:
        text = str(value)
    text = text.replace("|", "\\|").replace("\n", " ")
    return text if len(text) <= CELL_CHARS else text[:CELL_CHARS - 1] + "…"


def verdict(row: dict[str, Any]) -> str:
    if row["equal"]:
        return "same"
    return f"intended: {row['intended']}" if row["intended"] else "**differs**"


def table(report: dict[str, Any]) -> str:
    """The rows of a parity report as a markdown table, with a line saying what was compared."""
    rows = report["rows"]
    same = sum(r["equal"] for r in rows)
    intended = sum(bool(r["intended"]) and not r["equal"] for r in rows)
    lines = [f"{len(rows)} rows: {same} the same, {intended} different on purpose, {len(rows) - same - intended} "
             f"different (both vehicles at speedup {report['speedup']:g}, home {', '.join(map(str, report['home']))}).",
             "", "| behaviour | ArduSub | uvsitl | |", "|---|---|---|---|"]
    lines += [f"| {cell(r['name'])} | {cell(r['ardusub'])} | {cell(r['uvsitl'])} | {verdict(r)} |" for r in rows]
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    path = Path(argv[0]) if argv else DEFAULT_JSON
    try:
        report = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        print(f"parity_table: cannot read {path}: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(table(report))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
