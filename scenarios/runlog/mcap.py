"""Run outputs: MCAP (machine-readable, re-checkable) and Rerun (for people).

MCAP: JSON messages with a JSON schema per topic (:mod:`scenarios.runlog.schemas`), written in
chunks with an index. The plants end the chunk and hand the file to the OS (:meth:`McapLog.sync`)
at every feedback tick on MuJoCo, every 0.1 s simulated on the exact linear plant, and always
before a tick's progress is reported, so a run killed at any instant leaves readable every tick
it had reported; the readers (:mod:`scenarios.runlog.mcapscan`) read a file cut short up to its
cut and step over a damaged chunk, reporting both instead of failing. Body poses use Foxglove's
``foxglove.FrameTransform`` layout.
"""

from __future__ import annotations

import json
import math
import os
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import orjson
from mcap.records import Channel, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from scenarios.runlog.mcapscan import ScanReport, scan
from scenarios.runlog.schemas import schema_for

CHUNK_SIZE = 256 * 1024  # bytes: the most a chunk holds between two syncs


def _writer(f) -> Writer:
    # data-section CRC on: the DataEnd record then covers the bytes no chunk CRC does (chunk
    # headers, message indexes), so the reader can tell their damage too
    writer = Writer(f, chunk_size=CHUNK_SIZE, compression=CompressionType.ZSTD,
                    enable_data_crcs=True)
    writer.start(profile="", library="boundwalk")
    return writer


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

    def __init__(self, path: Path):
        self._file = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = _writer(self._file)
        self._channels: dict[str, int] = {}
        self._closed = False

    def _channel(self, topic: str) -> int:
        if topic not in self._channels:
            schema = schema_for(topic)
            sid = self._writer.register_schema(
                name=schema["title"], encoding="jsonschema", data=json.dumps(schema).encode()
            )
            self._channels[topic] = self._writer.register_channel(
                topic=topic, message_encoding="json", schema_id=sid
            )
        return self._channels[topic]

    def write(self, topic: str, t: float, message: dict[str, Any], raw: bool = False,
              finite: bool = False) -> None:
        """Log ``message`` on ``topic`` at simulated time ``t`` [s].

        ``raw``: the message holds only JSON types already (skips the numpy conversion).
        ``finite``: raw, and every float in it finite: encoded by orjson (the same numbers,
        each float's shortest round-trip form; 12 us against json's 268 us for a 25-step /wbc
        message), which would write a NaN or infinity as null where json writes NaN.
        """
        ns = round(t * 1e9)
        if finite:
            data = orjson.dumps(message)
        else:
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

    def metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record ``name`` (string -> string), e.g. the scenario the run used."""
        self._writer.add_metadata(name, data)

    def sync(self) -> None:
        """End the chunk in progress and hand everything to the OS (no fsync: it survives the
        process, SIGKILL included, not a power loss). The plants call it at feedback ticks,
        before they report the tick's progress: what a run has shown is on disk. A zstd chunk
        per call is what it costs (the mcap package's public ``Writer.flush``)."""
        self._writer.flush()

    def close(self) -> None:
        if not self._closed:
            self._writer.finish()
            self._file.close()
            self._closed = True


@dataclass
class McapContents:
    """What a sequential read of an MCAP file found.

    ``messages``: topic -> decoded JSON messages in log order; ``metadata``: name -> record;
    ``note``: ``""``, or what was lost (where the data ended: a run that died; the damaged
    records stepped over); ``data_complete``: the data section's end was reached (every intact
    message is there, whatever follows is index only); ``damaged``: one entry per damaged
    record (:class:`~scenarios.runlog.mcapscan.ScanReport`); ``index``: ``""`` or what is wrong
    with the summary section (no message lost, indexed readers need it rebuilt).
    """

    messages: dict[str, list[dict]] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    note: str = ""
    data_complete: bool = False
    damaged: list[str] = field(default_factory=list)
    index: str = ""


def loss_note(report: ScanReport, count: int) -> str:
    """One line of what a read lost: ``""`` for none."""
    parts = []
    if report.damaged:
        parts.append(f"damaged: {'; '.join(report.damaged)}")
    if report.cut and not report.data_complete:
        parts.append(f"truncated after {count} messages: {report.cut}")
    return ", ".join(parts)


def read_contents(path: Path, topics: list[str] | None = None) -> McapContents:
    """Every message (of ``topics``, or all) and every metadata record of an MCAP file.

    Reads record by record (:func:`~scenarios.runlog.mcapscan.scan`), so a file cut short
    yields everything before the cut, a damaged chunk loses its own messages only, and a cut or
    damage after the data section (only the index is lost) loses none.
    """
    out = McapContents(messages=defaultdict(list))
    channels: dict[int, str] = {}
    wanted = None if topics is None else set(topics)
    count = 0
    report = ScanReport()
    orphans: dict[int, list[Message]] = defaultdict(list)  # their channel record was lost
    with open(path, "rb") as f:
        for record in scan(f, report):
            if isinstance(record, Message):
                topic = channels.get(record.channel_id)
                if topic is None:
                    orphans[record.channel_id].append(record)
                elif wanted is None or topic in wanted:
                    out.messages[topic].append(json.loads(record.data))
                    count += 1
            elif isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Metadata):
                out.metadata[record.name] = dict(record.metadata)
    for channel_id, records in orphans.items():  # named by the index's copy of their channel
        channel = report.channels.get(channel_id)
        if channel is None:
            report.orphans(len(records), channel_id)
        elif wanted is None or channel.topic in wanted:
            out.messages[channel.topic].extend(json.loads(r.data) for r in records)
            count += len(records)
    out.messages = dict(out.messages)
    out.data_complete, out.damaged, out.index = report.data_complete, report.damaged, report.index
    out.note = loss_note(report, count)
    return out


