"""How numbers and tables are written wherever posereg prints them (the report, the protocol command)."""

from __future__ import annotations

import re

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


def slug(title: str) -> str:
    """A heading's anchor: ``learning-audit`` for ``Learning audit`` (the report's page gives each heading this id)."""
    return re.sub(r"[^a-z0-9]+", "-", title.lower()).strip("-")


def contents(markdown: str) -> str:
    """A table of contents of ``markdown``'s ``## `` headings (outside code fences): one line of links."""
    titles, fenced = [], False
    for line in markdown.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and line.startswith("## "):
            titles.append(line[3:].strip())
    return "**Contents:** " + " · ".join(f"[{t}](#{slug(t)})" for t in titles)
