"""The WBC's fast path (wbc.kkt) is exact: on recorded closed-loop ticks, every solution it accepts
satisfies the QP's KKT conditions and equals the whole QP's optimum found by ProxQP at a tight
tolerance; every tick it refuses has an equality-constrained optimum that does violate a row. The
same holds for the active-set solve (a guessed set of rows held as equalities, started from the
last solution's), its multipliers' signs included.

Recorded states: standing, the single-support manoeuvre (double-support load transfer under a
ramped normal-force cap, single support, touch-down), standing with the torque limits scaled to a
quarter (torque rows binding), and a MuJoCo walk with an emergency stop (tests/scenarios' catalog).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import robots
import wbc
from controller.qp_backend import proxqp
from scenarios import catalog, schema
from scenarios.runner import run
from tools import wbc_experiments as ex
from wbc import kkt
from wbc.qp import ACTIVE_SOLVES, KKT_TOL, ModeQP

# Tolerances, in the units of x (vdot rad/s^2 or m/s^2, forces N), relative to max(1, |x|_inf):
STATIONARITY = 1e-9  # |H x + g + A^T lam|_inf, relative to |g|_inf + |H|_inf |x|_inf
EQUALITY = 1e-9  # |A x - b|_inf, relative to |b|_inf + |A|_inf |x|_inf
AGREE = 1e-6  # |x_fast - x_proxqp|_inf (ProxQP at eps_abs 1e-10)


class Checker:
    """Wraps ModeQP.solve_fast, solve_binding and solve_active: each call's outcome is checked
    against numpy and ProxQP (`active` counts the accepted active-set solves of both)."""

    def __init__(self, every: int = 1):
        self.every, self.calls = every, 0
        self.accepted = self.refused = self.active = 0
        self.torque_rows_held = 0  # accepted active sets that hold a torque-limit row
        self.worst = {"stationarity": 0.0, "equality": 0.0, "inequality": 0.0, "agree": 0.0,
                      "sign": -np.inf}  # sign: the most wrong-signed active multiplier
        self.refused_feasible = 0  # refusals whose numpy KKT solution held every row: a bug
        self._tight: dict[tuple, proxqp.dense.QP] = {}

    def install(self, monkeypatch) -> None:
        fast, active, binding = ModeQP.solve_fast, ModeQP.solve_active, ModeQP.solve_binding

        def checked(mode: ModeQP) -> bool:
            accepted = fast(mode)
            self.calls += 1
            if self.calls % self.every == 0:
                self.check(mode, accepted)
            return accepted

        def checked_active_set(solve):  # an accepted active-set solve of either entry point
            def run(mode: ModeQP) -> bool:
                accepted = solve(mode)
                if accepted:
                    self.check_active(mode)
                return accepted
            return run

        monkeypatch.setattr(ModeQP, "solve_fast", checked)
        monkeypatch.setattr(ModeQP, "solve_active", checked_active_set(active))
        monkeypatch.setattr(ModeQP, "solve_binding", checked_active_set(binding))

    def check(self, mode: ModeQP, accepted: bool) -> None:
        H, g, A, b, C, lo, hi = mode.H, mode.g, mode.A, mode.b, mode.C, mode.l, mode.u
        if not accepted:
            self.refused += 1
            n, m = mode.n, mode.n_eq
            K = np.block([[H, A.T], [A, np.zeros((m, m))]])
            x = np.linalg.solve(K, np.concatenate([-g, b]))[:n]
            cx = C @ x
            self.refused_feasible += bool(np.all(cx >= lo - KKT_TOL) and np.all(cx <= hi + KKT_TOL))
            return
        self.accepted += 1
        self._kkt(mode, A, b, mode.kkt.lam)

    def check_active(self, mode: ModeQP) -> None:
        """An accepted active-set solve: KKT with the active rows' multipliers of their sign."""
        act = mode.active
        self.active += 1
        rows, upper = act.rows[:act.k], act.upper[:act.k]
        self.torque_rows_held += bool(np.any(rows >= mode.n_fric))
        A = np.vstack([mode.A, mode.C[rows]])
        b = np.concatenate([mode.b, np.where(upper, mode.u[rows], mode.l[rows])])
        lam = act.buf.lam[:len(b)]
        mu = lam[mode.n_eq:]
        # (no rows held: every row the guess started from was dropped, x the fast path's)
        wrong = np.where(upper, -mu, mu)
        self.worst["sign"] = max(self.worst["sign"], float(np.max(wrong, initial=-np.inf)))
        self._kkt(mode, A, b, lam)

    def _kkt(self, mode: ModeQP, A: np.ndarray, b: np.ndarray, lam: np.ndarray) -> None:
        H, g, C, lo, hi = mode.H, mode.g, mode.C, mode.l, mode.u
        x = mode.x
        scale_x = max(1.0, float(np.abs(x).max()))
        stat = np.abs(H @ x + g + A.T @ lam).max() / (np.abs(g).max() + np.abs(H).max() * scale_x)
        eq = np.abs(A @ x - b).max() / (np.abs(b).max() + np.abs(A).max() * scale_x)
        cx = C @ x
        ineq = max(float(np.max(lo - cx)), float(np.max(cx - hi)))
        x_ref = self._proxqp(mode)
        agree = np.abs(x - x_ref).max() / scale_x
        for key, value in (("stationarity", stat), ("equality", eq), ("inequality", ineq),
                           ("agree", agree)):
            self.worst[key] = max(self.worst[key], float(value))

    def _proxqp(self, mode: ModeQP) -> np.ndarray:
        """The whole QP's optimum by ProxQP at eps_abs 1e-10 (updated from the last problem of
        the mode; from scratch if that fails)."""
        qp = self._tight.get(mode.stance)
        args = (mode.H, mode.g, mode.A, mode.b, mode.C, mode.l, mode.u)
        if qp is not None:
            qp.update(*args)
            qp.solve()
        if qp is None or qp.results.info.status != proxqp.QPSolverOutput.PROXQP_SOLVED:
            qp = self._tight[mode.stance] = proxqp.dense.QP(mode.n, mode.n_eq, mode.n_in)
            qp.settings.eps_abs, qp.settings.eps_rel = 1e-10, 0.0
            qp.settings.max_iter, qp.settings.verbose = 10_000, False
            # its default infeasibility thresholds (1e-4) misfire on these feasible problems
            qp.settings.eps_primal_inf = qp.settings.eps_dual_inf = 1e-12
            qp.init(*args)
            qp.solve()
        assert qp.results.info.status == proxqp.QPSolverOutput.PROXQP_SOLVED
        return qp.results.x.copy()

    def assert_exact(self, min_accepted: int, min_active: int = 0) -> None:
        print(f"accepted {self.accepted}, refused {self.refused}, active set {self.active}, "
              f"worst {self.worst}")
        assert self.accepted >= min_accepted and self.active >= min_active
        assert self.worst["sign"] <= KKT_TOL
        assert self.refused_feasible == 0
        assert self.worst["stationarity"] < STATIONARITY
        assert self.worst["equality"] < EQUALITY
        assert self.worst["inequality"] <= KKT_TOL
        assert self.worst["agree"] < AGREE