def read_mcap(path: Path, topics: list[str] | None = None) -> tuple[dict[str, list[dict]], str]:
    """Every message per topic, in log order, and ``""`` or a note saying where the file ended
    (:func:`read_contents`)."""
    got = read_contents(path, topics)
    return got.messages, got.note


STATUS_TOPIC = "/status"  # the run's last message: how it ended (complete, interrupted, ...)


def reindex(path: Path, status: dict[str, Any] | None = None) -> tuple[int, ScanReport]:
    """Rewrite ``path`` with a complete summary and index from what a sequential read finds
    (a killed run's file has neither; a damaged chunk's messages are lost, the intact ones
    after it kept), ``status`` appended on :data:`STATUS_TOPIC`; return the messages kept and
    what the read lost. Written beside and renamed, so a failure leaves the original."""
    tmp = path.with_name(path.name + ".reindex")
    kept = 0
    report = ScanReport()
    with open(path, "rb") as src, open(tmp, "wb") as dst:
        writer = _writer(dst)
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}

        def register(rec: Schema | Channel) -> None:
            if isinstance(rec, Schema):
                schemas[rec.id] = writer.register_schema(rec.name, rec.encoding, rec.data)
            else:
                channels[rec.id] = writer.register_channel(
                    rec.topic, rec.message_encoding, schemas.get(rec.schema_id, 0),
                    dict(rec.metadata))

        orphans: dict[int, list[Message]] = defaultdict(list)  # their channel record was lost
        for rec in scan(src, report):
            if isinstance(rec, Schema | Channel):
                register(rec)
            elif isinstance(rec, Message) and rec.channel_id in channels:
                writer.add_message(channels[rec.channel_id], rec.log_time, rec.data,
                                   rec.publish_time, rec.sequence)
                kept += 1
            elif isinstance(rec, Message):
                orphans[rec.channel_id].append(rec)
            elif isinstance(rec, Metadata):
                writer.add_metadata(rec.name, dict(rec.metadata))
        for channel_id, records in orphans.items():  # the index's copy of their channel
            channel = report.channels.get(channel_id)
            if channel is None:
                report.orphans(len(records), channel_id)
                continue
            if channel.schema_id not in schemas and channel.schema_id in report.schemas:
                register(report.schemas[channel.schema_id])
            register(channel)
            for r in records:
                writer.add_message(channels[channel_id], r.log_time, r.data, r.publish_time,
                                   r.sequence)
            kept += len(records)
        if status is not None:
            sid = writer.register_schema("boundwalk.status", "jsonschema",
                                         json.dumps(schema_for(STATUS_TOPIC)).encode())
            ch = writer.register_channel(STATUS_TOPIC, "json", sid)
            ns = round(float(status.get("t", 0.0)) * 1e9)
            writer.add_message(ch, ns, json.dumps(jsonable(status)).encode(), ns)
        writer.finish()
    os.replace(tmp, path)
    return kept, report
