"""Issue 16's fault injection on data.mcap: kill -9 at random instants, a cut at every record
boundary and inside every record, flipped bytes in a chunk, a chunk header, the framing and the
summary. Each asserts the exit code, the message, and that nothing written before the fault is
lost. The expected messages come from mcap's own indexed reader on the intact file, never from
the reader under test."""

import json
import shutil
import signal
import sys
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace

import pytest
from mcap.opcode import Opcode
from mcap.reader import make_reader
from signals import signal_at_random

import scenarios.runner as runner
from scenarios import catalog, schema
from scenarios.cli import main as cli
from scenarios.runlog.mcap import read_contents, reindex
from scenarios.runlog.rundir import staging_dir

CLI = [sys.executable, "-m", "scenarios.cli"]
TAU = 0.01  # lip-worst-case's period [s]
# the small log's records: header, 2 metadata, 6 chunks (the /certificate and ticks 0-9, ticks
# 10-19, ... 40-49: the linear plant syncs every 0.1 s; /status) with their 7 message indexes,
# data end, 22 of summary, the footer
N_RECORDS = 39


def lip(duration: float, **fields):
    return schema.override(catalog.load("lip-worst-case"), {"duration": duration, **fields})


def records(data: bytes) -> list[tuple[int, int, int]]:
    """(start, opcode, end) of every top-level record, by the MCAP framing alone."""
    out, offset = [], 8
    while offset < len(data) - 8:
        length = int.from_bytes(data[offset + 1:offset + 9], "little")
        out.append((offset, data[offset], offset + 9 + length))
        offset += 9 + length
    return out


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A 0.5 s run of the exact linear plant (50 ticks, a chunk per 0.1 s), its records, and its
    messages and chunks as mcap's indexed reader gives them."""
    out = tmp_path_factory.mktemp("faults") / "small"
    runner.run(lip(0.5, **{"record.rerun": False}), out, quiet=True)
    data = (out / "data.mcap").read_bytes()
    with open(out / "data.mcap", "rb") as f:
        reader = make_reader(f)
        messages = [(ch.topic, m.log_time, json.loads(m.data))
                    for _, ch, m in reader.iter_messages(log_time_order=False)]
        chunks = [(c.chunk_start_offset, c.chunk_start_offset + c.chunk_length,
                   c.message_start_time, c.message_end_time)
                  for c in reader.get_summary().chunk_indexes]
    recs = records(data)
    data_end = next(end for _, op, end in recs if op == Opcode.DATA_END)
    return SimpleNamespace(out=out, data=data, records=recs, messages=messages, chunks=chunks,
                           data_end=data_end)


def by_topic(messages) -> dict[str, list[dict]]:
    out = defaultdict(list)
    for topic, _, msg in messages:
        out[topic].append(msg)
    return dict(out)


def kept(small, lost=lambda chunk: False, before: int | None = None) -> dict:
    """The messages of the chunks that end by byte ``before`` and are not ``lost``."""
    spans = [(lo, hi) for start, end, lo, hi in small.chunks
             if (before is None or end <= before) and not lost((start, end, lo, hi))]
    return by_topic(m for m in small.messages if any(lo <= m[1] <= hi for lo, hi in spans))


def log_dir(small, tmp_path: Path, data: bytes, name: str = "run") -> Path:
    run = tmp_path / name
    run.mkdir()
    shutil.copy(small.out / "scenario.toml", run)
    (run / "data.mcap").write_bytes(data)
    return run


def test_the_small_log_has_the_records_the_cuts_go_through(small):
    kinds = [op for _, op, _ in small.records]
    assert len(kinds) == N_RECORDS and small.records[-1][2] == len(small.data) - 8
    assert kinds[:3] == [Opcode.HEADER, Opcode.METADATA, Opcode.METADATA]
    assert kinds.count(Opcode.CHUNK) == len(small.chunks) == 6 and kinds[-1] == Opcode.FOOTER
    assert len(small.messages) == 52  # /certificate, 50 ticks, /status


