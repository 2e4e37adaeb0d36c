"""`boundwalk figures`: every file is written, and the numbers behind each figure are the analytic
ones (regions, mRPI vertices and WCS, Rakovic outer approximation, poles, optimal gains, 5.6).

The figure data is checked against computations made here, independently of the code that
produced it (``scenarios.figures`` and the ``controller`` functions it calls): the discrete
model by the matrix exponential of the continuous one (3.10, 3.13), the stable triangles by the
closed forms of the captions of Figs. 3.2-3.3 and Jury's conditions, the sums
sum_i |L (A+BK)^i B| by a truncated series with a rigorous bound on its tail, u_peak by (3.63) /
(3.67) without delay or model error, and the optimal gains by a brute-force grid search.
"""

import argparse
import json

import numpy as np
import pytest
from scipy.linalg import expm

from scenarios.figures import compute
from scenarios.figures import thesis as figures

OMEGA = compute.DEFAULT_OMEGA
SERIES_TERMS = 2000  # of the truncated series; the tail is bounded, not neglected
REL = 1e-9  # relative tolerance of values the figures compute in closed form or by long sums


# --------------------------------------------------------------------------- independent


def zoh(model: str, omega: float, tau: float, gamma: float | None = None):
    """Zero-order-hold (A, B) by the exponential of the continuous-time model (3.10, 3.13)."""
    w = omega
    if model == "pcc":
        g, h = np.array([[0.0, 1.0], [w * w, 0.0]]), np.array([0.0, -w * w])
    else:
        g, h = np.array([[w, -w], [0.0, -gamma]]), np.array([0.0, gamma])
    m = np.zeros((3, 3))
    m[:2, :2], m[:2, 2] = g, h
    e = expm(m * tau)
    return e[:2, :2], e[:2, 2]


def gain_row(inv_k, lam):
    """K = k (1, lam) (3.34), for arrays of (1/k, lam): shape (..., 2)."""
    k = 1.0 / np.asarray(inv_k, dtype=float)
    return np.stack((k, k * np.asarray(lam, dtype=float)), axis=-1)


def closed(a, b, k_rows):
    """A + B K for a stack of gain rows, shape (..., 2, 2)."""
    return a + b[:, None] * np.asarray(k_rows)[..., None, :]


def abs_series(a_k, b, rows, terms: int = SERIES_TERMS):
    """sum_i |L A_K^i B| for stacks of A_K (m, 2, 2) and rows L (m, 2): (lower, upper) bounds.

    The first ``terms`` terms are summed; with alpha = ||A_K^N||_2 < 1 (N = ``terms``) the rest is
    sum_{j>=1} sum_{i<N} |L A_K^(jN) A_K^i B| <= alpha / (1 - alpha) sum_{i<N} ||L|| ||A_K^i B||.
    Where alpha >= 1 the upper bound is inf.
    """
    a_k, rows = np.atleast_3d(a_k), np.atleast_2d(rows)
    v = np.broadcast_to(np.asarray(b, dtype=float), rows.shape).copy()
    total, norms = np.zeros(len(rows)), np.zeros(len(rows))
    for _ in range(terms):
        total += np.abs(np.einsum("mi,mi->m", rows, v))
        norms += np.linalg.norm(v, axis=1)
        v = np.einsum("mij,mj->mi", a_k, v)
    alpha = np.linalg.norm(np.linalg.matrix_power(a_k, terms), ord=2, axis=(1, 2))
    with np.errstate(divide="ignore", invalid="ignore"):
        tail = np.where(alpha < 1.0, alpha / (1.0 - alpha), np.inf)
    return total, total + tail * np.linalg.norm(rows, axis=1) * norms


def pcc_caption(omega: float, tau: float) -> np.ndarray:
    """Fig. 3.2: 1/k in [(ch - 1)/(ch + 1), 1], lam in [(ch - 1), (ch + 1)] / (w sh) (3.51-3.53)."""
    ch, sh = np.cosh(omega * tau), np.sinh(omega * tau)
    lo, hi = (ch - 1.0) / (omega * sh), (ch + 1.0) / (omega * sh)
    return np.array([[(ch - 1.0) / (ch + 1.0), lo], [1.0, lo], [1.0, hi]])


def pdxp_caption(omega: float, gamma: float, tau: float) -> dict:
    """Fig. 3.3's caption: the extreme 1/k and lam of the stable triangle of Pd->XP."""
    w, g, e, eg = omega, gamma, np.exp(omega * tau), np.exp(-gamma * tau)
    s = g + w
    return {"inv_k": [g * (1 - e) * (eg - e) / (s * (1 + e) ** 2), g * (eg - e) / (s * (1 - e))],
            "lam": [-(w * (e + 1) + g * (eg + 1)) / (s * (1 + e)),
                    (w * (e - 1) + g * (eg - 1)) / (s * (1 - e))]}


