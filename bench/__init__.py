"""Timings only: `make bench` (bench.run) reports the bounds, robots, WBC and MPC timings and the
closed-loop real-time factor, each beside the machine load."""
