"""``boundwalk sweep SPEC``: run a campaign, print its worst runs with the command reproducing
each. Exit code 0 when every run passed, 1 when any broke an assumption or a bound, fell, or did
not finish (error, crash, timeout), 2 on a bad campaign (nothing runs then), 130 when
interrupted (the complete runs are kept)."""

from __future__ import annotations

import argparse
import math
import sys

from scenarios.exits import EPILOG

__all__ = ["add_commands", "cmd_sweep"]


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not an integer >= 1")
    return value


def add_commands(sub) -> None:
    """Register ``sweep`` on an argparse subparsers object."""
    p = sub.add_parser("sweep", help="run a campaign of scenarios (a campaign TOML, or a "
                                     "scenario with --set axes)",
                       epilog=f"{EPILOG}; for a campaign 1 means any run failed or fell, 2 "
                              "also a bad campaign file. Example: boundwalk sweep stand --set "
                              "seed=1,2,3 --set duration=1.0 --workers 2")
    p.add_argument("spec", help="campaign file (TOML with `base`), or a scenario name or file")
    p.add_argument("--set", action="append", default=[], metavar="KEY=V1,V2",
                   help="an axis: KEY=V1,V2,... or KEY=START:STOP:STEP (dotted keys; repeatable;"
                        " replaces the file's axis of that key)")
    p.add_argument("--out", help="campaign directory (default logs/<campaign>)")
    p.add_argument("--engine", choices=("local", "ray"), default="local",
                   help="local process pool (default) or Ray")
    p.add_argument("--workers", type=_positive_int,
                   help="processes (local) or CPUs of the local Ray (default: all cores)")
    p.add_argument("--address", help="Ray cluster to join (with --engine ray), e.g. ray://h:10001"
                                     " or auto; default: a local Ray for this campaign")
    p.add_argument("--timeout", type=float, help="seconds per run; an overrun is killed and "
                                                 "recorded as timeout")
    p.add_argument("--worst", type=int, default=5, help="worst runs to print (default 5)")
    p.add_argument("--no-figures", action="store_true", help="skip figures/*.png")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_sweep)


def _fmt(value) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value:.3f}"
    return str(value)


def cmd_sweep(args: argparse.Namespace) -> int:
    from scenarios.campaign.driver import run_campaign
    from scenarios.campaign.spec import CampaignError, load_campaign

    if args.address and args.engine != "ray":
        raise CampaignError("address: needs --engine ray")
    campaign = load_campaign(args.spec, args.set)
    try:
        result = run_campaign(campaign, args.out, args.engine, args.workers, args.address,
                              args.timeout, args.quiet, max(args.worst, 0), not args.no_figures)
    except KeyboardInterrupt:
        print("boundwalk: sweep interrupted; the complete runs are kept: the same command "
              "resumes", file=sys.stderr)
        return 130
    s = result.summary
    status = ", ".join(f"{k} {v}" for k, v in s["status"].items() if v)
    print(f"campaign {s['name']}: {s['runs']} runs ({s['ran']} run now, {s['skipped']} already "
          f"complete; {status}); passed {s['passed']}, failed {s['failed']} "
          f"(violations in {s['runs_with_violations']}, fell {s['fell']})")
    if s["between_checked"]:
        print(f"between the instants, every 1 ms state of {s['between_checked']} runs: "
              f"{s['between_violations']} violations, {s['between_assumption_violations']} "
              "assumption violations")
    if s["runs_per_minute"]:
        where = s["engine"] if s["workers"] is None else f"{s['engine']} x {s['workers']}"
        print(f"{s['ran']} runs in {s['runs_wall_s']:.1f} s on {where}: "
              f"{s['runs_per_minute']:.1f} runs/min (engine start {s['engine_start_s']:.1f} s)")
    print(f"{'worst run':<14}{'status':<9}{'passed':<8}{'viol':>6}{'util':>8}  variable  "
          "parameters")
    for w in s["worst"]:
        params = " ".join(f"{k}={v}" for k, v in w["params"].items())
        print(f"{w['run_id']:<14}{w['status']:<9}{_fmt(w['passed']):<8}"
              f"{(w['bound_violations'] or 0) + (w['assumption_violations'] or 0):>6}"
              f"{_fmt(w['utilisation_max']):>8}  {w['worst_variable'] or '-':<9} {params}")
        if w["error"]:
            print(f"    {w['error']}")
        print(f"    {w['command']}")
    print(f"results: {s['out']}/results.parquet (.csv), {s['out']}/campaign.json")
    return 0 if s["all_passed"] else 1
