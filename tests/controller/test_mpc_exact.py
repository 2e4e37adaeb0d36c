"""The walking MPC's exact solve (controller.walking.dual) gives the QP's optimum: on every QP of
two recorded MuJoCo walks (data/mpc_problems.npz: a 10-step walk to its end, an emergency stop),
on random perturbations of them, and in closed loops with early and late stops (P->CCdot and
Pd->XP). Checked three ways: the KKT conditions, ProxQP as the MPC used it before (eps_abs 1e-7:
the same decision variables within 1e-6 m, the objective within 1e-7 relative) and ProxQP solved
to 1e-10 (within 1e-8 m)."""

from __future__ import annotations

import dataclasses

import mpc_problems
import numpy as np
import pytest

from controller.models import CoMModel, Gains
from controller.qp_backend import proxqp
from controller.walking import (
    MPCConfig,
    RobustWalkingMPC,
    Tightening,
    diagnose,
    dual,
    mpc_closed_loop,
    solve,
)
from controller.walking.assemble import FAMILIES

CFG = MPCConfig()
TIGHT_CFG = dataclasses.replace(CFG, eps_abs=1e-10, max_iter=100000, max_iter_in=1500)
NONE = (np.zeros(0, dtype=np.int64), np.zeros(0))


@pytest.fixture(scope="module")
def recorded():
    return mpc_problems.load()


def assert_kkt(problem, z, y, tol=dual.TOL):
    """Primal feasibility, multiplier signs, complementarity and stationarity within tol."""
    H, g, C, lo, hi = problem
    cz = C @ z
    assert np.all(cz <= hi + tol) and np.all(cz >= lo - tol)
    assert np.all(y[cz < hi - tol] <= tol)  # a positive multiplier only at an upper bound
    assert np.all(y[cz > lo + tol] >= -tol)  # a negative one only at a lower bound
    assert np.abs(H @ z + g + C.T @ y).max() <= tol * max(1.0, np.abs(g).max())


def proxqp_solution(problem, cfg=CFG):
    H, _, C, _, _ = problem
    qp = solve.new_qp(cfg, H.shape[0], C.shape[0], problem)
    return qp.results.info.status, np.array(qp.results.x)


def objective(problem, z):
    H, g = problem[:2]
    return 0.5 * z @ H @ z + g @ z


def assert_same_optimum(problem, z):
    status, z_today = proxqp_solution(problem)
    assert status == proxqp.QPSolverOutput.PROXQP_SOLVED
    assert np.abs(z - z_today).max() <= 1e-6
    f, f_today = objective(problem, z), objective(problem, z_today)
    assert abs(f - f_today) <= 1e-7 * max(1.0, abs(f))
    _, z_tight = proxqp_solution(problem, TIGHT_CFG)
    assert np.abs(z - z_tight).max() <= 1e-8


def test_recorded_walk_problems_cold_and_warm(recorded):
    """Every recorded QP, cold and warm-started along its run as the MPC does: the optimum."""
    tags = {tag.split(" b=")[0] for _, tag in recorded}
    assert len(tags) == 4 and any("stopped=True" in tag for _, tag in recorded)
    warm = {}
    for problem, tag in recorded:
        key = tag.split(" b=")[0]
        st, z, y, _, _, _ = dual.solve(problem, *NONE)
        assert st == dual.OPTIMAL, tag
        assert_kkt(problem, z, y)
        assert_same_optimum(problem, z)
        st_w, z_w, y_w, rows_w, nu_w, _ = dual.solve(problem, *warm.get(key, NONE))
        assert st_w == dual.OPTIMAL, tag
        assert_kkt(problem, z_w, y_w)
        assert np.abs(z_w - z).max() <= 1e-9, tag  # one optimum whatever the start
        ineq = problem[3][rows_w] != problem[4][rows_w]
        warm[key] = (rows_w[ineq], nu_w[ineq])


