"""``make demo``: run the default scenario headless, print its check table and recording path."""

from __future__ import annotations

import argparse
import sys

from scenarios.commands import run_scenario

DEFAULT = "walk"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m scenarios.demo", description=__doc__.splitlines()[0].strip("`"),
        epilog=f"runs `boundwalk run {DEFAULT}`; exit 0 when it passed, 1 when not")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    return run_scenario(DEFAULT, None, quiet=args.quiet, overrides={})


if __name__ == "__main__":
    sys.exit(main())
