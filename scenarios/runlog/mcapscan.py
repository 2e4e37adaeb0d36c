"""A sequential MCAP reader that survives damage: a bad chunk is skipped, not the end of the read.

The top-level framing of MCAP is opcode (u8) + length (u64 LE) + body, so a record whose body is
damaged (a chunk whose CRC or decompression fails, a header field that no longer parses) can be
stepped over by its length and the read goes on with the next record; only when the framing
itself is broken (no known opcode where a record must start, or a length that runs past the end
of the file: a cut) does the read stop there. Each record is parsed by the ``mcap`` package's
public :class:`~mcap.stream_reader.StreamReader`, fed that one record alone, so the format's own
parser (and its CRC checks) decides what is intact; this module only frames and reports.

Beyond the chunks' own CRCs, the data section's CRC (in its DataEnd record, written by
:class:`scenarios.runlog.mcap.McapLog`) catches damage in the bytes no chunk CRC covers (chunk
headers, message indexes), and the footer's CRC the damage of the summary section (the index:
no message is lost there, but indexed readers depend on it).
"""

from __future__ import annotations

import contextlib
import io
import os
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import BinaryIO

from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.records import Channel, McapRecord, Schema
from mcap.stream_reader import StreamReader

__all__ = ["MAGIC", "ScanReport", "scan"]

MAGIC = b"\x89MCAP0\r\n"
_FRAME = 9  # opcode u8 + length u64
_FOOTER = _FRAME + 8 + 8 + 4  # summary_start, summary_offset_start, summary_crc
_KNOWN = {int(op) for op in Opcode}
# records whose content a reader of messages needs; the indexes inside the data section are
# rebuilt by whoever needs them (reindex), so they are framed (and CRC'd) but not parsed
_SKIPPED = {int(Opcode.MESSAGE_INDEX)}


@dataclass
class ScanReport:
    """What a scan found besides the records.

    ``damaged``: one entry per record stepped over, where and why (``"chunk record at byte 1234
    skipped: crc validation failed ..."``), or a data-section CRC mismatch; ``cut``: ``""`` or
    where and why the read stopped short of the data section's end (the file ends there, or its
    framing is broken); ``data_complete``: the data section's end (DataEnd) was reached;
    ``index``: ``""`` or what is wrong with the summary section and footer (cut or damaged: only
    indexed readers lose, every message was in the data section).
    """

    damaged: list[str] = field(default_factory=list)
    cut: str = ""
    data_complete: bool = False
    index: str = ""
    # the summary's copies of the schemas and channels (an intact index only): what names the
    # messages of a channel whose own record was in a damaged chunk
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)

    def orphans(self, n: int, channel_id: int) -> None:
        """Record ``n`` messages lost with their channel's record (none left to name them)."""
        self.damaged.append(f"{n} messages of channel {channel_id} unreadable (its channel "
                            "record was in a damaged chunk, and no intact index repeats it)")


def _name(opcode: int) -> str:
    return Opcode(opcode).name.lower().replace("_", " ")


def _parse(raw: bytes) -> list[McapRecord]:
    """The records of one top-level record (a chunk: the records inside it), by the mcap
    package's own parser; raises if they do not parse or a CRC fails."""
    stream = io.BytesIO(raw)
    got: list[McapRecord] = []
    try:
        for rec in StreamReader(stream, skip_magic=True, validate_crcs=True).records:
            got.append(rec)
    except EndOfFile:
        # the reader asks for the next record past the end of this one: the normal end, once
        # the record itself yielded something (a chunk that is written holds a message)
        if stream.tell() == len(raw) and got:
            return got
        raise
    raise EOFError("the record did not end")  # pragma: no cover - records loops until EOF