def jury(a_k) -> np.ndarray:
    """Jury's three expressions 1 - det, 1 - tr + det, 1 + tr + det (3.46-3.48): all > 0 iff
    stable."""
    det, tr = np.linalg.det(a_k), np.trace(a_k, axis1=-2, axis2=-1)
    return np.stack((1.0 - det, 1.0 - tr + det, 1.0 + tr + det), axis=-1)


def u_peak_of(k_rows, spec: dict | None, state_names) -> np.ndarray:
    """u_peak = a_peak + sum_j |K_j| est_j (3.63, 3.67 with no model error, no delay); 1 without
    sources (the figures then map the ratio r itself)."""
    if spec is None:
        return np.ones(len(k_rows))
    est = np.array([spec.get("est_peak", {}).get(n, 0.0) for n in state_names])
    return spec.get("a_peak", 0.0) + np.abs(k_rows) @ est


STATES = {"pcc": ("c", "cdot"), "pdxp": ("xi", "pc")}


def bound_at(model, omega, tau, gamma, spec, inv_k, lam):
    """(lower, upper) of (1 + sum_i |K A_K^i B|) u_peak(K) at the gains (1/k, lam) (ch. 5)."""
    a, b = zoh(model, omega, tau, gamma)
    rows = gain_row(inv_k, lam)
    lo, hi = abs_series(closed(a, b, rows), b, rows)
    u = u_peak_of(rows, spec, STATES[model])
    return (1.0 + lo) * u, (1.0 + hi) * u


def brute_force_min(model, omega, tau, gamma, spec, box, n: int = 60, rounds: int = 3):
    """Minimum over a grid of the box (1/k, lam), refined ``rounds`` times around the best
    point (+-2 cells), of the upper bound of the cCoP bound at the stable grid gains."""
    (x0, x1), (l0, l1) = box
    best = (np.inf, None)
    for _ in range(rounds):
        xx, ll = np.meshgrid(np.linspace(x0, x1, n), np.linspace(l0, l1, n))
        xx, ll = xx.ravel(), ll.ravel()
        a, b = zoh(model, omega, tau, gamma)
        stable = np.all(jury(closed(a, b, gain_row(xx, ll))) > 0.0, axis=1) & (xx > 0)
        _, hi = bound_at(model, omega, tau, gamma, spec, xx[stable], ll[stable])
        i = int(np.argmin(hi))
        if hi[i] < best[0]:
            best = (float(hi[i]), (xx[stable][i], ll[stable][i]))
        dx, dl = 2 * (x1 - x0) / (n - 1), 2 * (l1 - l0) / (n - 1)
        (cx, cl) = best[1]
        x0, x1, l0, l1 = max(cx - dx, 1e-9), cx + dx, cl - dl, cl + dl
    return best


def in_polygon(points, poly, tol: float = 0.0) -> np.ndarray:
    """True for each point inside the convex CCW polygon ``poly`` (tolerance ``tol`` absolute)."""
    p = np.atleast_2d(points)
    e = np.roll(poly, -1, axis=0) - poly
    rel = p[:, None, :] - poly[None, :, :]
    cross = e[None, :, 0] * rel[:, :, 1] - e[None, :, 1] * rel[:, :, 0]
    return np.all(cross >= -tol * np.linalg.norm(e, axis=1)[None, :], axis=1)


# --------------------------------------------------------------------------- the figures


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


def _same_points(a, b, rtol=REL):
    a, b = _arr(a), _arr(b)
    assert a.shape == b.shape
    for p in a:
        assert np.min(np.linalg.norm(b - p, axis=1)) <= rtol * (1 + np.abs(b).max())


def _vertex_jury(model, d):
    """At each vertex of the stable triangle two of Jury's expressions vanish, the third is > 0."""
    a, b = zoh(model, OMEGA, d["tau"], d.get("gamma"))
    v = _arr(d["triangle_vertices"])
    j = jury(closed(a, b, gain_row(v[:, 0], v[:, 1])))
    assert np.all(np.sort(np.abs(j), axis=1)[:, :2] <= 1e-9)
    assert np.all(j.max(axis=1) > 1e-3)


