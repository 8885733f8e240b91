"""The theses' published result tables (``published.yaml`` beside this module), for the report to set ours beside.

The numbers live in a data file rather than in code so that a transcription can be checked against the
thesis text line by line; this module only reads the file and checks its shape.
"""

from __future__ import annotations

from importlib import resources
from numbers import Real

import yaml

from posereg.errors import PoseregError

# the theses (their files in ../shared/seeds, <number>_*.txt), as the report names them
THESES = {"000": "the ultrasound PoseNet thesis", "001": "the SpaceYNet thesis", "002": "the PoseCap thesis"}


def thesis_name(thesis_file: str) -> str:
    """``the ultrasound PoseNet thesis`` for ``000_….txt``: a thesis's name in a sentence."""
    return THESES.get(thesis_file[:3], f"the thesis {thesis_file}")


def thesis_title(thesis_file: str) -> str:
    """``Ultrasound PoseNet thesis`` for ``000_….txt``: a thesis's name as a label (as claims.yaml's sources)."""
    name = thesis_name(thesis_file).removeprefix("the ")
    return name[0].upper() + name[1:]


FILE = "published.yaml"
TABLE_KEYS = {"thesis": str, "table": str, "caption": str, "data": str, "columns": list, "rows": list}
OPTIONAL_KEYS = {"notes": str}
ROW_KEYS = ("label", "variant", "values")


def _fail(where: str, expected: str, got) -> PoseregError:
    return PoseregError(f"{FILE}: {where}: expected {expected}, got {got!r}")


def _check_row(where: str, row, n_columns: int) -> None:
    if not isinstance(row, dict) or sorted(row) != sorted(ROW_KEYS):
        raise _fail(where, f"a mapping with keys {', '.join(ROW_KEYS)}", row)
    if not isinstance(row["label"], str) or not row["label"]:
        raise _fail(f"{where}.label", "a non-empty string", row["label"])
    if row["variant"] is not None and not isinstance(row["variant"], str):
        raise _fail(f"{where}.variant", "a variant name or null", row["variant"])
    values = row["values"]
    ok = isinstance(values, list) and len(values) == n_columns and all(
        v is None or (isinstance(v, Real) and not isinstance(v, bool)) for v in values)
    if not ok:
        raise _fail(f"{where}.values", f"a list of {n_columns} numbers or nulls, one per column", values)


def _check_table(where: str, table) -> None:
    if not isinstance(table, dict):
        raise _fail(where, "a mapping", table)
    unknown = sorted(set(table) - set(TABLE_KEYS) - set(OPTIONAL_KEYS))
    if unknown:
        raise _fail(f"{where}.{unknown[0]}", f"one of the keys {', '.join([*TABLE_KEYS, *OPTIONAL_KEYS])}", unknown[0])
    for key, kind in {**TABLE_KEYS, **OPTIONAL_KEYS}.items():
        if key in TABLE_KEYS and key not in table:
            raise _fail(where, f"a key {key!r}", sorted(table))
        if key in table and (not isinstance(table[key], kind) or not table[key]):
            raise _fail(f"{where}.{key}", f"a non-empty {kind.__name__}", table[key])
    if not all(isinstance(c, str) and c for c in table["columns"]):
        raise _fail(f"{where}.columns", "a list of column names", table["columns"])
    for i, row in enumerate(table["rows"]):
        _check_row(f"{where}.rows[{i}]", row, len(table["columns"]))


def load_published() -> list[dict]:
    """Every published table: dicts with thesis (its file), table, caption, data, columns, rows (label, variant,
    values), notes."""
    text = resources.files("posereg").joinpath(FILE).read_text(encoding="utf-8")
    tables = yaml.safe_load(text)
    if not isinstance(tables, list) or not tables:
        raise _fail("top level", "a list of tables", type(tables).__name__)
    seen = set()
    for i, table in enumerate(tables):
        _check_table(f"[{i}]", table)
        key = (table["thesis"], table["table"])
        if key in seen:
            raise _fail(f"[{i}]", "one entry per thesis and table", key)
        seen.add(key)
    return tables
