"""Issue 16's faults around a run: a recording that fails to build, read-only and missing paths,
SIGINT at random instants, an internal error, and the inter-sample bounds of the log's own
/certificate. Each asserts the exit code, the message and what is kept."""

import io
import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import Writer
from signals import ROOT, signal_at_random

import scenarios.runner as runner
from scenarios import catalog, schema
from scenarios.between import check_between
from scenarios.between_bounds import between_record
from scenarios.cli import main as cli
from scenarios.logcheck import recomputed_certificate, resolved_of
from scenarios.runlog.mcap import read_contents
from scenarios.runlog.rundir import staging_dir

CLI = [sys.executable, "-m", "scenarios.cli"]


def lip_file(tmp_path: Path, duration: float, rerun: bool = False) -> Path:
    path = tmp_path / "lip.toml"
    path.write_text(schema.dumps(schema.override(catalog.load("lip-worst-case"), {
        "duration": duration, "record.rerun": rerun})))
    return path


def _short_run(tmp_path_factory, name: str, duration: float, label: str) -> Path:
    out = tmp_path_factory.mktemp("runfaults") / label
    runner.run(schema.override(catalog.load(name), {
        "duration": duration, "record.rerun": False}), out, quiet=True)
    return out


@pytest.fixture(scope="module")
def linear(tmp_path_factory):
    return _short_run(tmp_path_factory, "lip-worst-case", 0.5, "linear")


@pytest.fixture(scope="module")
def stand(tmp_path_factory):
    """A 0.3 s MuJoCo stand: its log has the 1 ms states and the inter-sample bounds."""
    return _short_run(tmp_path_factory, "stand", 0.3, "stand")


# --- a recording that fails ----------------------------------------------------------------


def test_a_recording_that_fails_leaves_the_run_in_place_and_says_so(tmp_path, monkeypatch,
                                                                    capsys):
    import scenarios.runlog.rerun as rerun

    def failing(rec, run_dir):
        raise RuntimeError("injected recording failure")

    monkeypatch.setattr(rerun, "log_run", failing)  # write_rrd has opened its file by then
    out = tmp_path / "rec"
    assert cli(["run", str(lip_file(tmp_path, 0.5, rerun=True)), "--out", str(out),
                "--quiet"]) == 2
    printed = capsys.readouterr()
    assert printed.err == (f"boundwalk: the recording of {out} failed (RuntimeError: injected "
                           f"recording failure); its data.mcap and summary.json are complete "
                           f"(`boundwalk recover {out}` builds it again)\n")
    assert "passed: True" in printed.out and "recording:" not in printed.out
    assert sorted(p.name for p in out.iterdir()) == ["data.mcap", "scenario.toml",
                                                      "summary.json"]
    assert not staging_dir(out).exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "complete" and summary["passed"]
    assert summary["recording"] == {"status": "failed",
                                    "error": "RuntimeError: injected recording failure"}
    assert cli(["check", str(out)]) == 0  # the log is whole
    assert cli(["view", str(out)]) == 2
    assert "(building it failed: RuntimeError: injected recording failure; `boundwalk " \
           "recover" in capsys.readouterr().err
    monkeypatch.undo()
    capsys.readouterr()
    assert cli(["recover", str(out)]) == 0
    assert (out / "recording.rrd").stat().st_size > 0
    assert json.loads((out / "summary.json").read_text())["recording"] == {"status": "written"}
    capsys.readouterr()
    assert cli(["recover", str(out)]) == 2
    assert "no killed run to recover" in capsys.readouterr().err


@pytest.mark.parametrize(("violations", "code"), [(0, 2), (3, 1)])
def test_a_failed_recording_exits_2_unless_the_controller_failed(monkeypatch, capsys, tmp_path,
                                                                 violations, code):
    summary = {"passed": not violations, "status": "complete", "ticks": 10, "fell": False,
               "assumption_violations": 0, "timing": {"real_time_factor": 1.0},
               "variables": {"c_x": {"max_error": 1.0, "bound": 1.0, "utilisation": 1.0,
                                     "violations": violations}},
               "recording": {"status": "failed", "error": "RuntimeError: x"}}
    monkeypatch.setattr(runner, "run", lambda *a, **kw: summary)
    assert cli(["run", "lip-worst-case", "--out", str(tmp_path / "o"), "--quiet"]) == code
    assert "the recording of" in capsys.readouterr().err