def test_stable_gain_triangles_are_the_caption_ones(figs):
    d = figs[2]["3.2"]  # Fig. 3.2: the caption's closed-form triangle (3.51-3.53)
    cap = pcc_caption(OMEGA, d["tau"])
    _same_points(d["triangle_vertices"], cap)
    _same_points(d["caption_vertices"], cap)
    _vertex_jury("pcc", d)
    d = figs[2]["3.3"]  # Fig. 3.3: the caption's extreme 1/k and lam
    cap = pdxp_caption(OMEGA, d["gamma"], d["tau"])
    v = _arr(d["triangle_vertices"])
    np.testing.assert_allclose([v[:, 0].min(), v[:, 0].max()], cap["inv_k"], rtol=REL)
    np.testing.assert_allclose([v[:, 1].min(), v[:, 1].max()], cap["lam"], rtol=REL)
    np.testing.assert_allclose(d["caption_ranges"]["inv_k"], cap["inv_k"], rtol=REL)
    np.testing.assert_allclose(d["caption_ranges"]["lam"], cap["lam"], rtol=REL)
    np.testing.assert_allclose(d["caption_points"]["inv_k_max_lam_max"],
                               [cap["inv_k"][1], cap["lam"][1]], rtol=REL)
    _vertex_jury("pdxp", d)
    lo = v[np.argmin(v[:, 0])]  # the vertex (1/k min, lam_v) of the caption
    assert d["lam_v"] == pytest.approx(lo[1], rel=REL)


def _panels(figs):
    for number in ("4.1", "4.2"):
        yield from figs[2][number]["panels"].values()


def test_mrpi_pole_types_are_the_figure_ones(figs):
    kinds = {p["kind"]: _arr(p["poles"]) for p in _panels(figs)}
    assert set(kinds) == {"positive", "opposite", "complex"}
    assert np.all(kinds["positive"][:, 1] == 0) and np.all(kinds["positive"][:, 0] > 0)
    assert np.all(kinds["opposite"][:, 1] == 0) and np.prod(kinds["opposite"][:, 0]) < 0
    assert np.all(kinds["complex"][:, 1] != 0)
    q, th = compute.POLE_4_2
    wanted = {**compute.POLES_4_1, "complex": (q * np.exp(1j * th), q * np.exp(-1j * th))}
    a, b = zoh("pcc", OMEGA, figs[2]["4.1"]["tau"])
    for p in _panels(figs):
        a_k = _arr(p["a_k"])  # A + BK of the drawn gains, with the poles the figure asks for
        np.testing.assert_allclose(a_k, closed(a, b, gain_row(1 / p["k"], p["lam"])),
                                   rtol=1e-10, atol=1e-12)
        got = np.sort_complex(np.linalg.eigvals(a_k))
        np.testing.assert_allclose(got, np.sort_complex(np.array(wanted[p["kind"]], complex)),
                                   atol=1e-9)
        assert np.all(jury(a_k) > 0) and p["k"] > 0


def _support(a_k, b, u, directions):
    """(lower, upper) of h_Z(d) = u sum_i |d A_K^i B|, the support function of Z (4.21)."""
    m = len(directions)
    lo, hi = abs_series(np.broadcast_to(a_k, (m, 2, 2)), b, directions)
    return u * lo, u * hi


DIRECTIONS = np.array([[np.cos(t), np.sin(t)] for t in np.linspace(0, 2 * np.pi, 73)])


def test_wcs_partial_sums_end_at_the_analytic_vertices(figs):
    for p in _panels(figs):
        a_k, b, u = _arr(p["a_k"]), _arr(p["b"]), p["u_peak"]
        verts = _arr(p["mrpi_vertices"])
        scale = np.abs(verts).max()
        # Z drawn = Z: their support functions agree in every direction (series + tail bound)
        lo, hi = _support(a_k, b, u, DIRECTIONS)
        h = np.max(DIRECTIONS @ verts.T, axis=1)
        assert np.all(h >= lo - REL * scale) and np.all(h <= hi + REL * scale)
        chains = p["chains"]
        assert [c["n"] for c in chains] == [0, 1, 2, 3]
        ends = []
        for c in chains:
            ps, v = _arr(c["partial_sums"]), _arr(c["vertex"])
            assert np.allclose(ps[0], 0.0)
            np.testing.assert_allclose(np.diff(ps, axis=0), _arr(c["terms"]), atol=1e-15)
            assert np.linalg.norm(ps[-1] - v) <= REL * scale
            wcs = _arr(c["wcs_by_age"])
            assert np.all(np.isclose(np.abs(wcs), u))
            # the sums add the disturbances by age: term i is u_i A_K^i B
            g = np.array([np.linalg.matrix_power(a_k, i) @ b for i in range(5)])
            np.testing.assert_allclose(_arr(c["terms"])[:5], wcs[:5, None] * g, rtol=1e-12,
                                       atol=1e-18)
            if p["kind"] == "complex":  # z_j maximises its row over Z: h_Z(row) (4.21)
                row = _arr(c["row"])
                rlo, rhi = _support(a_k, b, u, row[None, :])
                assert rlo[0] - REL * rlo[0] <= row @ v <= rhi[0] + REL * rlo[0]
                assert c["ratio_u_peak"] == pytest.approx(row @ v, rel=REL)
            else:  # the sums reach vertices of the drawn Z (4.45-4.52)
                assert np.min(np.linalg.norm(verts - v, axis=1)) <= REL * scale
            ends.append(v)
            if c["n"] > 0:  # one iteration z_n = A_K z_{n-1} + B u (4.52, 4.67)
                np.testing.assert_allclose(_arr(c["a_z_prev"]), a_k @ ends[-2], atol=1e-15)
                step = _arr(c["b_u"])
                assert np.linalg.norm(np.abs(step) - np.abs(b) * u) <= REL * scale
        assert len({tuple(np.round(e / scale, 9)) for e in ends}) == 4  # distinct vertices


