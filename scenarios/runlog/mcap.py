"""Run outputs: MCAP (machine-readable, re-checkable) and Rerun (for people).

MCAP: JSON messages with a JSON schema per topic, written in small chunks with an index, so a run
that dies leaves a file readable up to its last complete chunk (:func:`read_mcap` then reports the
truncation instead of failing). Body poses use Foxglove's ``foxglove.FrameTransform`` layout.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import NonSeekingReader
from mcap.writer import CompressionType, Writer

FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform",
    "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {
        "timestamp": {
            "type": "object",
            "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}},
        },
        "parent_frame_id": {"type": "string"},
        "child_frame_id": {"type": "string"},
        "translation": {
            "type": "object",
            "properties": {k: {"type": "number"} for k in "xyz"},
        },
        "rotation": {
            "type": "object",
            "properties": {k: {"type": "number"} for k in "xyzw"},
        },
    },
}


def _generic_schema(title: str) -> dict[str, Any]:
    return {"title": title, "type": "object", "additionalProperties": True}


def jsonable(value: Any, finite: bool = False) -> Any:
    """numpy scalars and arrays -> plain Python, recursively through dicts, lists and tuples.

    ``finite``: also turn non-finite floats into None (strict JSON, for the figure data files).
    """
    if isinstance(value, dict):
        return {str(k): jsonable(v, finite) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v, finite) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist(), finite)
    if isinstance(value, np.generic):
        return jsonable(value.item(), finite)
    if finite and isinstance(value, float) and not math.isfinite(value):
        return None
    return value


class McapLog:
    """Append-only MCAP log of JSON messages, one channel per topic."""

    def __init__(self, path: Path, chunk_size: int = 256 * 1024):
        self._file = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="boundwalk")
        self._channels: dict[str, int] = {}
        self._closed = False

    def _channel(self, topic: str) -> int:
        if topic not in self._channels:
            if topic == "/tf":
                schema = FRAME_TRANSFORM_SCHEMA
            else:
                schema = _generic_schema(f"boundwalk{topic.replace('/', '.')}")
            sid = self._writer.register_schema(
                name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()
            )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=sid
            )
        return self._channels[topic]

    def write(self, topic: str, t: float, message: dict[str, Any], raw: bool = False) -> None:
        """Log ``message`` on ``topic`` at simulated time ``t`` [s].

        ``raw``: the message holds only JSON types already (skips the numpy conversion).
        """
        ns = round(t * 1e9)
        body = message if raw else jsonable(message)
        data = json.dumps(body, separators=(",", ":")).encode()
        self._writer.add_message(self._channel(topic), log_time=ns, data=data, publish_time=ns)

    def frame_transform(self, t: float, parent: str, child: str, pos, quat_xyzw) -> None:
        """A ``foxglove.FrameTransform`` on ``/tf``; ``quat_xyzw`` in Foxglove's x, y, z, w.

        Formatted directly (no dict, no json.dumps): ~40 bodies every 20 ms of simulation.
        """
        ns = round(t * 1e9)
        x, y, z = pos
        qx, qy, qz, qw = quat_xyzw
        data = (
            f'{{"timestamp":{{"sec":{ns // 1_000_000_000},"nsec":{ns % 1_000_000_000}}},'
            f'"parent_frame_id":"{parent}","child_frame_id":"{child}",'
            f'"translation":{{"x":{x:.9g},"y":{y:.9g},"z":{z:.9g}}},'
            f'"rotation":{{"x":{qx:.9g},"y":{qy:.9g},"z":{qz:.9g},"w":{qw:.9g}}}}}'
        ).encode()
        self._writer.add_message(self._channel("/tf"), log_time=ns, data=data, publish_time=ns)

    def close(self) -> None:
        if not self._closed:
            self._writer.finish()
            self._file.close()
            self._closed = True


def read_mcap(path: Path, topics: list[str] | None = None) -> tuple[dict[str, list[dict]], str]:
    """Every message per topic, in log order, and ``""`` or a note saying where the file ended.

    Reads sequentially, so a file cut short (a run that died) yields every complete chunk.
    """
    out: dict[str, list[dict]] = defaultdict(list)
    note = ""
    with open(path, "rb") as f:
        reader = NonSeekingReader(f, validate_crcs=True)
        try:
            messages = reader.iter_messages(topics=topics, log_time_order=False)
            for _schema, channel, message in messages:
                out[channel.topic].append(json.loads(message.data))
        except Exception as exc:
            note = f"truncated after {sum(map(len, out.values()))} messages ({type(exc).__name__})"
    return dict(out), note
