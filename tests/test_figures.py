"""`boundwalk figures`: every file is written, and the numbers behind each figure are the analytic
ones (regions, mRPI vertices and WCS, Rakovic outer approximation, poles, optimal gains, 5.6)."""

import argparse
import json

import numpy as np
import pytest

from controller.models import CoMModel, Gains, closed_loop
from controller.mrpi import ratio, vertices
from controller.optimal import optimal_gains
from controller.regions import pcc_caption_vertices, pdxp_caption_ranges, stable_region
from controller.uncertainty import SourceBounds
from scenarios.figures import compute
from scenarios.figures import thesis as figures

OMEGA = compute.DEFAULT_OMEGA


@pytest.fixture(scope="module")
def figs(tmp_path_factory):
    out = tmp_path_factory.mktemp("figs")
    paths = figures.make_figures(out, omega=OMEGA)
    data = {}
    for p in paths:
        if p.suffix == ".json":
            d = json.loads(p.read_text())
            data[d["figure"]] = d
    return out, paths, data


def _arr(x):
    return np.array(x, dtype=float)


def test_every_figure_is_written_with_its_number_and_data(figs):
    out, paths, data = figs
    assert set(data) == set(figures.FIGURES)
    for number in figures.FIGURES:
        pngs = list(out.glob(f"fig{number}_*.png"))
        assert len(pngs) == 1, number
        png = pngs[0]
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert png.stat().st_size > 10_000
        js = png.with_suffix(".json")
        assert js.exists() and js.stat().st_size > 100
    assert all(p.exists() and p.stat().st_size > 0 for p in paths)
    assert len(paths) == 2 * len(figures.FIGURES)


def _same_points(a, b, rtol=1e-9):
    a, b = _arr(a), _arr(b)
    assert a.shape == b.shape
    for p in a:
        assert np.min(np.linalg.norm(b - p, axis=1)) <= rtol * (1 + np.abs(b).max())


def test_stable_gain_triangles_are_the_caption_ones(figs):
    d = figs[2]["3.2"]
    _same_points(d["triangle_vertices"], pcc_caption_vertices(OMEGA, d["tau"]))
    _same_points(d["caption_vertices"], pcc_caption_vertices(OMEGA, d["tau"]))
    d = figs[2]["3.3"]
    cap = pdxp_caption_ranges(OMEGA, d["gamma"], d["tau"])
    v = _arr(d["triangle_vertices"])
    _same_points(v, stable_region(CoMModel("pdxp", OMEGA, d["gamma"]), d["tau"]).vertices)
    np.testing.assert_allclose([v[:, 0].min(), v[:, 0].max()], cap["inv_k"], rtol=1e-9)
    np.testing.assert_allclose([v[:, 1].min(), v[:, 1].max()], cap["lam"], rtol=1e-9)
    np.testing.assert_allclose(d["caption_points"]["inv_k_max_lam_max"],
                               [cap["inv_k"][1], cap["lam"][1]], rtol=1e-12)


def _panels(figs):
    for number in ("4.1", "4.2"):
        yield from figs[2][number]["panels"].values()


def test_mrpi_pole_types_are_the_figure_ones(figs):
    kinds = {p["kind"]: _arr(p["poles"]) for p in _panels(figs)}
    assert set(kinds) == {"positive", "opposite", "complex"}
    assert np.all(kinds["positive"][:, 1] == 0) and np.all(kinds["positive"][:, 0] > 0)
    assert np.all(kinds["opposite"][:, 1] == 0) and np.prod(kinds["opposite"][:, 0]) < 0
    assert np.all(kinds["complex"][:, 1] != 0)
    for p in _panels(figs):
        a_k = _arr(p["a_k"])
        model = CoMModel("pcc", OMEGA)
        a, b = model.discretise(figs[2]["4.1"]["tau"])
        np.testing.assert_allclose(a_k, closed_loop(a, b, Gains(p["k"], p["lam"]).row("pcc")))
        assert stable_region(model, figs[2]["4.1"]["tau"]).contains(Gains(p["k"], p["lam"]))


