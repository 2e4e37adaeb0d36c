"""Issue 16 on the exact linear plant: run directories, exit codes, interruption, kills, recovery,
self-contained logs, cut files. Each fault asserts the exit code, the message and what is kept."""

import hashlib
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer

import scenarios.runner as runner
from scenarios import catalog, schema
from scenarios.cli import main as cli
from scenarios.runlog.mcap import read_contents, read_mcap
from scenarios.runlog.rundir import RunDirError, RunLock, staging_dir

ROOT = Path(__file__).resolve().parents[2]
RERUN = Path(sys.executable).parent / "rerun"
CLI = [sys.executable, "-m", "scenarios.cli"]


def lip(duration: float = 2.0, **fields):
    return schema.override(catalog.load("lip-worst-case"), {"duration": duration, **fields})


def lip_file(tmp_path: Path, duration: float, rerun: bool = True) -> Path:
    path = tmp_path / "lip.toml"
    path.write_text(schema.dumps(lip(duration, **{"record.rerun": rerun})))
    return path


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    out = tmp_path_factory.mktemp("trust") / "run"
    return out, runner.run(lip(2.0), out, quiet=True)


# --- run directories -----------------------------------------------------------------------


def test_a_complete_run_says_so_and_leaves_no_staging_or_lock(done):
    out, summary = done
    assert summary["status"] == "complete" and summary["ticks"] == 200
    assert sorted(p.name for p in out.parent.iterdir()) == ["run"]  # no .incomplete, no .lock
    assert json.loads((out / "summary.json").read_text())["status"] == "complete"


