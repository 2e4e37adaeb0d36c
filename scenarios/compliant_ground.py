"""Scenario compliant-ground (parameters in compliant_ground.toml, beside this script).

TALOS standing on compliant (sprung-pad) ground, Pd->XP with its identified gamma (116 1/s).
"""

from scenarios.script import main

if __name__ == "__main__":
    raise SystemExit(main(__file__))
