"""Golden runs: fixed-seed scenarios and the thesis figures, recorded through the public CLI only.

What is kept of each run: every ``/feedback`` message, ``summary.json`` without its ``timing``
(wall-clock figures), and the text ``boundwalk check`` prints. Of ``boundwalk figures``: every
figure's data file. The recording reads the MCAP with the ``mcap`` library directly, so this file
does not depend on the package layout it guards.

    python tests/golden/golden.py record   # rewrite tests/golden/data (a deliberate change)
    python tests/golden/golden.py compare  # exit 1 and name the first difference
"""

from __future__ import annotations

import gzip
import json
import re
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

from mcap.reader import make_reader

HERE = Path(__file__).parent
DATA = HERE / "data"
CATALOG = HERE / "catalog"
BOUNDWALK = [sys.executable, "-m", "scenarios.cli"]
# MuJoCo runs compare within TOLERANCE, the linear plant and the figures bit for bit. On one
# machine the MuJoCo runs are bit-identical from one process to the next since ProxQP is loaded as
# its generic build (controller.qp_backend; its AVX2/AVX512 builds gave two runs of one walk that
# differed by 1.7e-11 to 5.5e-8 m; tests/scenarios/test_determinism.py holds the identity); the
# tolerance is for another machine, whose MuJoCo, Pinocchio and numba may round differently.
# The MuJoCo data were re-recorded when the WBC's exact fast path (wbc.kkt) replaced ProxQP's
# eps_abs = 1e-6 solutions on most ticks: against the previous recording the largest change was
# 1.8e-5 m in one tick's realised cCoP (walk-all-disturbances, tick 308; states within 1.8e-7 m,
# a utilisation 0.9017934 -> 0.9017920), every check verdict and exit code unchanged.
# Re-recorded when the true CoP's support check came (issue 13): /feedback bit-identical; the
# summaries gained their "true_cop" entry and the check texts one "true CoP" line, nothing else.
# Re-recorded when the MPC's initial set counted the Smith predictor's miss of a touch-down inside
# the delay window (controller.uncertainty.within_period_miss): walk-all-disturbances (10 ms
# delay) plans from its first tick on a smaller Z (-) E, its states moved by up to ~1 mm, its
# bounds unchanged, 0 violations; the true CoP's polygon now takes any loaded sole (margins of the
# walks' light-load steps). The other runs' /feedback within 1e-6.
# Re-recorded when u_peak came to count that miss through K (every delayed walk's bounds grow)
# and the catalogue walks moved to tau = 25 ms (the envelope no longer certifies 0.2 m/s at 20
# ms): walk-5s and walk-all-disturbances-5s are new runs (0 violations, check exit 0, the 1 ms
# check and the true CoP passed); stand-3s, lip-worst-case and the figures unchanged.
# Re-recorded at the sixth TALOS calibration (budgets at the 90 % limit of the 1e-4 quantile) with
# the catalogue walks at 1 mm errors and walk-all-disturbances at a 2 ms delay: walk-5s's pc bound
# 32.3 -> 38.9 mm (its cell's zoh budget 4.1 -> 8.6 mm), walk-all-disturbances-5s's 48.7 ->
# 47.1 mm; both passed, 0 violations; stand-3s, lip-worst-case and the figures unchanged.
# Re-recorded when the WBC's active set became a guess-and-check iteration (wbc.kkt.
# active_set_iterate: ticks ProxQP solved to its eps_abs are now solved exactly): against the
# previous recording walk-all-disturbances-5s's states moved by at most 2.6e-7 m, its realised
# cCoP by 1.4e-5 m in one tick, walk-5s's by 8.1e-9 and 4.5e-7 m, stand-3s's by 2.9e-11 and
# 2.3e-9 m; every utilisation (5 digits), violation count and verdict unchanged.
# Re-recorded at the tenth TALOS calibration (after the late-stop rule at the acting plan): the
# 25 ms / 0.2 m/s cell's zoh budget 4.98 -> 4.33 mm, so both walks' u_peak and tubes shrink and
# the MPC plans on the tighter tube: walk-5s u_peak 13.47 -> 12.72 mm, pc bound 34.7 -> 33.0 mm
# (max error 18.4 -> 17.7 mm); walk-all-disturbances-5s 16.27 -> 15.44 mm, 45.8 -> 43.8 mm
# (27.2 -> 27.0 mm); both passed, 0 violations; stand-3s, lip-worst-case, figures unchanged.
# Re-recorded at the eleventh TALOS calibration (stops stratified by gait phase) and with the WBC
# trying the last tick's active rows first (the same optimum): the 25 ms / 0.2 m/s cell's zoh
# budget 4.33 -> 4.71 mm: walk-5s u_peak 12.72 -> 13.16 mm, pc bound 33.0 -> 34.0 mm (max error
# 17.7 -> 18.1 mm); walk-all-disturbances-5s 15.44 -> 15.61 mm, pc bound 43.8 -> 43.6 mm (its
# optimal gains re-chosen for the new sources: k 2.319 -> 2.374, lam 0.267 -> 0.272; max error
# 27.0 -> 26.6 mm); both passed, 0 violations.
# Re-recorded at the twelfth (60 runs a cell): the cell's zoh budget 4.71 -> 4.32 mm: walk-5s
# u_peak 13.16 -> 12.71 mm, pc bound 34.0 -> 33.0 mm (max error 18.1 -> 17.7 mm);
# walk-all-disturbances-5s 15.61 -> 15.36 mm, 43.6 -> 43.5 mm (26.6 -> 26.9 mm); both passed.
# Re-recorded at the fifteenth (cells split by direction; TALOS's touch-down force compensation,
# scenarios.sim.gaits): the walks' cell is now 25 ms / 0.2 m/s forward, zoh budget 4.32 -> 1.82
# mm: walk-5s u_peak 12.71 -> 9.81 mm, pc bound 33.0 -> 26.5 mm (max error 17.7 -> 16.3 mm);
# walk-all-disturbances-5s 15.36 -> 11.58 mm, 43.5 -> 33.6 mm (26.9 -> 22.6 mm); both passed.
# Re-recorded at the eighteenth (seating the landed sole, the WBC active set's retry, ProxQP's
# infeasibility thresholds): walk-5s within 2.8e-5 m (realised cCoP; its bounds +0.5 um, the
# cell's zoh budget 1.82 -> 1.817 mm); walk-all-disturbances-5s's states by up to 1.3 mm (x_ref),
# its cCoP max error 22.6 -> 22.1 mm, bounds +2 um; both passed, 0 violations.
TOLERANCE = {"stand-3s": 1e-6, "walk-5s": 1e-6, "walk-all-disturbances-5s": 1e-6}
# name -> (scenario file of today's catalogue, copied as it was, and the simulated time [s])
RUNS = {
    "lip-worst-case": ("lip_worst_case.toml", None),
    "stand-3s": ("stand.toml", 3.0),
    "walk-5s": ("walk.toml", 5.0),
    "walk-all-disturbances-5s": ("walk_all_disturbances.toml", 5.0),
}
# The figure data were re-recorded when Fig. 5.6 gained its canonical lam ("lam_canonical" per
# curve and "lam_rel", issue 18): nothing else in any figure's data changed.
FIGURE_GRID = "30"  # map points per axis: small enough for CI, large enough to cover every branch