# --- read-only and missing paths -------------------------------------------------------------


def read_only(directory: Path, argv: list[str]) -> subprocess.CompletedProcess:
    """The CLI run with ``directory`` read-only: by its mode for a user; for root (whom modes do
    not stop) as a read-only bind mount in a mount namespace of its own."""
    if os.geteuid() != 0:
        mode = directory.stat().st_mode
        directory.chmod(0o555)
        try:
            return subprocess.run([*CLI, *argv], cwd=ROOT, capture_output=True, text=True,
                                  timeout=300)
        finally:
            directory.chmod(mode)
    if not shutil.which("unshare"):
        pytest.skip("root without unshare: no read-only directory to be had")
    script = 'mount --bind "$0" "$0" && mount -o remount,bind,ro "$0" && exec "$@"'
    got = subprocess.run(["unshare", "-m", "sh", "-c", script, str(directory), *CLI, *argv],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    if got.returncode and ("unshare:" in got.stderr or "mount:" in got.stderr):
        pytest.skip(f"no private read-only mount here: {got.stderr.strip()}")
    return got


READ_ONLY = ("Read-only file system", "Permission denied")


def test_a_run_into_a_read_only_directory_is_one_line_and_writes_nothing(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    got = read_only(ro, ["run", str(lip_file(tmp_path, 0.5)), "--out", str(ro / "run"),
                         "--quiet"])
    assert got.returncode == 2 and got.stderr.count("\n") == 1, got.stderr
    assert got.stderr.startswith(f"boundwalk: {ro}") and any(r in got.stderr for r in READ_ONLY)
    assert list(ro.iterdir()) == []


def test_a_read_only_log_is_still_checked(linear, stand, tmp_path):
    for run in (linear, stand):
        copy = tmp_path / run.name
        shutil.copytree(run, copy)
        got = read_only(copy, ["check", str(copy)])
        assert got.returncode == 0 and "check: passed" in got.stdout, got.stderr
    assert "between.json not written" in got.stdout and "between the instants" in got.stdout
    assert not (copy / "between.json").exists()


def test_recovering_a_read_only_killed_run_is_one_line_and_keeps_it(linear, tmp_path):
    parent = tmp_path / "ro"
    staging = staging_dir(parent / "run")
    shutil.copytree(linear, staging)
    (staging / "summary.json").unlink()
    data = (staging / "data.mcap").read_bytes()
    (staging / "data.mcap").write_bytes(data[: len(data) // 2])
    before = {p.name: p.read_bytes() for p in staging.iterdir()}
    got = read_only(parent, ["recover", str(parent / "run")])
    assert got.returncode == 2 and got.stderr.count("\n") == 1, got.stderr
    assert got.stderr.startswith(f"boundwalk: {parent}") and any(r in got.stderr
                                                                  for r in READ_ONLY)
    assert {p.name: p.read_bytes() for p in staging.iterdir()} == before
    assert sorted(p.name for p in parent.iterdir()) == ["run.incomplete"]


def test_missing_paths_are_one_line_each(linear, tmp_path, capsys):
    def refused(argv, message):
        assert cli(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and message in err, err

    refused(["recover", str(tmp_path / "none")], f"{tmp_path / 'none'}: no such run directory")
    nolog = tmp_path / "nolog"
    nolog.mkdir()
    shutil.copy(linear / "scenario.toml", nolog)
    refused(["check", str(nolog)], f"{nolog}: missing data.mcap")
    (nolog / "data.mcap").mkdir()  # a directory where a file goes
    refused(["check", str(nolog)], f"{nolog / 'data.mcap'}: Is a directory")
    staging = staging_dir(tmp_path / "killed")
    staging.mkdir()
    shutil.copy(linear / "scenario.toml", staging)
    refused(["recover", str(tmp_path / "killed")], "missing data.mcap, nothing to recover")
    deep = tmp_path / "a" / "b" / "run"  # missing parents of --out are made
    assert cli(["run", str(lip_file(tmp_path, 0.2)), "--out", str(deep), "--quiet"]) == 0
    assert (deep / "data.mcap").exists()


def test_an_internal_error_is_exit_2_never_1(monkeypatch, capsys):
    import scenarios.commands

    def boom():
        raise RuntimeError("injected bug")

    monkeypatch.setattr(scenarios.commands, "_list", boom)
    assert cli(["list"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.splitlines()[-1] == (
        "boundwalk: internal error (RuntimeError: injected bug); this is a bug, the traceback "
        "above says where")


# --- SIGINT at random instants -------------------------------------------------------------


@pytest.mark.parametrize("seed", [11, 12])
def test_sigint_at_a_random_instant_closes_the_log_with_every_tick_reported(tmp_path, capsys,
                                                                            seed):
    out = tmp_path / "int"
    code, reported = signal_at_random([*CLI, "run", str(lip_file(tmp_path, 600.0)), "--out",
                                       str(out)], seed, wait=1.0, sig=signal.SIGINT)
    assert code == 130 and not staging_dir(out).exists()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["ticks"] >= round(reported / 0.01) > 0
    with open(out / "data.mcap", "rb") as f:  # indexed: closed consistently
        ticks = [json.loads(m.data)["tick"] for _, _, m in
                 make_reader(f).iter_messages(topics=["/feedback"])]
    assert ticks == list(range(summary["ticks"]))
    assert cli(["check", str(out)]) == 2
    assert "the run was interrupted after" in capsys.readouterr().err


# --- the inter-sample bounds in the log's own /certificate ---------------------------------


def test_the_certificate_carries_the_inter_sample_bounds(stand, linear):
    cert = read_contents(stand / "data.mcap", ["/certificate"]).messages["/certificate"][0]
    sc = resolved_of(stand)
    assert cert["between"] == between_record(sc, recomputed_certificate(sc))
    assert set(cert["between"]["bounds"]) == {"c", "cdot", "xi", "pc"}
    # the bound over a period is the sampled one or above, and the one the 1 ms check applies
    result = check_between(stand)
    for key in ("c", "cdot", "xi"):
        assert cert["between"]["bounds"][key] >= cert["bounds"][key]
        assert result.variables[f"{key}_y"]["bound"] == cert["between"]["bounds"][key]
    assert result.deviation == cert["between"]["deviation"]
    linear_cert = read_contents(linear / "data.mcap").messages["/certificate"][0]
    assert linear_cert["between"] is None  # the exact plant flows under its held input


def _drop_metadata(path: Path) -> None:
    """Copy an MCAP record by record without its metadata (a log from before the hash)."""
    src = path.read_bytes()
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        for rec in StreamReader(io.BytesIO(src)).records:
            if isinstance(rec, Schema):
                w.register_schema(rec.name, rec.encoding, rec.data)
            elif isinstance(rec, Channel):
                w.register_channel(rec.topic, rec.message_encoding, rec.schema_id)
            elif isinstance(rec, Message):
                w.add_message(rec.channel_id, rec.log_time, rec.data, rec.publish_time)
        w.finish()


def test_an_edit_only_the_inter_sample_bounds_see_is_a_mismatch(stand, tmp_path, capsys):
    edited = tmp_path / "edited"
    shutil.copytree(stand, edited)
    _drop_metadata(edited / "data.mcap")
    assert cli(["check", str(edited)]) == 0
    capsys.readouterr()
    text = (edited / "scenario.toml").read_text()
    key = "wbc_impulse" if "wbc_impulse" in text else "wbc_instantaneous"
    line = next(ln for ln in text.splitlines() if ln.startswith(f"{key} = "))
    value = float(line.split("=")[1])
    (edited / "scenario.toml").write_text(text.replace(line, f"{key} = {value * 2!r}"))
    assert cli(["check", str(edited)]) == 2  # u_peak and the sampled bounds do not move
    err = capsys.readouterr().err
    field = "impulse" if key == "wbc_impulse" else "deviation"
    assert err.count("\n") == 1 and f"does not match data.mcap: between.{field}" in err
