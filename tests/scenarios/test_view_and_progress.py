"""``boundwalk view`` picks the web viewer without a display; the progress bar's real-time factor
is the loop's (issue 18). No viewer is started: the call that would start it is recorded."""

import sys
import urllib.parse

import pytest

import scenarios.commands as commands
from scenarios.cli import main as cli
from scenarios.progress import Progress


@pytest.fixture
def started(monkeypatch, tmp_path):
    """A run directory with a recording, and the command lines the viewer would have run."""
    (tmp_path / "recording.rrd").write_bytes(b"")
    calls = []
    monkeypatch.setattr(commands.subprocess, "call", lambda argv: calls.append(argv) or 0)
    monkeypatch.setattr(sys, "platform", "linux")
    return tmp_path, calls


def test_without_a_display_view_serves_the_web_viewer_and_prints_its_url(started, monkeypatch,
                                                                         capsys):
    run_dir, calls = started
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli(["view", str(run_dir), "--web-port", "9123", "--grpc-port", "9124"]) == 0
    (argv,) = calls
    assert argv[1:] == ["--web-viewer", "--web-viewer-port", "9123", "--port", "9124",
                        str(run_dir / "recording.rrd")]
    out = capsys.readouterr().out
    assert "no display found" in out
    url = next(w for w in out.split() if w.startswith("http://"))
    parsed = urllib.parse.urlparse(url)
    assert parsed.port == 9123
    assert urllib.parse.parse_qs(parsed.query)["url"] == ["rerun+http://127.0.0.1:9124/proxy"]


@pytest.mark.parametrize("variable", ["DISPLAY", "WAYLAND_DISPLAY"])
def test_with_a_display_view_opens_the_native_viewer_unless_web_is_asked(started, monkeypatch,
                                                                         capsys, variable):
    run_dir, calls = started
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setenv(variable, ":0")
    assert cli(["view", str(run_dir)]) == 0
    assert calls[-1][1:] == [str(run_dir / "recording.rrd")]
    assert "http://" not in capsys.readouterr().out
    assert cli(["view", str(run_dir), "--web"]) == 0
    assert "--web-viewer" in calls[-1]
    out = capsys.readouterr().out
    assert "no display found" not in out and "http://127.0.0.1:9090/" in out


def test_a_viewer_that_fails_is_a_bad_input_not_a_controller_failure(started, monkeypatch,
                                                                      capsys):
    run_dir, _ = started
    monkeypatch.setattr(commands.subprocess, "call", lambda argv: 1)  # e.g. the port is taken
    assert cli(["view", str(run_dir), "--web"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exited with code 1" in err


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_the_progress_factor_counts_from_the_loops_start_not_the_set_up():
    clock = Clock()
    progress = Progress(2.0, quiet=True, clock=clock)
    clock.now = 10.0  # 10 s loading the robot and settling it
    assert progress.start() == 10.0
    clock.now = 10.45
    progress.update(0.9)  # 0.9 s simulated in 0.45 s of loop
    assert progress.real_time_factor == pytest.approx(2.0)
    clock.now = 10.5
    progress.update(0.95)  # refreshed every 0.1 simulated seconds only
    assert progress.real_time_factor == pytest.approx(2.0)
    clock.now = 10.6
    progress.update(1.0)  # 1.0 - 0.9 is just below 0.1 in floating point: still a refresh
    assert progress.real_time_factor == pytest.approx(1.0 / 0.6)
