"""``boundwalk compare`` on short real runs, and the Rerun recording read back with Rerun's own
reader (issue 18). Every number compared is recomputed here from what the run itself wrote
(summary.json, data.mcap through the mcap package, scenario.toml), not from compare's code."""

import json
import math
import re
import tomllib

import numpy as np
import pyarrow.parquet as pq
import pytest
import rerun as rr
from mcap.reader import make_reader

import scenarios.runner
from scenarios import catalog, schema
from scenarios.cli import main as cli
from scenarios.progress import Progress

pytestmark = pytest.mark.slow  # MuJoCo closed loops
DURATION = 1.0
STAND_TAU = catalog.load("stand-worst-case").tau  # [s]
WALK_TAU = catalog.load("walk").tau  # [s]


def short(name: str, **overrides):
    return schema.override(catalog.load(name), {"duration": DURATION, **overrides})


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A worst-case stand and a walk (both recorded for Rerun), a stand whose declared WBC
    budget is 0 (so it violates), and each run's last progress bar factor."""
    tmp = tmp_path_factory.mktemp("compare")
    shown = []

    class Spy(Progress):
        def close(self):
            shown.append(self.real_time_factor)
            super().close()

    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(scenarios.runner, "Progress", Spy)
        for name, sc in (("stand", short("stand-worst-case")), ("walk", short("walk")),
                         ("bad", short("stand-worst-case", **{
                             "certificate.wbc_budget": 0.0, "certificate.w_perp": 1e-9,
                             "record.rerun": False}))):
            summary = scenarios.runner.run(sc, tmp / name, quiet=True)
            out[name] = (tmp / name, summary, shown[-1])
    return out


def table_rows(text: str) -> dict[str, list[list[str]]]:
    """Row label (its unit dropped) -> the words of each run's cell, for every '|' line of
    compare's table."""
    rows = {}
    for line in text.splitlines():
        if " |" in line:
            head, *cells = line.split(" |")
            words = head.split()
            if len(words) > 1 and words[-1] in ("m", "m/s", "1"):
                words = words[:-1]
            rows[" ".join(words)] = [c.split() for c in cells]
    return rows


def mcap_wbc_error(run_dir) -> float:
    """max |u - (u_cmd + a^ - n^)| over ticks and axes, read with the mcap package."""
    worst = 0.0
    with open(run_dir / "data.mcap", "rb") as fh:
        for _schema, _channel, message in make_reader(fh).iter_messages(topics=["/feedback"]):
            tick = json.loads(message.data)
            for axis in ("x", "y"):
                a = tick[axis]
                worst = max(worst, abs(a["u"] - (a["u_cmd"] + a["injected"]["a"]
                                                 - a["injected"]["n"])))
    return worst


