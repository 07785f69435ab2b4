"""How the experiments write numbers and tables into their Markdown reports (one spelling)."""

from __future__ import annotations

import math


def number(x, spec: str = ".4g") -> str:
    """``x`` formatted with ``spec``; a dash for a missing or non-finite value."""
    return "—" if x is None or not math.isfinite(float(x)) else format(x, spec)


def markdown_table(rows: list[list[str]], header: list[str]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])
