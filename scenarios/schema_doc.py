"""``docs/scenario.md``: the scenario file's fields, generated from the schema itself.

    python -m scenarios.schema_doc > docs/scenario.md

A test regenerates it and fails when the checked-in file is out of date.
"""

from __future__ import annotations

import sys
from typing import Any

from scenarios.schema import SCHEMA, Field

__all__ = ["markdown"]

HEADER = """# The scenario file

Generated from `scenarios/schema.py` by `python -m scenarios.schema_doc > docs/scenario.md`; do not
edit by hand (a test fails when this file is out of date). A scenario is a TOML file: top-level
fields, then one table per section. A file must give `name`; every other field is optional and
takes the default below. A field outside its type, range or choices is refused with a one-line
error naming it, and so are the cross-field rules (tau divides `walk.t_mpc` when walking, the
support durations and `walk.t_start` are multiples of it, the delay is whole ms, ...). Units are SI
(seconds, metres, 1/s) unless the description says otherwise. "none when" names the older files'
sentinel that still means "not given".

"""


def _type(field: Field) -> str:
    if field.kind is list:
        return f"list of {field.length} numbers" if field.length else "list of numbers"
    return field.kind.__name__


def _valid(field: Field) -> str:
    if field.choices is not None:
        return ", ".join(f"`{c}`" for c in field.choices)
    if field.lo is not None:
        if field.kind is int:
            return f"[{int(field.lo)}, {int(field.hi)}]"
        return f"[{field.lo:g}, {field.hi:g}]"
    return "any"


def _default(field: Field) -> str:
    if field.default is None:
        return "none"
    if isinstance(field.default, bool):
        return "true" if field.default else "false"
    if isinstance(field.default, str):
        return f'`"{field.default}"`' if field.default else '`""`'
    return f"`{field.default!r}`".replace("(", "[").replace(")", "]")


def _rows(table: dict[str, Any], prefix: str) -> list[str]:
    rows = []
    for key, field in table.items():
        if isinstance(field, dict):
            continue
        none = {"zero": "0", "negative": "< 0"}.get(field.none_when, "")
        doc = field.doc.replace("|", "\\|")
        required = " (required in a file)" if prefix == "" and key == "name" else ""
        rows.append(f"| `{prefix}{key}` | {_type(field)} | {_default(field)} | {_valid(field)} "
                    f"| {none} | {doc}{required} |")
    return rows


def markdown() -> str:
    """The whole document."""
    head = "| field | type | default | valid | none when | meaning |\n|---|---|---|---|---|---|"
    parts = [HEADER, "## Top level\n", head, *_rows(SCHEMA, ""), ""]
    for key, table in SCHEMA.items():
        if isinstance(table, dict):
            parts += [f"## [{key}]\n", head, *_rows(table, f"{key}."), ""]
    return "\n".join(parts)


if __name__ == "__main__":
    sys.stdout.write(markdown())