def test_an_existing_run_is_refused_unless_forced_which_replaces_it_whole(done, tmp_path,
                                                                          capsys):
    out = tmp_path / "r"
    shutil.copytree(done[0], out)
    (out / "stale.txt").write_text("from an older run")
    before = (out / "data.mcap").read_bytes()
    path = lip_file(tmp_path, 1.0, rerun=False)
    assert cli(["run", str(path), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists and is not empty" in err and "--force" in err
    assert (out / "data.mcap").read_bytes() == before  # untouched
    assert cli(["run", str(path), "--out", str(out), "--quiet", "--force"]) == 0
    printed = capsys.readouterr().out
    # replaced whole: no recording (this run made none), no stale file, and none printed
    assert sorted(p.name for p in out.iterdir()) == ["data.mcap", "scenario.toml",
                                                      "summary.json"]
    assert "recording:" not in printed
    assert json.loads((out / "summary.json").read_text())["ticks"] == 100


def test_a_file_where_the_run_directory_goes_is_refused(tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    assert cli(["run", str(lip_file(tmp_path, 0.5, False)), "--out", str(tmp_path / "f"),
                "--quiet", "--force"]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


def test_a_second_writer_is_refused_while_the_first_holds_the_lock(tmp_path, capsys):
    out = tmp_path / "busy"
    with RunLock(out):
        assert cli(["run", str(lip_file(tmp_path, 0.5, False)), "--out", str(out),
                    "--quiet"]) == 2
        err = capsys.readouterr().err
        assert f"another run is writing it (pid {os.getpid()}" in err
        assert not out.exists() and not staging_dir(out).exists()
    # the lock is gone with its holder: the same run now goes through
    assert cli(["run", str(lip_file(tmp_path, 0.5, False)), "--out", str(out), "--quiet"]) == 0


def test_concurrent_runs_into_one_directory_one_wins_the_other_is_refused(tmp_path):
    path = lip_file(tmp_path, 200.0, rerun=False)
    out = tmp_path / "both"
    procs = [subprocess.Popen([*CLI, "run", str(path), "--out", str(out), "--quiet"],
                              cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True) for _ in range(2)]
    results = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    assert any("another run is writing it" in err or "exists and is not empty" in err
               for _, err in results)
    with open(out / "data.mcap", "rb") as f:  # the winner's log, indexed and whole
        assert sum(1 for _ in make_reader(f).iter_messages(topics=["/feedback"])) == 20000
    assert cli(["check", str(out)]) == 0


# --- interruption, crashes, kills ----------------------------------------------------------


def interrupt_at(monkeypatch, tick_index: int) -> None:
    """SIGINT to this process as the linear plant logs feedback tick ``tick_index``."""
    tick = runner._linear_tick

    def interrupting(ctx, i, logs):
        if i == tick_index:
            os.kill(os.getpid(), signal.SIGINT)
        return tick(ctx, i, logs)

    monkeypatch.setattr(runner, "_linear_tick", interrupting)


def test_sigint_stops_at_a_tick_and_the_log_says_interrupted(tmp_path, monkeypatch, capsys):
    interrupt_at(monkeypatch, 120)
    out = tmp_path / "int"
    # what the process had before the run (a background job of a script inherits SIG_IGN)
    handler_before = signal.getsignal(signal.SIGINT)
    assert cli(["run", str(lip_file(tmp_path, 5.0)), "--out", str(out), "--quiet"]) == 130
    err = capsys.readouterr().err
    assert "interrupted after 121 feedback ticks" in err and err.count("\n") == 1
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["ticks"] == 121
    assert not summary["passed"]
    msgs, note = read_mcap(out / "data.mcap")
    assert note == "" and len(msgs["/feedback"]) == 121
    assert msgs["/status"] == [{"status": "interrupted", "ticks": 121, "n_ticks": 500,
                                "fell": False, "error": "", "signal": "SIGINT"}]
    verify = subprocess.run([str(RERUN), "rrd", "verify", str(out / "recording.rrd")],
                            capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr
    assert cli(["check", str(out)]) == 2
    printed = capsys.readouterr()
    assert "the run was interrupted after 121 of 500 ticks" in printed.err
    assert "check: INCOMPLETE" in printed.out
    assert signal.getsignal(signal.SIGINT) is handler_before  # restored


def test_sigterm_of_a_cli_run_exits_130_with_the_log_closed(tmp_path):
    out = tmp_path / "term"
    proc = subprocess.Popen([*CLI, "run", str(lip_file(tmp_path, 600.0, False)), "--out",
                             str(out), "--quiet"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    _wait_for_data(staging_dir(out) / "data.mcap", proc)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) == 130
    assert "interrupted after" in proc.stderr.read()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and 0 < summary["ticks"] < 60000
    with open(out / "data.mcap", "rb") as f:  # indexed: the summary section is whole
        n = sum(1 for _ in make_reader(f).iter_messages(topics=["/feedback"]))
    assert n == summary["ticks"]


def _wait_for_data(path: Path, proc, size: int = 600_000) -> None:
    """Until ``path`` holds a few flushed chunks (the run is in its loop)."""
    deadline = time.monotonic() + 120
    while not (path.exists() and path.stat().st_size > size):
        assert proc.poll() is None, proc.stderr.read()
        assert time.monotonic() < deadline
        time.sleep(0.05)


def test_sigkill_leaves_an_incomplete_log_that_recover_finishes(tmp_path, capsys):
    out = tmp_path / "killed"
    proc = subprocess.Popen([*CLI, "run", str(lip_file(tmp_path, 600.0)), "--out", str(out),
                             "--quiet"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    staging = staging_dir(out)
    _wait_for_data(staging / "data.mcap", proc)
    proc.kill()
    proc.wait(timeout=60)
    assert not out.exists()
    read_before = read_contents(staging / "data.mcap", ["/feedback"])
    n = len(read_before.messages["/feedback"])
    assert n > 1000 and not read_before.data_complete
    # check on the run directory and on the staging directory: incomplete, exit 2
    assert cli(["check", str(out)]) == 2
    assert "boundwalk recover" in capsys.readouterr().err
    assert cli(["check", str(staging)]) == 2
    assert "the run was killed" in capsys.readouterr().err
    # a new run into the same --out does not silently drop the killed run's log
    assert cli(["run", str(lip_file(tmp_path, 0.5, False)), "--out", str(out), "--quiet"]) == 2
    assert "a killed run's log" in capsys.readouterr().err
    assert cli(["recover", str(out)]) == 0
    assert f"({n} feedback ticks, status killed)" in capsys.readouterr().out
    assert not staging.exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "killed" and summary["ticks"] == n and not summary["passed"]
    from channel_check import validate_channels

    assert "/status" in validate_channels(out / "data.mcap", limit=50)  # schemas kept, too
    with open(out / "data.mcap", "rb") as f:  # rewritten with an index: every tick kept
        reader = make_reader(f)
        assert reader.get_summary().statistics.channel_message_counts
        assert sum(1 for _ in reader.iter_messages(topics=["/feedback"])) == n
    verify = subprocess.run([str(RERUN), "rrd", "verify", str(out / "recording.rrd")],
                            capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr
    assert cli(["check", str(out)]) == 2  # recovered, still not a complete run
    assert "the run was killed after" in capsys.readouterr().err
    assert cli(["recover", str(out)]) == 2
    assert "no killed run to recover" in capsys.readouterr().err


def test_a_run_that_raises_in_the_loop_is_crashed_with_its_error(tmp_path, monkeypatch,
                                                                 capsys):
    tick = runner._linear_tick

    def failing(ctx, i, logs):
        if i == 50:
            raise FloatingPointError("injected")
        return tick(ctx, i, logs)

    monkeypatch.setattr(runner, "_linear_tick", failing)
    out = tmp_path / "crash"
    assert cli(["run", str(lip_file(tmp_path, 1.0)), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err == (f"boundwalk: the run crashed: FloatingPointError: injected (log kept in "
                   f"{out})\n")
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "crashed" and summary["ticks"] == 50
    assert summary["error"] == "FloatingPointError: injected" and not summary["passed"]
    assert len(read_mcap(out / "data.mcap")[0]["/feedback"]) == 50
    assert (out / "recording.rrd").exists()
    assert cli(["check", str(out)]) == 2
    assert "the run was crashed after 50 of 100 ticks: FloatingPointError: injected" in (
        capsys.readouterr().err)


# --- self-contained logs -------------------------------------------------------------------


def test_the_log_carries_its_scenario_hash_versions_and_certificate(done):
    out, _ = done
    log = read_contents(out / "data.mcap")
    text = (out / "scenario.toml").read_text()
    header = log.metadata["boundwalk.scenario"]
    assert header["toml"] == text
    assert header["sha256"] == hashlib.sha256(text.encode()).hexdigest()
    versions = log.metadata["boundwalk.versions"]
    assert versions["numpy"] and versions["mcap"] and versions["python"]
    cert = log.messages["/certificate"][0]
    assert cert["tau"] == 0.01 and cert["model"] == "pcc" and cert["bounds"]["pc"] > 0


@pytest.mark.parametrize(("old", "new"), [("wbc_budget = 0.0", "wbc_budget = 0.05"),
                                          ("tau = 0.01", "tau = 0.02")])
def test_an_edited_scenario_is_a_mismatch_never_a_pass(done, tmp_path, capsys, old, new):
    edited = tmp_path / "edited"
    shutil.copytree(done[0], edited)
    text = (edited / "scenario.toml").read_text()
    assert old in text
    (edited / "scenario.toml").write_text(text.replace(old, new))
    assert cli(["check", str(edited)]) == 2
    err = capsys.readouterr().err
    assert "scenario.toml does not match data.mcap" in err and err.count("\n") == 1


def test_without_the_hash_the_logged_certificate_still_catches_the_edit(done, tmp_path,
                                                                       capsys):
    edited = tmp_path / "nohash"
    shutil.copytree(done[0], edited)
    _rewrite(edited / "data.mcap", drop_metadata=True)
    assert cli(["check", str(edited)]) == 0
    text = (edited / "scenario.toml").read_text().replace("wbc_budget = 0.0",
                                                          "wbc_budget = 0.05")
    (edited / "scenario.toml").write_text(text)
    assert cli(["check", str(edited)]) == 2
    assert "does not match data.mcap: u_peak 0.06" in capsys.readouterr().err


def test_a_logged_error_beyond_its_bound_is_a_violation(done, tmp_path, capsys):
    bad = tmp_path / "bad"
    shutil.copytree(done[0], bad)
    _rewrite(bad / "data.mcap", bump_tick=100)
    assert cli(["check", str(bad)]) == 1
    assert "check: FAILED" in capsys.readouterr().out


def _rewrite(path: Path, drop_metadata: bool = False, bump_tick: int | None = None) -> None:
    """Copy an MCAP record by record, leaving out its metadata or moving one tick's state."""
    src = path.read_bytes()
    tmp = path.with_suffix(".tmp")
    with open(tmp, "wb") as f:
        w = Writer(f)
        w.start()
        seen = 0
        for rec in StreamReader(io.BytesIO(src)).records:
            if isinstance(rec, Schema):
                w.register_schema(rec.name, rec.encoding, rec.data)
            elif isinstance(rec, Channel):
                w.register_channel(rec.topic, rec.message_encoding, rec.schema_id)
            elif isinstance(rec, Metadata) and not drop_metadata:
                w.add_metadata(rec.name, rec.metadata)
            elif isinstance(rec, Message):
                data = rec.data
                msg = json.loads(data)
                if bump_tick is not None and msg.get("tick") == bump_tick and "x" in msg:
                    msg["x"]["x"][0] += 0.5
                    data = json.dumps(msg).encode()
                    seen += 1
                w.add_message(rec.channel_id, rec.log_time, data, rec.publish_time)
        w.finish()
    assert bump_tick is None or seen == 1
    tmp.replace(path)


# --- cut files -----------------------------------------------------------------------------


def test_a_file_cut_inside_its_summary_section_reads_whole(done, tmp_path):
    data = (done[0] / "data.mcap").read_bytes()
    full = read_contents(done[0] / "data.mcap")
    assert full.data_complete and full.note == "" and len(full.messages["/feedback"]) == 200
    # the footer (opcode, length, summary_start, summary_offset_start, crc) before the magic
    summary_start = int.from_bytes(data[-28:-20], "little")
    assert 0 < summary_start < len(data) - 28
    p = tmp_path / "cut.mcap"
    for cut in range(summary_start, len(data), 37):  # every part of the summary and footer
        p.write_bytes(data[:cut])
        assert read_mcap(p) == (full.messages, ""), cut
    # a cut inside the data section: every complete chunk before it, with a note (a chunk per
    # tick: cut in the end record, all of them; half way, the ticks of the first half)
    p.write_bytes(data[: summary_start - 3])
    msgs, note = read_mcap(p)
    assert note.startswith("truncated after 202 messages") and len(msgs["/feedback"]) == 200
    p.write_bytes(data[: summary_start // 2])
    msgs, note = read_mcap(p)
    n = len(msgs["/feedback"])
    assert note.startswith(f"truncated after {n + 1} messages") and 50 < n < 150
    assert msgs["/feedback"] == full.messages["/feedback"][:n]


def test_a_set_up_failure_leaves_no_directory(tmp_path, monkeypatch, capsys):
    from controller.errors import BoundwalkError

    def failing(*a, **kw):
        raise BoundwalkError("robot: injected set-up failure")

    monkeypatch.setattr(runner, "run_linear", failing)
    out = tmp_path / "setup"
    assert cli(["run", str(lip_file(tmp_path, 0.5, False)), "--out", str(out), "--quiet"]) == 2
    assert capsys.readouterr().err == "boundwalk: robot: injected set-up failure\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["lip.toml"]  # no run, staging, lock


def test_a_sweep_runs_each_period_into_one_directory_and_an_interrupt_ends_it(
        tmp_path, monkeypatch, capsys):
    sweep = lip(0.5, sweep_tau=[0.01, 0.02], **{"record.rerun": False})
    out = tmp_path / "sweep"
    summary = runner.run(sweep, out, quiet=True)
    assert summary["status"] == "complete" and summary["passed"]
    assert sorted(p.name for p in out.iterdir()) == ["scenario.toml", "summary.json",
                                                      "tau-010ms", "tau-020ms"]
    assert cli(["check", str(out)]) == 0
    with pytest.raises(RunDirError, match="exists and is not empty"):
        runner.run(sweep, out, quiet=True)
    interrupt_at(monkeypatch, 10)
    path = tmp_path / "sweep.toml"
    path.write_text(schema.dumps(sweep))
    assert cli(["run", str(path), "--out", str(out), "--quiet", "--force"]) == 130
    assert "interrupted after 11 feedback ticks" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and not summary["passed"]
    assert [r["status"] for r in summary["sweep"]] == ["interrupted"]  # the next never started
    assert sorted(p.name for p in out.iterdir()) == ["scenario.toml", "summary.json",
                                                      "tau-010ms"]
    capsys.readouterr()
    assert cli(["check", str(out)]) == 2


def test_an_edited_summary_changes_no_verdict(done, tmp_path, capsys):
    bad = tmp_path / "bad"
    shutil.copytree(done[0], bad)
    _rewrite(bad / "data.mcap", bump_tick=100)
    summary = json.loads((bad / "summary.json").read_text())
    summary.update(passed=True, bound_violations=0)
    (bad / "summary.json").write_text(json.dumps(summary))
    assert cli(["check", str(bad)]) == 1  # the verdict comes from the log, never the summary
    (bad / "summary.json").unlink()
    assert cli(["check", str(bad)]) == 1


def test_every_message_of_a_linear_run_has_a_real_schema(done):
    from channel_check import validate_channels

    assert validate_channels(done[0] / "data.mcap") == {"/feedback", "/certificate",
                                                          "/status"}


def test_a_schema_refuses_a_field_it_does_not_declare():
    import jsonschema

    from scenarios.runlog.schemas import schema_for

    with pytest.raises(jsonschema.ValidationError, match="'surprise' was unexpected"):
        jsonschema.validate({"status": "complete", "ticks": 1, "n_ticks": 1, "fell": False,
                             "error": "", "signal": "", "surprise": 1}, schema_for("/status"))