def test_mrpi_vertices_lie_in_the_rakovic_outer_approximation(figs):
    for p in _panels(figs):
        outer = _arr(p["rakovic"]["vertices"])
        verts = _arr(p["mrpi_vertices"])
        tol = REL * np.abs(verts).max()
        assert np.all(in_polygon(verts, outer, tol))
        for c in p["chains"]:
            assert in_polygon(_arr(c["partial_sums"]), outer, tol).all()
        # and it is an epsilon-approximation: every outer vertex is within eps (inf-norm) of Z
        eps = p["rakovic"]["eps"]
        h_z = np.max(DIRECTIONS @ verts.T, axis=1)
        h_o = np.max(DIRECTIONS @ outer.T, axis=1)
        assert np.all(h_o >= h_z - tol)
        assert np.all(h_o <= h_z + eps * np.abs(DIRECTIONS).sum(axis=1) + 2 * tol)


def _behaviour(q):
    """Index into BEHAVIOURS of the poles q: real positive, opposite signs, negative, complex."""
    if np.abs(q.imag).max() > 1e-6:
        return 3
    qr = np.sort(q.real)
    return 1 if qr[0] * qr[1] < 0 else (0 if qr[1] > 0 else 2)


@pytest.mark.parametrize("number,model", [("5.1", "pcc"), ("5.2", "pdxp")])
def test_behaviour_maps_match_the_poles(figs, number, model):
    d = figs[2][number]
    a, b = zoh(model, OMEGA, d["tau"], d["gamma"])
    x, lam, code, stable = _arr(d["inv_k"]), _arr(d["lam"]), np.array(d["code"]), \
        np.array(d["stable"])
    rng = np.random.default_rng(3)
    for _ in range(400):
        i, j = rng.integers(len(lam)), rng.integers(len(x))
        q = np.linalg.eigvals(closed(a, b, gain_row(x[j], lam[i])))
        assert bool(stable[i, j]) == bool(np.abs(q).max() < 1.0)
        assert code[i, j] == _behaviour(q)
    assert all(d["stable_counts"][b] > 0 for b in ("real positive", "real opposite signs",
                                                   "complex", "real negative"))


def test_pole_lines_are_the_gains_of_a_given_pole(figs):
    d = figs[2]["5.3"]
    a, b = zoh("pcc", OMEGA, d["tau"])
    drawn = 0
    for line in d["lines"]:
        q = line["q"]
        pts = [_arr(line["double_pole"])]
        if line["segment"] is not None:
            seg = _arr(line["segment"])
            pts += [seg[0] + t * (seg[1] - seg[0]) for t in (0.2, 0.7)]
            drawn += 1
        for inv_k, lam in pts:
            poles = np.linalg.eigvals(closed(a, b, gain_row(inv_k, lam)))
            assert np.min(np.abs(poles - q)) < 1e-6
        inv_k, lam = line["double_pole"]
        poles = np.linalg.eigvals(closed(a, b, gain_row(inv_k, lam)))
        np.testing.assert_allclose(poles.real, [q, q], atol=1e-6)
    assert drawn >= 19


LEVEL_PANELS = [("5.4", None, None), ("5.5", None, compute.MAP_SOURCES),
                ("5.11", "soft", None), ("5.11", "stiff", None),
                ("5.12", "soft", compute.PDXP_SOURCES), ("5.12", "stiff", compute.PDXP_SOURCES)]
