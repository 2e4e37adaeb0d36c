"""The WBC's fast path (wbc.kkt) is exact: on recorded closed-loop ticks, every solution it accepts
satisfies the QP's KKT conditions and equals the whole QP's optimum found by ProxQP at a tight
tolerance; every tick it refuses has an equality-constrained optimum that does violate a row. The
same holds for the active-set solve (the last ProxQP solution's active rows as equalities), its
multipliers' signs included.

Recorded states: standing, the single-support manoeuvre (double-support load transfer under a
ramped normal-force cap, single support, touch-down), standing with the torque limits scaled to a
quarter (torque rows binding), and a MuJoCo walk with an emergency stop (tests/scenarios' catalog).
"""

from __future__ import annotations

import numpy as np
import pytest

import robots
import wbc
from controller.qp_backend import proxqp
from scenarios import catalog, schema
from scenarios.runner import run
from tools import wbc_experiments as ex
from wbc import kkt
from wbc.qp import KKT_TOL, ModeQP

# Tolerances, in the units of x (vdot rad/s^2 or m/s^2, forces N), relative to max(1, |x|_inf):
STATIONARITY = 1e-9  # |H x + g + A^T lam|_inf, relative to |g|_inf + |H|_inf |x|_inf
EQUALITY = 1e-9  # |A x - b|_inf, relative to |b|_inf + |A|_inf |x|_inf
AGREE = 1e-6  # |x_fast - x_proxqp|_inf (ProxQP at eps_abs 1e-10)


class Checker:
    """Wraps ModeQP.solve_fast: each call's outcome is checked against numpy and ProxQP."""

    def __init__(self, every: int = 1):
        self.every, self.calls = every, 0
        self.accepted = self.refused = self.active = 0
        self.worst = {"stationarity": 0.0, "equality": 0.0, "inequality": 0.0, "agree": 0.0,
                      "sign": -np.inf}  # sign: the most wrong-signed active multiplier
        self.refused_feasible = 0  # refusals whose numpy KKT solution held every row: a bug
        self._tight: dict[tuple, proxqp.dense.QP] = {}

    def install(self, monkeypatch) -> None:
        fast, active = ModeQP.solve_fast, ModeQP.solve_active

        def checked(mode: ModeQP) -> bool:
            accepted = fast(mode)
            self.calls += 1
            if self.calls % self.every == 0:
                self.check(mode, accepted)
            return accepted

        def checked_active(mode: ModeQP) -> bool:
            accepted = active(mode)
            if accepted:
                self.check_active(mode)
            return accepted

        monkeypatch.setattr(ModeQP, "solve_fast", checked)
        monkeypatch.setattr(ModeQP, "solve_active", checked_active)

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
        A = np.vstack([mode.A, mode.C[rows]])
        b = np.concatenate([mode.b, np.where(upper, mode.u[rows], mode.l[rows])])
        lam = act.buf.lam[:len(b)]
        mu = lam[mode.n_eq:]
        self.worst["sign"] = max(self.worst["sign"], float(np.max(np.where(upper, -mu, mu))))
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
def test_fast_path_is_exact_through_load_transfer_and_single_support(talos, monkeypatch):
    checker = Checker(every=2)
    checker.install(monkeypatch)
    log, _ = ex.run_single_support(talos, "left")
    assert log.failures == 0
    checker.assert_exact(min_accepted=2000, min_active=300)
    assert checker.refused > 100  # the normal-force cap binds while the load is transferred


def test_fast_path_is_exact_with_torque_limits_binding(talos, monkeypatch):
    checker = Checker()
    checker.install(monkeypatch)
    talos.reset()
    ctrl = wbc.WholeBodyController(talos, wbc.WBCConfig(torque_limit_scale=0.25))
    for _ in range(100):
        c, _ = wbc.measure.true_com(talos)
        talos.mj_data.ctrl[:] = ctrl.step(wbc.WBCCommand(p_c_cmd=c[:2].copy())).tau
        ex.mujoco.mj_step(talos.mj_model, talos.mj_data)
    assert ctrl.limited_solves > 0 and ctrl.failures == 0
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