def scan(f: BinaryIO, report: ScanReport) -> Iterator[McapRecord]:
    """Every intact record of the data section of the MCAP file ``f``, in order (a chunk's
    records in its place), stepping over damaged ones; ``report`` says what was lost."""
    size = os.fstat(f.fileno()).st_size
    magic = f.read(len(MAGIC))
    if magic != MAGIC:
        report.cut = ("cut inside its magic bytes" if MAGIC.startswith(magic)
                      else "not an MCAP file (no MCAP magic at byte 0)")
        return
    crc = zlib.crc32(magic)
    offset = len(MAGIC)
    while True:
        head = f.read(_FRAME)
        if len(head) < _FRAME:
            report.cut = f"cut at byte {offset + len(head)} (between two records)" if not head \
                else f"cut at byte {offset + len(head)} (inside a record's opcode and length)"
            return
        opcode, length = head[0], int.from_bytes(head[1:], "little")
        if opcode not in _KNOWN:
            report.cut = (f"broken at byte {offset}: no record starts there (opcode "
                          f"0x{opcode:02x}); the rest of the file cannot be framed")
            return
        if length > size - offset - _FRAME:
            report.cut = (f"cut at byte {size} inside a {_name(opcode)} record starting at byte "
                          f"{offset} (its length {length} runs past the end of the file)")
            return
        body = f.read(length)
        if len(body) < length:  # the file shrank under us
            report.cut = (f"cut at byte {offset + _FRAME + len(body)} inside a {_name(opcode)} "
                          "record")
            return
        if opcode == Opcode.DATA_END:
            logged = struct.unpack_from("<I", body)[0] if length >= 4 else 0
            if logged and logged != crc and not report.damaged:  # else: already named
                report.damaged.append(
                    f"data section CRC mismatch (damage in bytes no chunk CRC covers: a chunk's "
                    f"header or a message index, before byte {offset})")
            report.data_complete = True
            report.index = _check_index(f, offset + _FRAME + length, size, report)
            return
        crc = zlib.crc32(body, zlib.crc32(head, crc))
        if opcode not in _SKIPPED:
            try:
                records = _parse(head + body)
            except Exception as exc:  # a damaged record: step over it by its length
                reason = " ".join(str(exc).split()) or type(exc).__name__
                report.damaged.append(f"{_name(opcode)} record at byte {offset} skipped: "
                                      f"{reason}")
            else:
                yield from records
        offset += _FRAME + length


def _check_index(f: BinaryIO, summary_start: int, size: int, report: ScanReport) -> str:
    """``""`` if the summary section and footer that follow the data section are whole (the
    footer where it must be, its summary start and CRC right), else what is wrong; a whole
    one's schemas and channels go into ``report``."""
    rest = f.read()
    if len(rest) < _FOOTER + len(MAGIC):
        return f"its summary section (the index) is cut (the file ends at byte {size})"
    footer = rest[-_FOOTER - len(MAGIC):-len(MAGIC)]
    if rest[-len(MAGIC):] != MAGIC or footer[0] != Opcode.FOOTER or \
            int.from_bytes(footer[1:_FRAME], "little") != _FOOTER - _FRAME:
        return f"its summary section (the index) is cut or damaged (no footer at byte " \
               f"{size - _FOOTER - len(MAGIC)})"
    start, _offsets, summary_crc = struct.unpack_from("<QQI", footer, _FRAME)
    if start not in (0, summary_start):
        return f"its footer is damaged (summary start {start}, the data ends at {summary_start})"
    if summary_crc and zlib.crc32(rest[: -len(MAGIC) - 4]) != summary_crc:
        return "its summary section (the index) is damaged (CRC mismatch)"
    stream = io.BytesIO(rest[: -len(MAGIC) - _FOOTER] if start else b"")
    with contextlib.suppress(EndOfFile):  # the summary's end: no footer in this slice
        for rec in StreamReader(stream, skip_magic=True).records:
            if isinstance(rec, Schema):
                report.schemas[rec.id] = rec
            elif isinstance(rec, Channel):
                report.channels[rec.id] = rec
    return ""