@pytest.mark.parametrize("where", ["start", "inside"])
@pytest.mark.parametrize("i", range(N_RECORDS))
def test_a_cut_at_every_record_keeps_every_message_before_it(small, tmp_path, capsys, i,
                                                             where):
    start, _op, end = small.records[i]
    cut = start if where == "start" else (start + end) // 2
    run = log_dir(small, tmp_path, small.data[:cut])
    log = read_contents(run / "data.mcap")
    code = cli(["check", str(run)])
    out, err = capsys.readouterr()
    if cut >= small.data_end:  # only the index is lost: a full read, and a pass that says so
        assert log.messages == by_topic(small.messages) and log.note == ""
        assert log.data_complete and "summary section (the index) is cut" in log.index
        assert code == 0 and "check: passed" in out
        assert "note: data.mcap: its summary section (the index) is cut" in out
    else:  # every chunk that ended before the cut, and an incomplete log
        assert log.messages == kept(small, before=cut)
        assert log.note.startswith("truncated after") and not log.data_complete
        assert code == 2 and err.count("\n") == 1
        assert err.startswith("boundwalk: incomplete log: ") and "truncated after" in err


@pytest.mark.parametrize(("cut", "message"), [(0, "cut inside its magic bytes"),
                                              (5, "cut inside its magic bytes"),
                                              (-4, "is cut")])
def test_a_cut_in_the_magic_bytes(small, tmp_path, capsys, cut, message):
    run = log_dir(small, tmp_path, small.data[:cut])
    log = read_contents(run / "data.mcap")
    assert message in (log.note or log.index)
    assert cli(["check", str(run)]) == (0 if cut < 0 else 2)
    assert (message in capsys.readouterr().err) == (cut >= 0)


def _chunk(small, n: int) -> tuple[int, int, int, int]:
    return small.chunks[n]


# where to flip a byte of the 3rd chunk record (ticks 20-29): (name, offset from its start, outcome)
# the chunk record: opcode 1, length 8, message start/end time 8 + 8, uncompressed size 8,
# uncompressed CRC 4, compression 4 + 4 ("zstd"), records length 8, then the records
CHUNK_FLIPS = [
    ("compressed records", 9 + 60, "skipped"),
    ("uncompressed CRC", 9 + 24, "skipped"),
    ("compression name", 9 + 32, "skipped"),
    ("records length", 9 + 40, "data crc"),  # longer: the record's own bytes still parse
    ("message start time", 9 + 2, "data crc"),
    ("record length", 8, "cut"),
    ("opcode", 0, "broken"),
]


