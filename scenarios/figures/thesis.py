"""The thesis's figures, regenerated headless: ``boundwalk figures --out DIR``.

Every figure is a PNG whose name and title carry the thesis figure number, with the numbers behind
it in a JSON file of the same stem (``fig3.2_stable_gains_pcc.png`` + ``.json``), so a reader (or a
test) can check what was drawn without reading pixels:

- Figs. 3.2, 3.3: the stable gain sets of P->CCdot and Pd->XP, triangles in (1/k, lam) (Jury,
  3.46-3.60), vertices labelled with the caption formulas;
- Figs. 4.1, 4.2: minimum RPI sets Z (analytic vertices, ch. 4) with the worst-case sums reaching
  z0 (red) and the next vertices z1, z2, z3 (blue, green, orange), against the outer
  epsilon-approximation of Rakovic et al. 2005 (dotted): real poles both positive / of opposite
  signs (Fig. 4.1), complex poles (Fig. 4.2); the gains are placed to produce those poles;
- Figs. 5.1-5.5 (ch. 5 by title, DESIGN.md "Beyond the seed text"): maps over the gain plane:
  behaviour regions from the poles of A + BK, lines of gains for a given pole (tangent to the
  double-pole curve), level curves of the cCoP ratio r = 1 + sum |K A_K^i B| and of the cCoP bound
  r u_peak(K), with the optimal gain marked;
- Fig. 5.6: the optimal cCoP bound against the sampling period (1-300 ms), estimation- and
  actuation-dominated uncertainty;
- Figs. 5.11-5.13: Pd->XP on soft and stiff ground: level curves of r and of the bound, and the
  optimal bound against the compliance gamma and the period tau.

This module is the registry and the command; the numbers are computed in
``scenarios.figures.compute`` (and ``.chains`` for Figs. 4.1-4.2), drawn in
``scenarios.figures.draw`` (the level maps in ``.draw_levels``). Pure numpy + matplotlib (Agg);
MuJoCo is never imported (``--robot`` loads the robot description only to read its omega).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from controller.errors import BoundwalkError
from scenarios import exits
from scenarios.figures import compute
from scenarios.figures.compute import DEFAULT_OMEGA, GAMMA, GRID, TAU_MAPS, Context, FigureData
from scenarios.inputs import check_count, check_omega, check_period
from scenarios.runlog.mcap import jsonable


@dataclass(frozen=True)
class Figure:
    """One thesis figure: the stem of its two files, the function computing its numbers and the
    name of the one drawing them in ``scenarios.figures.draw`` (or ``draw_levels``).

    The drawing is named, not referenced, so that registering the command (every ``boundwalk``
    start-up) does not import matplotlib.
    """

    stem: str
    compute: Callable[[Context], FigureData]
    draw: str

    def drawing(self) -> Callable:
        """The drawing function: ``draw`` is a name in ``scenarios.figures.draw``, or
        ``module.name`` for another module of ``scenarios.figures`` (``draw_levels``)."""
        import importlib

        module, _, name = self.draw.rpartition(".")
        return getattr(importlib.import_module(f"scenarios.figures.{module or 'draw'}"), name)


FIGURES: dict[str, Figure] = {
    "3.2": Figure("fig3.2_stable_gains_pcc", compute.fig_3_2, "fig_3_2"),
    "3.3": Figure("fig3.3_stable_gains_pdxp", compute.fig_3_3, "fig_3_3"),
    "4.1": Figure("fig4.1_mrpi_real_poles", compute.fig_4_1, "fig_4_1"),
    "4.2": Figure("fig4.2_mrpi_complex_poles", compute.fig_4_2, "fig_4_2"),
    "5.1": Figure("fig5.1_behaviours_pcc", compute.fig_5_1, "behaviour_map"),
    "5.2": Figure("fig5.2_behaviours_pdxp", compute.fig_5_2, "behaviour_map"),
    "5.3": Figure("fig5.3_pole_lines_pcc", compute.fig_5_3, "fig_5_3"),
    "5.4": Figure("fig5.4_ratio_levels_pcc", compute.fig_5_4, "draw_levels.fig_5_4"),
    "5.5": Figure("fig5.5_bound_levels_pcc", compute.fig_5_5, "draw_levels.fig_5_5"),
    "5.6": Figure("fig5.6_bound_vs_period", compute.fig_5_6, "fig_5_6"),
    "5.11": Figure("fig5.11_ratio_levels_soft_stiff", compute.fig_5_11, "draw_levels.fig_5_11"),
    "5.12": Figure("fig5.12_bound_levels_soft_stiff", compute.fig_5_12, "draw_levels.fig_5_12"),
    "5.13": Figure("fig5.13_bound_vs_compliance_period", compute.fig_5_13, "fig_5_13"),
}


def write_figure(name: str, ctx: Context, out: Path) -> list[Path]:
    """Compute, draw and write figure ``name``: ``stem.png`` and ``stem.json``."""
    from scenarios.figures import draw

    entry = FIGURES[name]
    fd = entry.compute(ctx)
    png, js = out / f"{entry.stem}.png", out / f"{entry.stem}.json"
    draw.save_png(entry.drawing()(fd), png)
    js.write_text(json.dumps(jsonable(fd.data, finite=True), indent=1, allow_nan=False))
    failures = fd.data.get("failures")
    if failures:  # a failed search is a gap in a curve, not an error: say so, keep the rest
        print(f"Figure {name}: warning: {len(failures)} optimal-gain searches failed "
              f"(gaps in the curves): {failures}")
    return [png, js]


def make_figures(out_dir: str | Path, omega: float = DEFAULT_OMEGA, tau: float = TAU_MAPS,
                 gamma: float = GAMMA, grid: int = GRID, only: list[str] | None = None,
                 quiet: bool = True) -> list[Path]:
    """Write the figures (all, or the thesis numbers in ``only``) into ``out_dir``; return the
    paths written (PNG and JSON per figure)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    names = list(FIGURES) if not only else list(only)
    unknown = [n for n in names if n not in FIGURES]
    if unknown:
        raise BoundwalkError(f"figure: unknown {unknown}; valid choices: {', '.join(FIGURES)}")
    ctx = Context(omega=float(omega), tau=float(tau), gamma=float(gamma), grid=int(grid))
    paths: list[Path] = []
    for name in names:
        start = time.perf_counter()
        written = write_figure(name, ctx, out)
        paths.extend(written)
        if not quiet:
            print(f"Figure {name}: {written[0].name} ({time.perf_counter() - start:.1f} s)")
    return paths


