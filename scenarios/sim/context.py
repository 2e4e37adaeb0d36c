"""What a plant receives to run a scenario: the typed scenario and everything resolved from it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controller.certificate import Certificate
from controller.models import CoMModel
from controller.uncertainty import SourceBounds
from scenarios.spec import Scenario

__all__ = ["RunContext"]


@dataclass(frozen=True)
class RunContext:
    """A scenario resolved for a run.

    Attributes:
        scenario: the scenario as given (optional values still None).
        model: the CoM model of the feedback (omega and gamma resolved).
        sources: the declared source bounds, the WBC budget in ``extra_u_peak`` [m].
        cert: the certificate (gains, u_peak, bounds).
        injected: axis -> source -> per-tick values (``a``, ``n``, ``ndot``, ``n_sensed``: (N,);
            ``est``: (N, n)), each within its declared peak.
    """

    scenario: Scenario
    model: CoMModel
    sources: SourceBounds
    cert: Certificate
    injected: dict[str, dict[str, np.ndarray]]
    # the 1 ms realisation error's bound [m] (MuJoCo runs; the 1 ms check allows twice it)
    wbc_instantaneous: float | None = None
    # bound of the realised cCoP's departure integrated over a period [m s] (envelope runs)
    wbc_impulse: float | None = None
    # the envelope's verdict (scenarios.envelope.Verdict.summary), written to summary.json
    envelope: dict | None = None

    @property
    def n_ticks(self) -> int:
        """Feedback periods of the run."""
        return self.scenario.n_ticks

    @property
    def tau(self) -> float:
        """Feedback period [s]."""
        return self.scenario.tau