OPT_REL = 1e-3  # the grid search, refined three times, finds the minimum to this relative error


def _caption_box(model, omega, tau, gamma):
    """(1/k range, lam range) of the stable triangle from the captions of Figs. 3.2-3.3."""
    if model == "pcc":
        v = pcc_caption(omega, tau)
        return (v[:, 0].min(), v[:, 0].max()), (v[:, 1].min(), v[:, 1].max())
    cap = pdxp_caption(omega, gamma, tau)
    return tuple(cap["inv_k"]), tuple(cap["lam"])


def _check_optimum(model, tau, gamma, spec, inv_k, lam, value):
    """The value at the marked gains is the bound there, and a brute-force search over the
    stable triangle finds nothing lower and nothing OPT_REL higher."""
    lo, hi = bound_at(model, OMEGA, tau, gamma, spec, np.array([inv_k]), np.array([lam]))
    assert lo[0] * (1 - REL) <= value <= hi[0] * (1 + REL)
    best, _ = brute_force_min(model, OMEGA, tau, gamma, spec,
                              _caption_box(model, OMEGA, tau, gamma))
    assert value <= best * (1 + REL)
    assert best <= value * (1 + OPT_REL)


@pytest.mark.parametrize("number,panel,sources", LEVEL_PANELS)
def test_optimal_gain_marker_is_the_optimum(figs, number, panel, sources):
    d = figs[2][number]
    p = d if panel is None else d["panels"][panel]
    opt = p["optimal"]
    assert opt["inv_k"] == pytest.approx(1 / opt["k"], rel=1e-15)
    _check_optimum(p["model"], p["tau"], p["gamma"], sources, opt["inv_k"], opt["lam"],
                   opt["value"])
    values = np.array([np.nan if v is None else v for v in p["values"]], dtype=float)
    assert np.all(np.isfinite(values))  # every lattice point is strictly stable
    assert np.nanmin(values) >= opt["value"] * (1 - REL)  # no drawn gain beats the marker
    np.testing.assert_allclose(p["levels"], [opt["value"] * f for f in compute.LEVEL_FACTORS],
                               rtol=1e-15)
    # the drawn values are the ratio / bound at the drawn gains
    pts = _arr(p["points"])
    i = np.random.default_rng(0).choice(len(pts), 20, replace=False)
    lo, hi = bound_at(p["model"], OMEGA, p["tau"], p["gamma"], sources, pts[i, 0], pts[i, 1])
    assert np.all(values[i] >= lo * (1 - REL)) and np.all(values[i] <= hi * (1 + REL))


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


def test_canonical_lam_is_the_smallest_within_the_tolerance(figs):
    """Fig. 5.6 draws the smallest lam whose bound is within lam_rel of the optimum (the
    estimation-dominated optimum is flat in lam): checked by the independent sums."""
    d = figs[2]["5.6"]
    rel = d["lam_rel"]
    for name in ("estimation", "actuation"):
        c = d["curves"][name]
        spec = compute.PERIOD_SOURCES[name]
        for i in (2, 9, 20):
            tau, k, lam = float(d["tau"][i]), c["k"][i], c["lam_canonical"][i]
            best = float(c["bound"][i])
            assert lam <= c["lam"][i] + 1e-12
            lo, hi = bound_at("pcc", OMEGA, tau, None, spec, [1.0 / k] * 2, [lam, lam - 1e-4])
            assert hi[0] <= best * (1 + rel) * (1 + REL)  # within the tolerance
            assert lo[1] > best * (1 + rel)  # and the smallest: just below it is not


def test_compliance_figure_data(figs):
    d = figs[2]["5.13"]
    assert set(d["bound_vs_tau"]) == {str(g) for g in compute.COMPLIANCE_GAMMAS}
    assert set(d["bound_vs_gamma"]) == {str(t) for t in compute.COMPLIANCE_TAUS}
    assert d["failures"] == []
    for curve in (*d["bound_vs_tau"].values(), *d["bound_vs_gamma"].values()):
        b = _arr(curve)
        assert np.all(np.isfinite(b)) and np.all(b > 0)
    g = compute.COMPLIANCE_GAMMAS[1]
    b = _arr(d["bound_vs_tau"][str(g)])
    tau = float(d["tau"][3])
    best, _ = brute_force_min("pdxp", OMEGA, tau, g, compute.PDXP_SOURCES,
                              _caption_box("pdxp", OMEGA, tau, g))
    # the sweep's search (grid 16, then refined) reaches the brute-force minimum
    assert best * (1 - OPT_REL) <= b[3] <= best * (1 + REL)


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