@pytest.fixture(scope="module")
def talos():
    return robots.load("talos")


def test_fast_path_is_exact_standing(talos, monkeypatch):
    checker = Checker()
    checker.install(monkeypatch)
    log = ex.run_standing(talos, duration=1.0)
    assert log.failures == 0
    checker.assert_exact(min_accepted=1400)  # every tick of a quiet stand: no row binds


@pytest.mark.slow
@pytest.mark.parametrize("binding_first", [True, False])
def test_fast_path_is_exact_through_load_transfer_and_single_support(talos, monkeypatch,
                                                                      binding_first):
    """Every accepted tick is the QP's optimum, with the last tick's active rows tried first
    (the controller's order) and without (so that the fast path itself is refused often)."""
    if not binding_first:
        monkeypatch.setattr(ModeQP, "solve_binding", lambda mode: False)
    checker = Checker(every=2)
    checker.install(monkeypatch)
    log, _ = ex.run_single_support(talos, "left")
    assert log.failures == 0
    checker.assert_exact(min_accepted=2000, min_active=300)
    # the normal-force cap binds while the load is transferred: the fast path is refused at
    # every such tick, or (rows tried first) only where a binding episode starts
    assert checker.refused > (0 if binding_first else 100)


def test_fast_path_is_exact_with_torque_limits_binding(talos, monkeypatch):
    checker = Checker()
    checker.install(monkeypatch)
    talos.reset()
    ctrl = wbc.WholeBodyController(talos, wbc.WBCConfig(torque_limit_scale=0.25))
    for _ in range(100):
        c, _ = wbc.measure.true_com(talos)
        talos.mj_data.ctrl[:] = ctrl.step(wbc.WBCCommand(p_c_cmd=c[:2].copy())).tau
        ex.mujoco.mj_step(talos.mj_model, talos.mj_data)
    # the torque rows bind: solved exactly by the active set holding them, or by the whole QP
    assert checker.torque_rows_held + ctrl.limited_solves > 0 and ctrl.failures == 0
    assert ctrl.fast_path + ctrl.active_set + ctrl.proxqp_solves == ctrl.ticks == 100
    checker.assert_exact(min_accepted=1)


