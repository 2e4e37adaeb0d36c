"""Run a catalogue scenario headless: ``python -m scenarios NAME [--out DIR] [--quiet] ...``.

The same as ``boundwalk run NAME ...``; with no argument, the list of scenarios (``boundwalk
list``); ``--help``, the run command's help.
"""

from __future__ import annotations

import sys

from scenarios.cli import main

if __name__ == "__main__":
    argv = sys.argv[1:]
    sys.exit(main(["run", *argv] if argv else ["list"]))
