"""Calibration and experiments: runnable (``python -m tools.<name> --help``), not installed, and
never imported by the library (tests/layout checks it).

- ``calibrate``: re-measure the robot's WBC budget in the certificate's terms (wbc/budgets/).
- ``wbc_experiments``: the WBC's instantaneous realisation budget per contact mode.
- ``identify_gamma``: a ground's cCoP lag gamma (eq. 3.4) from a commanded step.
- ``gamma_fit``: the realisation error of logged Pd->XP runs per gamma, and the best gamma.
- ``source_table``: each disturbance source alone and together, worst case.
- ``pad_frontier``: compliant pads' stiffness vs identified gamma vs the certified walking bound.
"""