@pytest.mark.slow
def test_fast_path_is_exact_walking_and_stopping(tmp_path, monkeypatch):
    checker = Checker(every=3)
    checker.install(monkeypatch)
    sc = schema.override(catalog.load("emergency-stop"),
                         {"duration": 4.5, "record.rerun": False})
    summary = run(sc, tmp_path / "run", quiet=True)
    assert summary["status"] == "complete" and not summary["fell"]
    solves = summary["timing"]["wbc_solves"]
    assert solves["fast_path"] + solves["active_set"] + solves["fallback"] == solves["ticks"]
    assert solves["ticks"] == 4500
    assert solves["fast_path"] > 0.8 * solves["ticks"]
    checker.assert_exact(min_accepted=1000)


def test_kkt_refuses_a_violated_row_and_a_singular_problem():
    """A 2-variable QP: min |x - (1, 1)|^2 / 2 s.t. x0 = x1, x0 <= hi: accepted while hi >= 1;
    refused (INFEASIBLE) below; SINGULAR when H is not positive definite."""
    H, g = np.eye(2), -np.ones(2)
    A, b = np.array([[1.0, -1.0]]), np.zeros(1)
    C, lo = np.array([[1.0, 0.0]]), np.array([-np.inf])
    buf, x = kkt.KKTBuffers(2, 1, 1), np.zeros(2)
    assert kkt.kkt_solve(H, g, A, b, C, lo, np.array([2.0]), 0.0, buf, x) == kkt.ACCEPTED
    np.testing.assert_allclose(x, [1.0, 1.0], rtol=0, atol=1e-15)
    assert kkt.kkt_solve(H, g, A, b, C, lo, np.array([0.5]), 0.0, buf, x) == kkt.INFEASIBLE
    H_bad = np.diag([1.0, -1.0])
    assert kkt.kkt_solve(H_bad, g, A, b, C, lo, np.array([2.0]), 0.0, buf, x) == kkt.SINGULAR


def test_force_rows_have_no_vdot_part(talos):
    """kkt_solve skips the vdot columns of C's first n_fric rows: they must be zero."""
    ctrl = wbc.WholeBodyController(talos)
    for mode in ctrl.modes.values():
        assert not mode.C[:mode.n_fric, :mode.nv].any()
        assert mode.C[:mode.n_fric, mode.nv:].any()


def _brute_force_optimum(H, g, A, b, C, lo, hi):
    """The QP's optimum by enumerating every choice of active rows (each at its lower or upper
    bound, or free), solving its KKT system with numpy and keeping the one that is feasible
    with multipliers of the right sign: independent of wbc.kkt."""
    n, m0, rows = H.shape[0], A.shape[0], C.shape[0]
    for choice in itertools.product((None, "l", "u"), repeat=rows):
        held = [(i, side) for i, side in enumerate(choice) if side is not None]
        if any((side == "l" and not np.isfinite(lo[i])) or (side == "u" and not np.isfinite(hi[i]))
               for i, side in held):
            continue
        A_e = np.vstack([A] + [C[i:i + 1] for i, _ in held])
        b_e = np.concatenate([b, [lo[i] if side == "l" else hi[i] for i, side in held]])
        m = A_e.shape[0]
        K = np.block([[H, A_e.T], [A_e, np.zeros((m, m))]])
        if np.linalg.matrix_rank(K) < n + m:
            continue
        sol = np.linalg.solve(K, np.concatenate([-g, b_e]))
        x, mu = sol[:n], sol[n + m0:]
        cx = C @ x
        if np.any(cx < lo - 1e-9) or np.any(cx > hi + 1e-9):
            continue
        if all((mu_i >= -1e-9) if side == "u" else (mu_i <= 1e-9)
               for mu_i, (_, side) in zip(mu, held, strict=True)):
            return x
    raise AssertionError("no KKT point: the test QP is infeasible")