@pytest.mark.parametrize(("name", "at", "outcome"), CHUNK_FLIPS, ids=[f[0] for f in CHUNK_FLIPS])
def test_a_flipped_byte_in_a_chunk_loses_that_chunk_at_most(small, tmp_path, capsys, name, at,
                                                            outcome):
    chunk = _chunk(small, 2)
    data = bytearray(small.data)
    data[chunk[0] + at] ^= 0xFF
    run = log_dir(small, tmp_path, bytes(data))
    log = read_contents(run / "data.mcap")
    code = cli(["check", str(run)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and str(run / "data.mcap") in err
    if outcome == "skipped":  # that chunk's messages only; the intact chunks after it are read
        assert log.messages == kept(small, lost=lambda c: c == chunk)
        assert log.damaged == [log.damaged[0]] and log.damaged[0].startswith(
            f"chunk record at byte {chunk[0]} skipped: ")
        assert log.data_complete and err.startswith("boundwalk: damaged log: ")
    elif outcome == "data crc":  # no message lost, but the data is not what was written
        assert log.messages == by_topic(small.messages)
        assert log.damaged[0].startswith("data section CRC mismatch")
        assert err.startswith("boundwalk: damaged log: ") and "CRC mismatch" in err
    else:  # the framing is broken there: the read stops, everything before it kept
        assert log.messages == kept(small, before=chunk[0]) and not log.data_complete
        assert log.note.startswith("truncated after") and "incomplete log" in err
        assert (f"inside a chunk record starting at byte {chunk[0]}" if outcome == "cut" else
                f"broken at byte {chunk[0]}: no record starts there") in log.note


def test_a_flipped_byte_in_the_summary_loses_no_message(small, tmp_path, capsys):
    data = bytearray(small.data)
    data[(small.data_end + len(data) - 37) // 2] ^= 0xFF
    run = log_dir(small, tmp_path, bytes(data))
    log = read_contents(run / "data.mcap")
    assert log.messages == by_topic(small.messages) and log.note == "" and not log.damaged
    assert log.index == "its summary section (the index) is damaged (CRC mismatch)"
    assert cli(["check", str(run)]) == 0
    assert "note: data.mcap: its summary section (the index) is damaged" in (
        capsys.readouterr().out)


def test_recover_keeps_the_intact_chunks_around_a_damaged_one(small, tmp_path, capsys):
    chunk = _chunk(small, 2)
    data = bytearray(small.data[:small.chunks[-2][1]])  # killed before its /status
    data[chunk[0] + 9 + 60] ^= 0xFF
    out = tmp_path / "killed"
    staging = log_dir(small, tmp_path, bytes(data), staging_dir(out).name)
    assert cli(["recover", str(out)]) == 0
    assert "(40 feedback ticks, status killed)" in capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "killed" and summary["ticks"] == 40 and not staging.exists()
    assert summary["assumption_violations"] == 0 and summary["bound_violations"] == 0
    assert len(summary["damaged"]) == 1 and f"byte {chunk[0]}" in summary["damaged"][0]
    assert "damaged records skipped" in summary["error"]
    log = read_contents(out / "data.mcap")  # rewritten whole: nothing damaged any more
    assert not log.damaged and log.note == "" and log.index == ""
    expected = kept(small, lost=lambda c: c == chunk)
    assert log.messages["/feedback"] == expected["/feedback"]
    assert [m["tick"] for m in log.messages["/feedback"]] == [*range(20), *range(30, 50)]
    assert cli(["check", str(out)]) == 2  # the ticks either side of the gap checked apart
    printed = capsys.readouterr()
    assert "the run was killed after 40 of 50 ticks" in printed.err
    assert "check: INCOMPLETE" in printed.out  # no violation made up across the gap


def test_reindex_keeps_every_intact_chunk(small, tmp_path):
    data = bytearray(small.data)
    for n in (1, 3):
        data[_chunk(small, n)[0] + 9 + 60] ^= 0xFF
    path = tmp_path / "d.mcap"
    path.write_bytes(bytes(data))
    kept_n, report = reindex(path)
    assert kept_n == 32 and len(report.damaged) == 2
    lost = {_chunk(small, 1), _chunk(small, 3)}
    assert read_contents(path).messages == kept(small, lost=lambda c: c in lost)


# --- kill -9 ---------------------------------------------------------------------------------


def assert_killed_log_holds(out: Path, reported: float, tau: float, capsys) -> None:
    staging = staging_dir(out)
    log = read_contents(staging / "data.mcap", ["/feedback"])
    ticks = [m["tick"] for m in log.messages["/feedback"]]
    assert ticks == list(range(len(ticks)))  # no tick lost before the last one read
    assert len(ticks) >= round(reported / tau) > 0, (len(ticks), reported)
    assert not log.damaged and not log.data_complete and log.note.startswith("truncated after")
    assert cli(["check", str(out)]) == 2
    assert "incomplete log" in capsys.readouterr().err
    assert cli(["recover", str(out)]) == 0
    assert f"({len(ticks)} feedback ticks, status killed)" in capsys.readouterr().out
    assert json.loads((out / "summary.json").read_text())["ticks"] == len(ticks)
    assert cli(["check", str(out)]) == 2
    assert "the run was killed after" in capsys.readouterr().err


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_sigkill_at_a_random_instant_keeps_every_tick_it_had_reported(tmp_path, capsys, seed):
    path = tmp_path / "lip.toml"
    path.write_text(schema.dumps(lip(600.0, **{"record.rerun": False})))
    out = tmp_path / "killed"
    code, reported = signal_at_random([*CLI, "run", str(path), "--out", str(out)], seed,
                                      wait=1.0)
    assert code == -signal.SIGKILL and staging_dir(out).is_dir() and not out.exists()
    assert_killed_log_holds(out, reported, TAU, capsys)


def test_sigkill_of_a_mujoco_run_keeps_every_tick_it_had_reported(tmp_path, capsys):
    sc = schema.override(catalog.load("stand"), {"duration": 60.0, "record.rerun": False})
    path = tmp_path / "stand.toml"
    path.write_text(schema.dumps(sc))
    out = tmp_path / "killed"
    code, reported = signal_at_random([*CLI, "run", str(path), "--out", str(out)], seed=5,
                                      wait=1.5)
    assert code == -signal.SIGKILL and staging_dir(out).is_dir() and not out.exists()
    assert_killed_log_holds(out, reported, sc.tau, capsys)


def test_a_damaged_chunk_holding_channel_records_loses_only_its_own_messages(small, tmp_path):
    first = _chunk(small, 0)  # the /certificate and /feedback channel records are in it
    data = bytearray(small.data)
    data[first[0] + 9 + 60] ^= 0xFF
    whole = tmp_path / "whole.mcap"
    whole.write_bytes(bytes(data))
    log = read_contents(whole)  # the summary repeats the channels: the later ticks are named
    assert log.messages == kept(small, lost=lambda c: c == first) and len(log.damaged) == 1
    kept_n, _report = reindex(whole)
    assert kept_n == 41 and read_contents(whole).messages == log.messages
    killed = tmp_path / "killed.mcap"  # no summary: nothing names channel 2's messages
    killed.write_bytes(bytes(data[:small.chunks[-1][1]]))
    log = read_contents(killed)
    assert "/feedback" not in log.messages and None not in log.messages
    assert log.damaged[1].startswith("40 messages of channel 2 unreadable")


def test_sync_leaves_every_message_readable_before_the_log_is_closed(tmp_path):
    """What the durability rests on: mcap's public Writer.flush ends the chunk in progress and
    flushes the file (fails if a newer mcap changes that)."""
    from scenarios.runlog.mcap import McapLog

    log = McapLog(tmp_path / "d.mcap")
    for i in range(5):
        log.write("/status", 0.1 * i, {"i": i})
    log.sync()
    got = read_contents(tmp_path / "d.mcap")
    assert got.messages == {"/status": [{"i": i} for i in range(5)]}
    assert got.note.startswith("truncated after 5 messages: cut at byte")
    log.write("/status", 1.0, {"i": 5})
    log.close()
    assert len(read_contents(tmp_path / "d.mcap").messages["/status"]) == 6


def test_recover_rebuilds_a_cut_index_but_never_rewrites_around_damage(small, tmp_path,
                                                                       capsys):
    out = log_dir(small, tmp_path, small.data[:small.data_end + 40])  # cut in the summary
    shutil.copy(small.out / "summary.json", out)
    assert cli(["recover", str(out)]) == 0
    with open(out / "data.mcap", "rb") as f:  # indexed again, every message there
        reader = make_reader(f)
        assert sum(reader.get_summary().statistics.channel_message_counts.values()) == 52
    assert read_contents(out / "data.mcap").index == ""
    capsys.readouterr()
    assert cli(["check", str(out)]) == 0 and "note:" not in capsys.readouterr().out
    data = bytearray(small.data)
    data[_chunk(small, 2)[0] + 9 + 60] ^= 0xFF
    damaged = log_dir(small, tmp_path, bytes(data), "damaged")
    shutil.copy(small.out / "summary.json", damaged)
    assert cli(["recover", str(damaged)]) == 2  # a clean rewrite would hide the damage
    assert "no killed run to recover" in capsys.readouterr().err
    assert (damaged / "data.mcap").read_bytes() == bytes(data)
