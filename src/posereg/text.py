"""How numbers and tables are written wherever posereg prints them (the report, the protocol command)."""

from __future__ import annotations

import numpy as np


def fmt(value) -> str:
    """How every number appears in the report (tests parse it back)."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return "inf" if value > 0 else "nan"
        return f"{value:.4g}"
    return str(value)


def markdown_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)
