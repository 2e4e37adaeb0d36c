"""A campaign's figures (matplotlib, Agg), from its table rows: written to ``<out>/figures/``.

- ``utilisation.png``: the distribution of each variable's utilisation over the runs (1 = the
  bound reached), one box per variable with every run as a dot;
- ``wbc_error.png``: each run's largest realised WBC error against its budget (the line
  error = budget: a run above it broke the assumption the budget makes);
- ``worst_runs.png``: the runs of highest utilisation, each labelled by its id and axis values.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["draw_all"]


def _finite(values) -> list[float]:
    return [v for v in values if v is not None and math.isfinite(v)]


def draw_all(rows: list[dict], axes: list[str], out: Path, worst: int = 10) -> list[Path]:
    """Draw the three figures; the paths written (a figure with no data is left out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    written = []
    cols = sorted({c for r in rows for c in r if c.startswith("utilisation.")})
    data = [(c.split(".", 1)[1], _finite(r.get(c) for r in rows)) for c in cols]
    data = [(name, vals) for name, vals in data if vals]
    if data:
        fig, ax = plt.subplots(figsize=(max(6.0, 0.55 * len(data)), 4.0))
        ax.boxplot([v for _, v in data], showfliers=False)
        for i, (_, vals) in enumerate(data, start=1):
            ax.plot([i] * len(vals), vals, ".", alpha=0.5, color="tab:blue")
        ax.axhline(1.0, color="tab:red", lw=1, label="bound")
        ax.set_xticks(range(1, len(data) + 1), [n for n, _ in data], rotation=60)
        ax.set_ylabel("max |error| / bound")
        ax.set_title(f"utilisation per variable, {max(len(v) for _, v in data)} of "
                     f"{len(rows)} runs")
        ax.legend()
        written.append(_save(fig, fig_dir / "utilisation.png", plt))
    pairs = [(r["wbc_budget_m"], r["wbc_error_max_m"]) for r in rows
             if _finite([r.get("wbc_budget_m")]) and _finite([r.get("wbc_error_max_m")])]
    if pairs:
        fig, ax = plt.subplots(figsize=(5.0, 4.0))
        budget, err = zip(*pairs, strict=True)
        ax.plot([1e3 * b for b in budget], [1e3 * e for e in err], "o", alpha=0.6)
        top = 1e3 * max(max(budget), max(err), 1e-6)
        ax.plot([0, top], [0, top], color="tab:red", lw=1, label="error = budget")
        ax.set_xlabel("WBC budget [mm]")
        ax.set_ylabel("largest realised WBC error [mm]")
        ax.set_title("realised WBC error against its budget")
        ax.legend()
        written.append(_save(fig, fig_dir / "wbc_error.png", plt))
    ranked = [r for r in rows if _finite([r.get("utilisation_max")])]
    ranked = sorted(ranked, key=lambda r: r["utilisation_max"], reverse=True)[:worst]
    if ranked:
        labels = [f"{r['run_id'][:8]} " + " ".join(f"{a}={r.get(a)}" for a in axes)
                  for r in ranked]
        text_in = 0.065 * max(len(label) for label in labels)  # 7 pt labels [inch]
        fig, ax = plt.subplots(figsize=(text_in + 5.0, 0.45 * len(ranked) + 1.2))
        colours = ["tab:red" if not r.get("passed") else "tab:green" for r in ranked]
        ax.barh(range(len(ranked)), [r["utilisation_max"] for r in ranked], color=colours)
        ax.set_yticks(range(len(ranked)), labels, fontsize=7)
        ax.invert_yaxis()
        ax.axvline(1.0, color="black", lw=1)
        ax.set_xlabel("largest utilisation of any bound (red: not passed)")
        ax.set_title("worst runs")
        fig.subplots_adjust(left=(text_in + 0.2) / (text_in + 5.0), right=0.95,
                            bottom=0.9 / (0.45 * len(ranked) + 1.2))
        written.append(_save(fig, fig_dir / "worst_runs.png", plt, tight=False))
    return written


def _save(fig, path: Path, plt, tight: bool = True) -> Path:
    if tight:
        fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
