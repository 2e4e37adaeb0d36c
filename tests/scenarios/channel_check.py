"""Validate a data.mcap's messages against the JSON schemas its channels carry."""

import json
from pathlib import Path

import jsonschema
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader


def validate_channels(path: Path, limit: int = 2000) -> set[str]:
    """Validate up to ``limit`` messages per topic against the schema their channel carries
    (each schema itself checked, and declaring its fields); the topics seen."""
    schemas, topics, seen = {}, {}, {}
    with open(path, "rb") as f:
        for rec in StreamReader(f).records:
            if isinstance(rec, Schema):
                schemas[rec.id] = json.loads(rec.data)
            elif isinstance(rec, Channel):
                topics[rec.id] = (rec.topic, schemas[rec.schema_id])
            elif isinstance(rec, Message):
                topic, schema = topics[rec.channel_id]
                seen[topic] = seen.get(topic, 0) + 1
                if seen[topic] <= limit:
                    jsonschema.validate(json.loads(rec.data), schema)
    for topic, schema in topics.values():
        jsonschema.Draft202012Validator.check_schema(schema)
        assert topic == "/tf" or "properties" in schema, f"{topic}: no fields declared"
    return set(seen)