def _toml_line(key: str, value) -> str:
    return f"{key} = {json.dumps(value)}"


def scenario_file(name: str, tmp: Path) -> Path:
    """The catalogue file of ``name`` with its duration shortened and no Rerun recording."""
    source, duration = RUNS[name]
    text = (CATALOG / source).read_text()
    raw = tomllib.loads(text)
    if duration is not None:
        assert "duration" in raw
        text = "\n".join(_toml_line("duration", duration) if line.startswith("duration")
                         else line for line in text.splitlines())
    text += "\n[record]\nrerun = false\n" if "record" not in raw else ""
    path = tmp / f"{name}.toml"
    path.write_text(text + "\n")
    return path


def feedback_messages(mcap_path: Path) -> list[dict]:
    with open(mcap_path, "rb") as f:
        return [json.loads(m.data) for _, ch, m in make_reader(f).iter_messages()
                if ch.topic == "/feedback"]


def record_run(name: str, tmp: Path) -> dict:
    out = tmp / name
    path = scenario_file(name, tmp)
    subprocess.run([*BOUNDWALK, "run", str(path), "--out", str(out), "--quiet"],
                   check=False, capture_output=True, text=True)
    summary = json.loads((out / "summary.json").read_text())
    summary.pop("timing", None)
    check = subprocess.run([*BOUNDWALK, "check", str(out)], capture_output=True, text=True)
    return {"feedback": feedback_messages(out / "data.mcap"), "summary": summary,
            "check": {"stdout": check.stdout, "code": check.returncode}}


