"""Run a catalogue scenario headless: ``python -m scenarios NAME [--out DIR] [--quiet] ...``.

The same as ``boundwalk run NAME``; with no name, the list of scenarios.
"""

from __future__ import annotations

import sys

from scenarios.cli import main

if __name__ == "__main__":
    argv = sys.argv[1:]
    sys.exit(main(["run", *argv] if argv and not argv[0].startswith("-") else ["list"]))
