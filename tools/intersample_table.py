"""The bound between feedback instants against the sampled bound, per variable and period.

For each period tau and gain choice (the optimal gains of ch. 5 for an actuation error, and
fixed gains k [1, lam]), the certified supremum over the period of each tracking error
(``controller.intersample``) divided by its bound at the feedback instants (4.9-4.14), and the
instant s*/tau where it is reached (1: at the next instant; the input error is held, always 1).

    python -m tools.intersample_table [--model pcc] [--omega 3.346] [--gamma G]
                                      [--taus 0.01,0.05,0.1,0.2] [--fixed 2,0.3 3,0.3]
"""

from __future__ import annotations

import argparse

from controller.certificate import make_certificate
from controller.intersample import intersample_bounds
from controller.models import MODELS, CoMModel, Gains, closed_loop, jury_violations
from controller.optimal import optimal_gains
from controller.uncertainty import SourceBounds


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--model", choices=MODELS, default="pcc")
    p.add_argument("--omega", type=float, default=3.346, help="[1/s] (TALOS: 3.346)")
    p.add_argument("--gamma", type=float, help="CoP lag [1/s] (pdxp)")
    p.add_argument("--taus", default="0.01,0.05,0.1,0.2", help="periods [s]")
    p.add_argument("--fixed", nargs="*", default=["2,0.3", "3,0.3"], metavar="K,LAM",
                   help="fixed gains to compare with the optimal ones")
    args = p.parse_args()
    model = CoMModel(args.model, args.omega, args.gamma)
    sources = SourceBounds(a_peak=1e-3)
    choices = [("optimal", None)] + [(f"k={g}", Gains(*map(float, g.split(","))))
                                      for g in args.fixed]
    for tau in (float(t) for t in args.taus.split(",")):
        for label, gains in choices:
            gains = gains or optimal_gains(model, tau, sources).gains
            a, b = model.discretise(tau)
            if jury_violations(closed_loop(a, b, gains.row(model.model))):
                print(f"tau {1000 * tau:5.0f} ms  {label:<10} unstable")
                continue
            cert = make_certificate(model, tau, gains, sources, 0.0)
            cells = "  ".join(f"{k} {v.ratio:.4f} (s*/tau {v.at / tau:.2f})"
                              for k, v in intersample_bounds(cert).items())
            print(f"tau {1000 * tau:5.0f} ms  {label:<10} {cells}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