def record_figures(tmp: Path) -> dict:
    out = tmp / "figures"
    subprocess.run([*BOUNDWALK, "figures", "--out", str(out), "--grid", FIGURE_GRID, "--quiet"],
                   check=True, capture_output=True)
    return {p.name: json.loads(p.read_text()) for p in sorted(out.glob("*.json"))}


def record_all(names=None, figures: bool = True) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        got = {name: record_run(name, Path(tmp)) for name in (names or RUNS)}
        if figures:
            got["figures"] = record_figures(Path(tmp))
    return got


def load(name: str):
    with gzip.open(DATA / f"{name}.json.gz", "rt") as f:
        return json.load(f)


def save(name: str, value) -> None:
    DATA.mkdir(exist_ok=True)
    with gzip.GzipFile(DATA / f"{name}.json.gz", "wb", mtime=0) as f:
        f.write(json.dumps(value, sort_keys=True).encode())


def _close(a: float, b: float, tol: float) -> bool:
    return a == b or abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def _numbers(text: str) -> list[str]:
    return re.findall(r"[-+]?\d*\.?\d+(?:e[-+]?\d+)?|[^\s\d]+", text)


def first_difference(a, b, path: str = "", tol: float = 0.0) -> str | None:
    """Where two JSON values first differ, or None. Numbers compare within ``tol`` (relative
    above 1, absolute below; 0: bit for bit); a printed table compares number by number."""
    if tol and path.endswith("stdout") and isinstance(a, str) and isinstance(b, str):
        a, b = _numbers(a), _numbers(b)
        if len(a) == len(b):
            a = [float(x) if x[-1].isdigit() else x for x in a]
            b = [float(x) if x[-1].isdigit() else x for x in b]
    if tol and isinstance(a, int | float) and isinstance(b, int | float):
        ok = _close(float(a), float(b), 1e-4 if "stdout" in path else tol)
        return None if ok else f"{path}: {a!r} != {b!r} (tolerance {tol:g})"
    if type(a) is not type(b):
        return f"{path}: {type(a).__name__} {a!r:.80} != {type(b).__name__} {b!r:.80}"
    if isinstance(a, dict):
        if set(a) != set(b):
            return f"{path}: keys differ: {sorted(set(a) ^ set(b))}"
        for k in a:
            found = first_difference(a[k], b[k], f"{path}.{k}", tol)
            if found:
                return found
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            found = first_difference(x, y, f"{path}[{i}]", tol)
            if found:
                return found
        return None
    return None if a == b else f"{path}: {a!r:.80} != {b!r:.80}"


def main(argv: list[str]) -> int:
    got = record_all()
    if argv[:1] == ["record"]:
        for name, value in got.items():
            save(name, value)
        return 0
    for name, value in got.items():
        found = first_difference(load(name), value, name, TOLERANCE.get(name, 0.0))
        if found:
            print(found)
            return 1
    print("golden: identical")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