def test_compare_puts_every_variable_of_two_runs_side_by_side(runs, tmp_path, capsys):
    (stand, s_sum, _), (walk, w_sum, _) = runs["stand"], runs["walk"]
    assert s_sum["passed"] and w_sum["passed"]
    assert cli(["compare", str(stand), str(walk), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    rows = table_rows(out)
    for key in s_sum["variables"]:
        cells = rows[key]
        for summary, cell in zip((s_sum, w_sum), cells, strict=True):
            v = summary["variables"][key]
            max_error, bound, util, viol = map(float, cell)
            assert max_error == pytest.approx(v["max_error"], rel=1e-3)
            assert bound == pytest.approx(v["bound"], rel=1e-3)
            assert util == pytest.approx(v["utilisation"], abs=1e-3)
            assert viol == v["violations"] == 0
    assert re.search(r"^pc_x +m \|", out, re.M) and re.search(r"^cdot_x +m/s \|", out, re.M)
    assert [c[0] for c in rows["verdict"]] == ["passed", "passed"]
    assert [c[0] for c in rows["fell"]] == ["no", "no"]
    for run_dir, summary, cell_err, cell_budget, cell_rtf in zip(
            (stand, walk), (s_sum, w_sum), rows["WBC error max"], rows["WBC budget"],
            rows["real-time factor"], strict=True):
        budget = tomllib.loads((run_dir / "scenario.toml").read_text())["certificate"][
            "wbc_budget"]
        assert float(cell_err[0]) == pytest.approx(mcap_wbc_error(run_dir), rel=1e-3)
        assert float(cell_budget[0]) == pytest.approx(budget, rel=1e-3)
        assert float(cell_rtf[0]) == pytest.approx(summary["timing"]["real_time_factor"],
                                                   abs=0.01)
    assert (tmp_path / "compare.png").stat().st_size > 10_000


def test_the_figure_draws_each_error_against_its_runs_bound(runs):
    from scenarios.compare import load_runs
    from scenarios.figures.compare import compare_figure

    (stand, s_sum, _), (walk, w_sum, _) = runs["stand"], runs["walk"]
    fig = compare_figure(load_runs([stand, walk]))
    panels = {ax.get_title(): ax for ax in fig.axes}
    assert set(panels) == {f"{k} [{u}]" for k, u in (
        ("c_x", "m"), ("c_y", "m"), ("cdot_x", "m/s"), ("cdot_y", "m/s"), ("xi_x", "m"),
        ("xi_y", "m"), ("pc_x", "m"), ("pc_y", "m"), ("Z_x", "1"), ("Z_y", "1"))}
    for title, ax in panels.items():
        key = title.split()[0]
        for n, (summary, tau) in enumerate(((s_sum, STAND_TAU), (w_sum, WALK_TAU))):
            v = summary["variables"][key]
            error = np.asarray(ax.lines[n].get_ydata())
            assert len(error) in (round(DURATION / tau), round(DURATION / tau) + 1)
            assert np.max(np.abs(error)) == pytest.approx(v["max_error"], rel=1e-9)
            bounds = sorted({round(seg[0][1], 15) for seg in ax.collections[n].get_segments()})
            # the Z gauge is >= 0: its band is its upper bound only
            expected = [v["bound"]] if key.startswith("Z_") else [-v["bound"], v["bound"]]
            assert bounds == pytest.approx(expected, rel=1e-9)


def test_compare_exits_like_check(runs, tmp_path, capsys):
    stand, bad = runs["stand"][0], runs["bad"][0]
    assert runs["bad"][1]["bound_violations"] > 0
    assert cli(["compare", str(stand), str(bad), "--out", str(tmp_path)]) == 1
    assert [c[0] for c in table_rows(capsys.readouterr().out)["verdict"]] == ["passed",
                                                                             "FAILED"]
    for argv, message in ((["compare", str(stand), str(tmp_path / "none")], "no such run"),
                          (["compare", str(stand), "--campaign", str(stand)],
                           "not a campaign directory")):
        assert cli([*argv, "--out", str(tmp_path)]) == 2
        captured = capsys.readouterr()
        assert captured.err.count("\n") == 1 and message in captured.err
        assert captured.out == ""  # refused before any table


def test_compare_rrd_holds_each_run_as_a_recording_of_one_application(runs, tmp_path, capsys):
    stand, walk = runs["stand"][0], runs["walk"][0]
    assert cli(["compare", str(stand), str(walk), "--out", str(tmp_path), "--rrd"]) == 0
    recordings = rr.chunk.RrdReader(tmp_path / "compare.rrd").recordings()
    assert {r.application_id for r in recordings} == {"boundwalk"}
    assert sorted(r.recording_id for r in recordings) == ["A-stand", "B-walk"]


def test_a_campaign_places_each_run_in_its_distribution(tmp_path, capsys):
    spec = tmp_path / "lin.toml"
    spec.write_text('name = "lin"\nbase = "lip-worst-case"\ncombine = "zip"\n[set]\n'
                    'duration = 0.3\n[axes]\n"actuation.peak" = [0.001, 0.002, 0.003, 0.004]\n'
                    '"model_error.peak" = [0.004, 0.001, 0.0, 0.002]\n')
    camp = tmp_path / "camp"
    assert cli(["sweep", str(spec), "--out", str(camp), "--workers", "2", "--quiet",
                "--no-figures"]) == 0
    table = pq.read_table(camp / "results.parquet").to_pylist()
    one, two = (camp / "runs" / table[i]["run_id"] for i in (0, 1))
    capsys.readouterr()
    assert cli(["compare", str(one), str(two), "--campaign", str(camp), "--out",
                str(tmp_path)]) == 0
    out = capsys.readouterr().out
    lines = {line.split()[0]: line.split()[1:] for line in out.split("percentile of")[1]
             .splitlines()[2:] if line.strip() and not line.startswith("figure")}
    columns = [c for c in table[0] if c.startswith("utilisation.")]
    assert set(lines) == {c.split(".", 1)[1] for c in columns} | {"utilisation_max"}
    for column in [*columns, "utilisation_max"]:
        population = np.array([r[column] for r in table])
        median, top, pct_a, pct_b = map(float, lines[column.split(".", 1)[-1]])
        assert median == pytest.approx(np.median(population), abs=1e-3)
        assert top == pytest.approx(population.max(), abs=1e-3)
        for i, pct in ((0, pct_a), (1, pct_b)):
            expected = 100.0 * np.mean(population <= population[i] + 1e-12)
            assert pct == pytest.approx(expected, abs=0.5)


def test_the_progress_bar_gives_the_summarys_real_time_factor(runs):
    for _dir, summary, shown in runs.values():
        loop = summary["timing"]["real_time_factor"]
        assert shown == pytest.approx(loop, rel=0.1)  # the last refresh: at most 0.1 s early


def ranges(path) -> dict[str, tuple[float, float]]:
    """Entity path -> (first, last) sim_time [s] of a recording, read with Rerun's reader
    (static-only entities: (nan, nan))."""
    out: dict[str, list[float]] = {}
    for chunk in rr.chunk.RrdReader(path).stream():
        span = out.setdefault(chunk.entity_path, [math.inf, -math.inf])
        if chunk.is_static or "sim_time" not in chunk.timeline_names:
            continue
        times = chunk.to_record_batch().column("sim_time").cast("int64").to_numpy() * 1e-9
        span[0], span[1] = min(span[0], times.min()), max(span[1], times.max())
    return {k: (math.nan, math.nan) if v[0] == math.inf else tuple(v) for k, v in out.items()}


def test_the_recording_has_every_entity_over_the_run(runs):
    walk = runs["walk"][0]
    got = ranges(walk / "recording.rrd")
    last_tick = DURATION - WALK_TAU
    expect = {}
    for axis in ("x", "y"):
        for var in ("c", "cdot", "xi", "pc", "Z"):
            for part in ("error", "bound_upper", "bound_lower")[:2 if var == "Z" else 3]:
                end = last_tick if var == "pc" else DURATION  # an input per period, a state
                expect[f"/errors/{var}_{axis}/{part}"] = (0.0, end)  # at each period's ends
        for source in ("actuation", "model_error", "estimation_c", "estimation_cdot"):
            for part in ("value", "bound_upper", "bound_lower"):
                expect[f"/disturbances/{source}/{axis}/{part}"] = (0.0, last_tick)
        for var in ("u_hat", "wbc_error"):
            expect[f"/budget/{var}_{axis}/value"] = (0.0, last_tick)
        for var in ("c", "cdot"):
            expect[f"/states/{var}_{axis}/true"] = (0.0, last_tick)
            expect[f"/states/{var}_{axis}/reference"] = (0.0, last_tick)
        for part in ("asked", "realised", "true_cop"):
            expect[f"/wbc/ccop_{axis}/{part}"] = (0.001, DURATION)
    for name in ("qp_solve_time", "tick_time", "fallback", "feet_in_contact"):
        expect[f"/wbc/{name}"] = (0.001, DURATION)
    for name in ("solve_time", "feasible"):
        expect[f"/mpc/{name}"] = (0.0, 0.9)  # a re-plan every 0.1 s
    for name in ("com", "com_reference", "dcm", "ccop_realised", "ccop_reference"):
        expect[f"/world/{name}"] = (0.0, last_tick)
    for path, (first, last) in expect.items():
        assert path in got, path
        assert got[path] == pytest.approx((first, last), abs=1e-6), path
    assert got["/wbc/mode"][0] == pytest.approx(0.001)  # the first stance, then each change
    assert "/errors/Z_x/bound_lower" not in got  # the gauge is >= 0
    assert any(p.startswith("/world/robot/") for p in got)
    reader = rr.chunk.RrdReader(walk / "recording.rrd")
    (blueprint,) = reader.blueprints()
    names = set()
    for chunk in reader.stream(store=blueprint):
        batch = chunk.to_record_batch()
        if "ContainerBlueprint:display_name" in batch.schema.names:
            names |= {n[0] for n in batch.column("ContainerBlueprint:display_name").to_pylist()
                      if n}
    assert {"overview", "disturbances and budget", "states and references",
            "WBC and MPC status"} <= names


def test_the_recordings_series_are_labelled_with_units(runs):
    walk = runs["walk"][0]
    labels = {}
    for chunk in rr.chunk.RrdReader(walk / "recording.rrd").stream():
        batch = chunk.to_record_batch()
        if "SeriesLines:names" in batch.schema.names:
            labels[chunk.entity_path] = batch.column("SeriesLines:names").to_pylist()[0][0]
    assert labels["/errors/cdot_x/error"] == "cdot_x error [m/s]"
    assert labels["/errors/pc_y/bound_upper"] == "+bound [m]"
    assert labels["/wbc/qp_solve_time"] == "QP solve time [us]"
    assert labels["/disturbances/actuation/x/value"] == "a^ [m]"
    assert labels["/wbc/ccop_y/true_cop"] == "true CoP [m]"
    unlabelled = [p for p, name in labels.items() if not re.search(r"\[[^\]]+\]$", name)]
    assert unlabelled == []