def _cmd_figures(args: argparse.Namespace) -> int:
    omega = args.omega
    if args.robot:
        import robots  # lazily: only the robot description, to read its omega

        omega = robots.load(args.robot).omega
    check_period(args.tau)
    check_omega(omega)
    check_count(args.grid, "grid", 2, 2000)  # 2: a map needs both ends of each axis
    only = [s.strip() for s in args.only.split(",")] if args.only else None
    start = time.perf_counter()
    paths = make_figures(args.out, omega, args.tau, args.gamma, args.grid, only,
                         quiet=args.quiet)
    print(f"{len(paths)} files in {args.out} ({time.perf_counter() - start:.1f} s)")
    return 0


def add_commands(sub) -> None:
    """Register ``boundwalk figures`` on an argparse subparsers object."""
    p = sub.add_parser("figures", help="regenerate the thesis's figures (PNG + JSON data)",
                       epilog=exits.EPILOG)
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--omega", type=float, default=DEFAULT_OMEGA,
                   help=f"natural frequency [1/s] (default {DEFAULT_OMEGA}, TALOS)")
    p.add_argument("--robot", help="take omega from this robot's description (e.g. talos, g1)")
    p.add_argument("--tau", type=float, default=TAU_MAPS,
                   help=f"period of the gain-plane figures [s] (default {TAU_MAPS})")
    p.add_argument("--gamma", type=float, default=GAMMA,
                   help=f"CoP lag of Figs. 3.3, 5.2 [1/s] (default {GAMMA})")
    p.add_argument("--grid", type=int, default=GRID, help=f"map points per axis ({GRID})")
    p.add_argument("--only", help=f"comma-separated figure numbers ({', '.join(FIGURES)})")
    p.add_argument("--quiet", action="store_true", help="no per-figure line")
    p.set_defaults(func=_cmd_figures)