def test_guessed_active_set_reaches_the_brute_force_optimum():
    """On random strictly convex QPs (6 unknowns, H block-diagonal as the WBC's, 2 equalities,
    6 two-sided rows), active_set_iterate from an empty guess, and from a wrong one, either
    returns the optimum found by enumerating every active set (to 1e-9) or declines: it never
    accepts anything else."""
    rng = np.random.default_rng(17)
    accepted = 0
    for _ in range(60):
        n, nv, m0, rows = 6, 3, 2, 6
        H = np.zeros((n, n))
        for i0, i1 in ((0, nv), (nv, n)):
            R = rng.normal(size=(i1 - i0, i1 - i0))
            H[i0:i1, i0:i1] = R @ R.T + 0.5 * np.eye(i1 - i0)
        g, A, b = rng.normal(size=n), rng.normal(size=(m0, n)), rng.normal(size=m0) * 0.1
        C = rng.normal(size=(rows, n))
        lo, hi = -rng.uniform(0.05, 0.6, rows), rng.uniform(0.05, 0.6, rows)
        x_ref = _brute_force_optimum(H, g, A, b, C, lo, hi)
        for start in ("empty", "wrong"):
            act, x = kkt.ActiveSet(n, nv, m0, max_rows=rows, n_rows=rows), np.zeros(n)
            if start == "wrong":
                act.k = 2
                act.rows[:2], act.upper[:2] = rng.choice(rows, 2, replace=False), [True, False]
            else:
                buf = kkt.KKTBuffers(n, nv, m0)
                if kkt.kkt_solve(H, g, A, b, C, lo, hi, 1e-12, buf, x) == kkt.ACCEPTED:
                    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-9)
                    continue
            out = kkt.active_set_iterate(H, g, A, b, C, lo, hi, 1e-12, act, x, max_iter=30,
                                         start_at_x=start == "empty")
            if out == kkt.ACCEPTED:
                accepted += 1
                np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-9)
    assert accepted >= 60  # most problems are solved, not declined


def _recorded_mode(talos, path) -> ModeQP:
    """A double-support ModeQP holding a QP recorded by the controller (wbc/data), with the
    active rows the recorded tick started from."""
    data = np.load(path)
    nv = talos.pin_model.nv
    mode = ModeQP(("left", "right"), nv, nv - 6, wbc.WBCConfig())
    for name in ("H", "g", "A", "b", "C", "l", "u"):
        getattr(mode, name)[...] = data[name]
    k = int(data["k"])
    mode.active.k, mode.binding = k, bool(data["binding"])
    mode.active.rows[:k], mode.active.upper[:k] = data["rows"], data["upper"]
    return mode


def test_active_rows_that_lead_astray_are_retried_from_the_fast_path(talos):
    """A calibration walk's tick (TALOS, the MPC's cCoP step onto a landed, seated sole): the last
    tick's 3 active rows do not reach the KKT conditions in ACTIVE_SOLVES solves, and ProxQP at
    its default infeasibility thresholds called the QP primal infeasible (the controller then
    held the last torques: a 61 mm, 1 ms lag). solve_active now starts once more from the
    equality-constrained optimum: the KKT conditions hold (checked here by numpy), and the whole
    QP's optimum by ProxQP at 1e-10 agrees; and ProxQP with the controller's thresholds solves
    it too."""
    path = Path(__file__).parent / "data" / "warm_rows_astray.npz"
    stale = _recorded_mode(talos, path)
    assert not stale._active_set(ACTIVE_SOLVES)  # the last tick's rows alone: no verdict
    mode = _recorded_mode(talos, path)
    assert not mode.solve_binding() and not mode.solve_fast()
    assert mode.solve_active()
    checker = Checker()
    checker.check_active(mode)
    checker.assert_exact(min_accepted=0, min_active=1)
    default = _recorded_mode(talos, path)
    default.qp.qp.settings.eps_primal_inf = default.qp.qp.settings.eps_dual_inf = 1e-4
    assert default.solve()[1] == "PROXQP_PRIMAL_INFEASIBLE"  # what the controller met
    ok, status, _ = _recorded_mode(talos, path).solve()
    assert ok, status
