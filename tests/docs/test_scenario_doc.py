"""docs/scenario.md is the schema's own description, and it is up to date."""

from pathlib import Path

from scenarios.schema import SCHEMA
from scenarios.schema_doc import markdown

DOC = Path(__file__).parents[2] / "docs" / "scenario.md"


def test_the_checked_in_document_is_the_generated_one():
    assert DOC.read_text() == markdown(), (
        "docs/scenario.md is out of date: python -m scenarios.schema_doc > docs/scenario.md")


def test_every_field_of_the_schema_has_a_row():
    text = markdown()
    for key, field in SCHEMA.items():
        keys = [f"{key}.{k}" for k in field] if isinstance(field, dict) else [key]
        for name in keys:
            assert f"| `{name}` |" in text, name


def test_the_cli_states_its_version(capsys):
    import pytest

    from scenarios.cli import main

    with pytest.raises(SystemExit) as stop:
        main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.startswith("boundwalk 0.")