def test_perturbed_problems(recorded):
    """Random shifts of the measured-state-dependent vectors and of the bounds move the active
    set; the answer is the optimum, or INFEASIBLE exactly when ProxQP finds it infeasible."""
    rng = np.random.default_rng(15)
    counts = {dual.OPTIMAL: 0, dual.INFEASIBLE: 0}
    compared = 0
    m = len(recorded[0][0][3])
    # every row in one family: the LP's largest slack over all rows
    layout = ({f: slice(0, m if f == "cop" else 0) for f in FAMILIES},
              {f: m if f == "cop" else 0 for f in FAMILIES})
    for problem, tag in recorded[::4]:
        H, g, C, lo, hi = problem
        two_sided = (lo > -1e19) & (hi < 1e19) & (lo != hi)  # not the initial (Z) rows
        for scale in (0.002, 0.01):
            shift = np.where(two_sided, rng.normal(0.0, scale, len(lo)), 0.0)
            p = (H, g * (1.0 + rng.normal(0.0, 0.2, len(g))), C, lo + shift, hi + shift)
            st, z, y, _, _, _ = dual.solve(p, *NONE)
            assert st in counts, tag
            counts[st] += 1
            if st == dual.OPTIMAL:
                assert_kkt(p, z, y)  # a feasible point meeting the KKT conditions: the optimum
                status, z_tight = proxqp_solution(p, TIGHT_CFG)
                if status == proxqp.QPSolverOutput.PROXQP_SOLVED:  # at 1e-10 it may give up
                    compared += 1
                    assert np.abs(z - z_tight).max() <= 1e-7
            else:  # the LP phase needs slack: no point meets every row
                assert sum(diagnose.elastic(p, *layout).values()) > 1e-9, tag
        empty_z = np.where(lo < -1e19, hi - 0.05, hi)  # the initial rows: Z shrunk to nothing
        st, *_ = dual.solve((H, g, C, lo, empty_z), *NONE)
        assert st == dual.INFEASIBLE, tag
        counts[st] += 1
    assert counts[dual.OPTIMAL] > 100 and counts[dual.INFEASIBLE] > 10, counts
    assert compared > 0.8 * counts[dual.OPTIMAL]


def test_infeasible_problem_goes_to_proxqp_and_is_counted():
    """A cycle the exact solve cannot answer is ProxQP's, counted, with today's failure report."""
    model = CoMModel("pcc", 3.35)
    gains = Gains(k=2.5, lam=1.0 / 3.35)
    tight = Tightening.numeric(model, 0.02, gains, 0.003)
    mpc = RobustWalkingMPC(model, 0.02, gains, MPCConfig(t_start=0.5), tight, tight)
    plan = mpc.solve(0.0, np.array([[0.5, 0.0], [0.0, 0.0]]))  # the CoM far outside its box
    assert not plan.feasible and mpc.n_infeasible == 1
    assert mpc.n_fallbacks >= 1 and "violated" in plan.cause


def lip(model_name: str, tau: float, stop_frac: float | None, seed: int):
    omega = 3.35
    if model_name == "pcc":
        model, gains = CoMModel("pcc", omega), Gains(k=2.5, lam=1.0 / omega)
    else:
        model, gains = CoMModel("pdxp", omega, 20.0), Gains(k=3.0, lam=0.05)
    tight = Tightening.numeric(model, tau, gains, 0.003)
    mpc = RobustWalkingMPC(model, tau, gains, MPCConfig(v_cmd=(0.2, 0.02), t_start=0.5),
                           tight, tight)
    stop = None if stop_frac is None else round((3.2 + 0.8 * stop_frac) / tau) * tau
    return mpc, mpc_closed_loop(mpc, 7.0, 0.003, seed, stop_at=stop)


@pytest.mark.parametrize("model_name, tau, stop_frac", [
    ("pcc", 0.01, 0.1), ("pcc", 0.02, 0.9), ("pdxp", 0.01, 0.2), ("pdxp", 0.02, 0.7)])
def test_closed_loop_every_cycle_exact(model_name, tau, stop_frac, monkeypatch):
    """Every cycle of a walk with an early or late stop: the exact solve answers (no fallback)
    and its plan is each QP's optimum."""
    problems = []
    original = RobustWalkingMPC._assemble

    def capture(self, *args):
        problems.append(original(self, *args))
        return problems[-1]

    monkeypatch.setattr(RobustWalkingMPC, "_assemble", capture)
    mpc, ticks = lip(model_name, tau, stop_frac, seed=3)
    for tick in ticks:
        if tick.plan is not None:
            assert tick.plan.feasible and tick.plan.status == "solved"
            ax_u = [tick.plan.u_ref[ax] for ax in (0, 1)]
            for ax, problem in zip((0, 1), problems[-2:], strict=True):
                st, z, y, _, _, _ = dual.solve(problem, *NONE)
                assert st == dual.OPTIMAL
                assert np.abs(z[: mpc.N] - ax_u[ax]).max() <= 1e-9
    assert mpc.n_fallbacks == 0 and mpc.n_exact == 2 * mpc.n_solves and mpc.stopped
    for problem in problems[::7]:
        st, z, y, _, _, _ = dual.solve(problem, *NONE)
        assert_kkt(problem, z, y)
        assert_same_optimum(problem, z)