def test_wcs_partial_sums_end_at_the_analytic_vertices(figs):
    for p in _panels(figs):
        a_k, b, u = _arr(p["a_k"]), _arr(p["b"]), p["u_peak"]
        verts = vertices(a_k, b, u)
        np.testing.assert_allclose(verts, _arr(p["mrpi_vertices"]), rtol=1e-12, atol=1e-15)
        scale = np.abs(verts).max()
        chains = p["chains"]
        assert [c["n"] for c in chains] == [0, 1, 2, 3]
        ends = []
        for c in chains:
            ps, v = _arr(c["partial_sums"]), _arr(c["vertex"])
            assert np.allclose(ps[0], 0.0)
            np.testing.assert_allclose(np.diff(ps, axis=0), _arr(c["terms"]), atol=1e-15)
            assert np.linalg.norm(ps[-1] - v) <= 1e-9 * scale
            wcs = _arr(c["wcs_by_age"])
            assert np.all(np.isclose(np.abs(wcs), u))
            if p["kind"] == "complex":  # z_j maximises its row over Z: r_l u_peak (4.21)
                assert _arr(c["row"]) @ v == pytest.approx(c["ratio_u_peak"], rel=1e-9)
            else:  # the sums reach vertices of the analytic Z (4.45-4.52)
                assert np.min(np.linalg.norm(verts - v, axis=1)) <= 1e-9 * scale
            ends.append(v)
            if c["n"] > 0:  # one iteration z_n = A_K z_{n-1} + B u (4.52, 4.67)
                np.testing.assert_allclose(_arr(c["a_z_prev"]), a_k @ ends[-2], atol=1e-15)
                step = _arr(c["b_u"])
                assert np.linalg.norm(np.abs(step) - np.abs(b) * u) <= 1e-9 * scale
        assert len({tuple(np.round(e / scale, 9)) for e in ends}) == 4  # distinct vertices


def test_mrpi_vertices_lie_in_the_rakovic_outer_approximation(figs):
    for p in _panels(figs):
        outer = _arr(p["rakovic"]["vertices"])
        verts = _arr(p["mrpi_vertices"])
        tol = 1e-9 * np.abs(verts).max()
        assert np.all(compute.in_polygon(verts, outer, tol))
        for c in p["chains"]:
            assert compute.in_polygon(_arr(c["partial_sums"]), outer, tol).all()
        # and it is an epsilon-approximation: every outer vertex is within eps (inf-norm) of Z
        eps = p["rakovic"]["eps"]
        d = np.array([[np.cos(t), np.sin(t)] for t in np.linspace(0, 2 * np.pi, 73)])
        h_z = np.max(d @ verts.T, axis=1)
        h_o = np.max(d @ outer.T, axis=1)
        assert np.all(h_o >= h_z - tol)
        assert np.all(h_o <= h_z + eps * np.abs(d).sum(axis=1) + tol + 1e-9 * np.abs(verts).max())


@pytest.mark.parametrize("number,model", [("5.1", "pcc"), ("5.2", "pdxp")])
def test_behaviour_maps_match_the_poles(figs, number, model):
    d = figs[2][number]
    m = CoMModel(model, OMEGA, d["gamma"])
    a, b = m.discretise(d["tau"])
    x, lam, code, stable = _arr(d["inv_k"]), _arr(d["lam"]), np.array(d["code"]), \
        np.array(d["stable"])
    rng = np.random.default_rng(3)
    for _ in range(400):
        i, j = rng.integers(len(lam)), rng.integers(len(x))
        q = np.linalg.eigvals(closed_loop(a, b, Gains(1 / x[j], lam[i]).row(model)))
        assert bool(stable[i, j]) == bool(np.abs(q).max() < 1.0)
        if np.abs(q.imag).max() > 1e-6:
            expect = 3
        elif abs(q.imag).max() == 0 or np.abs(q.imag).max() <= 1e-6:
            qr = np.sort(q.real)
            expect = 1 if qr[0] * qr[1] < 0 else (0 if qr[1] > 0 else 2)
        assert code[i, j] == expect
    assert all(d["stable_counts"][b] > 0 for b in ("real positive", "real opposite signs",
                                                   "complex", "real negative"))


def test_pole_lines_are_the_gains_of_a_given_pole(figs):
    d = figs[2]["5.3"]
    model = CoMModel("pcc", OMEGA)
    a, b = model.discretise(d["tau"])
    drawn = 0
    for line in d["lines"]:
        q = line["q"]
        pts = [_arr(line["double_pole"])]
        if line["segment"] is not None:
            seg = _arr(line["segment"])
            pts += [seg[0] + t * (seg[1] - seg[0]) for t in (0.2, 0.7)]
            drawn += 1
        for inv_k, lam in pts:
            poles = np.linalg.eigvals(closed_loop(a, b, Gains(1 / inv_k, lam).row("pcc")))
            assert np.min(np.abs(poles - q)) < 1e-6
        inv_k, lam = line["double_pole"]
        poles = np.linalg.eigvals(closed_loop(a, b, Gains(1 / inv_k, lam).row("pcc")))
        np.testing.assert_allclose(poles.real, [q, q], atol=1e-6)
    assert drawn >= 19


