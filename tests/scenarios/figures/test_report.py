"""`boundwalk report`: the plots of one recorded run and the numbers behind them.

The report's numbers are checked against the raw ``/feedback`` messages of the MCAP log, with
the tracking-error rows of the thesis written out here (4.9-4.14: c, cdot and the DCM
xi = c + cdot / omega of P->CCdot) rather than taken from the code that writes the report.
"""

import argparse
import csv
import json
import shutil

import numpy as np
import pytest

from scenarios import catalog, schema
from scenarios.figures import report
from scenarios.runlog.mcap import McapLog, read_mcap
from scenarios.runner import run


def pcc_rows(omega):
    """L of each state error of P->CCdot: c, cdot and the DCM c + cdot / omega (4.9-4.14)."""
    return {"c": (1.0, 0.0), "cdot": (0.0, 1.0), "xi": (1.0, 1.0 / omega)}


@pytest.fixture(scope="module")
def lip(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "run"
    lip = schema.override(catalog.load("lip-worst-case"), {"duration": 2.0,
                                                           "record.rerun": False})
    summary = run(lip, out, quiet=True)
    files = report.make_report(out)
    return out, summary, files


def test_every_file_is_written_into_run_dir_report(lip):
    out, _, files = lip
    names = {p.name for p in files}
    assert names == {"errors_vs_time.png", "errors_vs_time.csv", "fig5.10_cumulated_time.png",
                     "fig5.10_cumulated_time.json", "top_view.png", "top_view.json",
                     "report.json"}
    for p in files:
        assert p.parent == out / "report"
        assert p.stat().st_size > 100
    for p in files:
        if p.suffix == ".png":
            assert p.read_bytes()[:4] == b"\x89PNG"
            assert p.with_suffix(".csv").exists() or p.with_suffix(".json").exists()


def _feedback(out):
    msgs, note = read_mcap(out / "data.mcap")
    assert note == ""
    return msgs


def test_error_series_are_the_logged_errors_and_bounds(lip):
    out, _, _ = lip
    msgs = _feedback(out)
    fb, cert = msgs["/feedback"], msgs["/certificate"][0]
    with open(out / "report" / "errors_vs_time.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(fb) + 1  # the state after the last tick is checked too
    last = rows[-1]
    assert last["pc_x"] == "" and float(last["t"]) == pytest.approx(fb[-1]["t"] + 0.01)
    e_end = np.array(fb[-1]["x"]["x_next"]) - np.array(fb[-1]["x"]["x_ref_next"])
    assert float(last["c_x"]) == pytest.approx(e_end[0], abs=1e-15)
    assert json.loads((out / "report" / "report.json").read_text())["model"] == "pcc"
    scen = schema.load(out / "scenario.toml")
    lrows = pcc_rows(scen.omega)
    for i in (0, 17, len(fb) - 1):
        for a in ("x", "y"):
            e = np.array(fb[i][a]["x"]) - np.array(fb[i][a]["x_ref"])
            for key, r in lrows.items():
                assert float(rows[i][f"{key}_{a}"]) == pytest.approx(e @ np.array(r), abs=1e-15)
            assert float(rows[i][f"pc_{a}"]) == pytest.approx(fb[i][a]["u"] - fb[i][a]["u_ref"],
                                                              abs=1e-15)
        assert float(rows[i]["t"]) == pytest.approx(fb[i]["t"])
    for key, b in cert["bounds"].items():
        assert float(rows[0][f"bound_{key}"]) == b


def test_cumulated_time_fig_5_10(lip):
    out, summary, _ = lip
    d = json.loads((out / "report" / "fig5.10_cumulated_time.json").read_text())
    s = np.array(d["s"])
    assert s[0] == 0.0 and s[-1] == 1.0
    # every tracking-error variable (the membership gauge of Z, "Z_*", is not a tracking error)
    assert set(d["variables"]) == {k for k in summary["variables"] if not k.startswith("Z_")}
    for name, v in d["variables"].items():
        frac = np.array(v["fraction"])
        assert frac[0] == 1.0
        assert np.all(np.diff(frac) <= 0)
        assert np.all((frac >= 0) & (frac <= 1))
        # the same utilisation as the run's own check, and never above the bound
        assert v["max_utilisation"] == pytest.approx(summary["variables"][name]["utilisation"],
                                                     rel=1e-12)
        assert v["above_bound"] == 0
        below = s > v["max_utilisation"]
        assert np.all(frac[below] == 0)
    # the fractions counted afresh from the log: state errors at every tick and after the last
    # one (x_next), the input error at every tick
    msgs = _feedback(out)
    fb, bounds = msgs["/feedback"], msgs["/certificate"][0]["bounds"]
    omega = schema.load(out / "scenario.toml").omega
    for a in ("x", "y"):
        x = np.array([m[a]["x"] for m in fb] + [fb[-1][a]["x_next"]])
        x_ref = np.array([m[a]["x_ref"] for m in fb] + [fb[-1][a]["x_ref_next"]])
        errors = {k: (x - x_ref) @ np.array(r) for k, r in pcc_rows(omega).items()}
        errors["pc"] = np.array([m[a]["u"] - m[a]["u_ref"] for m in fb])
        for key, e in errors.items():
            rel = np.abs(e) / bounds[key]
            want = [np.count_nonzero(rel >= level) / len(rel) for level in s]
            np.testing.assert_allclose(d["variables"][f"{key}_{a}"]["fraction"], want,
                                       rtol=0, atol=1e-15)
    # the worst-case sequence drives the x-axis cCoP error to its bound
    assert d["variables"]["pc_x"]["max_utilisation"] == pytest.approx(1.0, abs=1e-9)


def test_top_view_paths_and_absent_supports(lip):
    out, _, _ = lip
    d = json.loads((out / "report" / "top_view.json").read_text())
    fb = _feedback(out)["/feedback"]
    omega = schema.load(out / "scenario.toml").omega
    com, dcm, pc = (np.array(d["paths"][k]) for k in ("CoM", "DCM", "cCoP realised"))
    assert com.shape == (len(fb), 2)
    i = 11
    np.testing.assert_allclose(com[i], [fb[i]["x"]["x"][0], fb[i]["y"]["x"][0]])
    np.testing.assert_allclose(dcm[i], [fb[i][a]["x"][0] + fb[i][a]["x"][1] / omega
                                        for a in ("x", "y")])
    np.testing.assert_allclose(pc[i], [fb[i]["x"]["u"], fb[i]["y"]["u"]])
    assert d["supports"] == {"nominal": [], "tightened": []}
    assert d["footsteps"] == []


def test_supports_and_footsteps_are_drawn_when_logged(lip, tmp_path):
    out, _, _ = lip
    run2 = tmp_path / "with_feet"
    run2.mkdir()
    shutil.copy(out / "scenario.toml", run2 / "scenario.toml")
    msgs = _feedback(out)
    log = McapLog(run2 / "data.mcap")
    log.write("/certificate", 0.0, msgs["/certificate"][0])
    foot = [[-0.1, -0.05], [0.1, -0.05], [0.1, 0.05], [-0.1, 0.05]]
    shrunk = [[-0.08, -0.03], [0.08, -0.03], [0.08, 0.03], [-0.08, 0.03]]
    right = [[x, y - 0.1] for x, y in foot]  # the foot of the second step
    # the plan: (0, 0) then (0, -0.1) are taken, re-planned by millimetres; (0.3, 0.1) is planned
    # ahead and then next, but the walk stops (re-planned to (0, 0)) before it is stood on
    fb = msgs["/feedback"]
    for i, m in enumerate(fb):
        log.write("/feedback", m["t"], m)
        if m["tick"] % 50 == 0:
            stage = 4 * i // len(fb)
            feet = [foot, right][:1 + (stage > 0)]
            log.write("/supports", m["t"], {"t": m["t"], "nominal": feet, "tightened": [shrunk]})
            plan = [[[0.0, 1e-3 * (i % 3)], [0.0, -0.1]], [[0.0, -0.1], [0.3, 0.1]],
                    [[0.3, 0.1]], [[0.0, 0.0]]][stage]
            log.write("/footsteps", m["t"], {"t": m["t"], "positions": plan})
    log.close()
    files = report.make_report(run2, tmp_path / "rep")
    assert all(p.parent == tmp_path / "rep" for p in files)
    d = json.loads((tmp_path / "rep" / "top_view.json").read_text())
    assert d["supports"]["nominal"] == [foot, right]  # repeated polygons drawn once
    assert d["supports"]["tightened"] == [shrunk]
    steps = np.array(d["footsteps"])
    # one point per step taken (not per re-plan), none planned beyond the walk's last step
    assert steps.shape == (3, 2)
    assert abs(steps[0, 0]) < 1e-12 and abs(steps[0, 1]) < 3e-3
    np.testing.assert_allclose(steps[1:], [[0.0, -0.1], [0.0, 0.0]])
    # the drawing: one label per footstep, and the y-range is the drawn things' (plus margins)
    from scenarios.figures import report_data, report_draw

    rd = report_data.load_run(run2)
    fig = report_draw.top_view(rd, report_data.top_view_data(rd))
    ax = fig.axes[0]
    assert sorted(t.get_text() for t in ax.texts) == ["0", "1", "2"]
    ys = np.concatenate([np.ravel(np.asarray(line.get_ydata(), dtype=float))
                         for line in ax.lines])
    assert np.ptp(ax.get_ylim()) < 1.25 * np.ptp(ys)


def test_cli_report_and_bad_run_dir(lip, tmp_path, capsys):
    out, _, _ = lip
    parser = argparse.ArgumentParser()
    report.add_commands(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["report", str(out), "--out", str(tmp_path / "cli")])
    assert args.func(args) == 0
    assert (tmp_path / "cli" / "fig5.10_cumulated_time.png").exists()
    args = parser.parse_args(["report", str(tmp_path / "nothing")])
    assert args.func(args) == 2
    assert "missing scenario.toml" in capsys.readouterr().err
    with pytest.raises(report.ReportError):
        report.make_report(tmp_path / "nothing")