LEVEL_PANELS = [("5.4", None, None), ("5.5", None, compute.MAP_SOURCES),
                ("5.11", "soft", None), ("5.11", "stiff", None),
                ("5.12", "soft", compute.PDXP_SOURCES), ("5.12", "stiff", compute.PDXP_SOURCES)]


@pytest.mark.parametrize("number,panel,sources", LEVEL_PANELS)
def test_optimal_gain_marker_is_the_optimum(figs, number, panel, sources):
    d = figs[2][number]
    p = d if panel is None else d["panels"][panel]
    model = CoMModel(p["model"], OMEGA, p["gamma"])
    src = SourceBounds(**sources) if sources else SourceBounds(a_peak=1.0)
    best = optimal_gains(model, p["tau"], src)
    opt = p["optimal"]
    assert opt["k"] == pytest.approx(best.gains.k, rel=1e-9)
    assert opt["lam"] == pytest.approx(best.gains.lam, rel=1e-9, abs=1e-12)
    assert opt["value"] == pytest.approx(best.pc_bound, rel=1e-12)
    values = np.array([np.nan if v is None else v for v in p["values"]], dtype=float)
    assert np.all(np.isfinite(values))  # every lattice point is strictly stable
    assert np.nanmin(values) >= opt["value"] * (1 - 1e-9)  # no drawn gain beats the marker
    # the drawn values are the ratio / bound at the drawn gains
    pts = _arr(p["points"])
    a, b = model.discretise(p["tau"])
    for i in np.random.default_rng(0).choice(len(pts), 5, replace=False):
        g = Gains(1 / pts[i, 0], pts[i, 1])
        k_row = g.row(model.model)
        r = 1 + ratio(closed_loop(a, b, k_row), b, k_row)
        if sources is None:
            assert values[i] == pytest.approx(r, rel=1e-12)


def test_bound_versus_period_flat_for_estimation_up_to_200ms(figs):
    d = figs[2]["5.6"]
    tau = _arr(d["tau"])
    assert tau.min() == pytest.approx(0.001) and tau.max() == pytest.approx(0.3)
    est = _arr(d["curves"]["estimation"]["bound"])
    peak = compute.PERIOD_SOURCES["estimation"]["est_peak"]["c"]
    upto = tau <= 0.2 + 1e-12
    np.testing.assert_allclose(est[upto], (1 + np.sqrt(2)) ** 2 * peak, rtol=1e-6)
    act = _arr(d["curves"]["actuation"]["bound"])
    assert np.all(np.diff(act) > 0)
    assert act[0] == pytest.approx(2 * compute.PERIOD_SOURCES["actuation"]["a_peak"], rel=1e-2)


def test_compliance_figure_data(figs):
    d = figs[2]["5.13"]
    assert set(d["bound_vs_tau"]) == {str(g) for g in compute.COMPLIANCE_GAMMAS}
    assert set(d["bound_vs_gamma"]) == {str(t) for t in compute.COMPLIANCE_TAUS}
    src = SourceBounds(**compute.PDXP_SOURCES)
    g = compute.COMPLIANCE_GAMMAS[1]
    b = _arr(d["bound_vs_tau"][str(g)])
    assert np.all(np.isfinite(b)) and np.all(b > 0)
    best = optimal_gains(CoMModel("pdxp", OMEGA, g), float(d["tau"][3]), src)
    assert b[3] == pytest.approx(best.pc_bound, rel=1e-4)


def test_cli_subcommand_registers_and_writes(tmp_path):
    parser = argparse.ArgumentParser()
    figures.add_commands(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["figures", "--out", str(tmp_path), "--only", "3.2,4.2", "--quiet",
                              "--omega", "3.0"])
    assert args.func(args) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["fig3.2_stable_gains_pcc.json", "fig3.2_stable_gains_pcc.png",
                     "fig4.2_mrpi_complex_poles.json", "fig4.2_mrpi_complex_poles.png"]
    d = json.loads((tmp_path / "fig3.2_stable_gains_pcc.json").read_text())
    assert d["omega"] == 3.0
    with pytest.raises(ValueError, match="figure: unknown"):
        figures.make_figures(tmp_path, only=["9.9"])
