"""The resolved scenario as a tree of frozen dataclasses: what every run receives.

The raw TOML table stops at the schema (``scenarios.schema``): it checks every field and builds a
:class:`Scenario`. Optional values are ``None`` (``omega`` and ``gamma`` left to the robot,
``certificate.wbc_budget`` and ``w_perp`` left to the measured budget, ``walk.stop_at`` for no
emergency stop); the file format keeps accepting the older sentinels (0, -1) for them.
Units are SI: seconds, metres, 1/s.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from controller.errors import BoundwalkError

__all__ = [
    "AXES",
    "PROFILES",
    "CertificateSpec",
    "DelaySpec",
    "EstimationSpec",
    "GainSpec",
    "ModelErrorSpec",
    "RecordSpec",
    "Scenario",
    "ScenarioError",
    "SourceSpec",
    "WalkSpec",
    "WorstCaseSpec",
]

AXES = ("x", "y")  # the two horizontal axes, independent and identical (DESIGN.md)
# the injection profiles of a source (scenarios.sim.injection.profile_values says what each is)
PROFILES = ("none", "uniform", "extreme", "square", "random-extreme", "wcs")


class ScenarioError(BoundwalkError):
    """A scenario field with a wrong key, type or value."""


@dataclass(frozen=True)
class GainSpec:
    """Feedback gains of eq. 3.34: ``optimal`` (ch. 5, minimising the cCoP bound) or ``fixed``."""

    mode: str
    k: float
    lam: float


@dataclass(frozen=True)
class SourceSpec:
    """The actuation error a^ on the cCoP command: peak [m], profile, square-wave period [s]."""

    peak: float
    profile: str
    period: float


@dataclass(frozen=True)
class ModelErrorSpec:
    """The model error n^ (a force m omega^2 n^ on the trunk, 3.17): peak [m], rate peak [m/s]."""

    peak: float
    rate_peak: float
    profile: str
    period: float


@dataclass(frozen=True)
class EstimationSpec:
    """Estimation error peaks per state component: c [m], cdot [m/s], xi [m], pc [m]."""

    c: float
    cdot: float
    xi: float
    pc: float
    profile: str
    period: float

    def peak(self, component: str) -> float:
        """The peak of one state component's estimation error (its unit)."""
        return float(getattr(self, component))


@dataclass(frozen=True)
class DelaySpec:
    """Sensing-to-actuation delay [s], a multiple of 1 ms (Smith predictor, 3.43-3.45)."""

    seconds: float


@dataclass(frozen=True)
class WorstCaseSpec:
    """The tracking error the ``wcs`` profile drives to its bound (row L of 4.19), and the axes."""

    target: str
    axis: str


@dataclass(frozen=True)
class CertificateSpec:
    """Declared budgets [m]; None: the robot's measured WBC budget and the derived w_perp.
    cop_margin [m]: the distance the true CoP keeps inside the loaded soles' polygon."""

    wbc_budget: float | None
    w_perp: float | None
    wbc_instantaneous: float | None = None
    wbc_impulse: float | None = None
    cop_margin: float = 0.0


@dataclass(frozen=True)
class WalkSpec:
    """Walking with the robust MPC (ch. 6) and its contact schedule.

    Attributes:
        enabled: walk (True) or stand.
        speed: commanded forward speed [m/s].
        steps: footsteps to take.
        stop_at: emergency stop time [s]; None: none.
        t_mpc: MPC period [s]; the feedback period tau divides it.
        t_single, t_double: single- and double-support durations [s], multiples of t_mpc.
        t_start: standing time before the first step [s].
        step_width: range of the lateral distance between the feet, as multiples of the nominal
            (initial) width, (low, high).
    """

    enabled: bool
    speed: float
    steps: int
    stop_at: float | None
    t_mpc: float
    t_single: float
    t_double: float
    t_start: float
    step_width: tuple[float, float]


@dataclass(frozen=True)
class RecordSpec:
    """What a run records besides data.mcap: the Rerun recording, meshes, pose rate [ms]."""

    rerun: bool
    meshes: bool
    pose_every: int


@dataclass(frozen=True)
class Scenario:
    """One resolved scenario: every parameter and bound of a run (see scenarios/catalog/)."""

    name: str
    description: str
    plant: str
    robot: str
    ground: str
    model: str
    omega: float | None
    gamma: float | None
    force_lag: float | None
    tau: float
    sweep_tau: tuple[float, ...]
    duration: float
    seed: int
    gains: GainSpec
    actuation: SourceSpec
    model_error: ModelErrorSpec
    estimation: EstimationSpec
    delay: DelaySpec
    worst_case: WorstCaseSpec
    certificate: CertificateSpec
    walk: WalkSpec
    record: RecordSpec

    @property
    def n_ticks(self) -> int:
        """Feedback periods in the run (at least one)."""
        return max(1, round(self.duration / self.tau))

    def to_dict(self) -> dict[str, Any]:
        """The scenario as a TOML-shaped table (None fields left out, tuples as lists)."""
        return _to_table(self)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with top-level fields replaced as they are (no check; ``schema.override``
        checks)."""
        return dataclasses.replace(self, **changes)


def _to_table(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return {f.name: _to_table(getattr(value, f.name)) for f in dataclasses.fields(value)
                if getattr(value, f.name) is not None}
    if isinstance(value, tuple):
        return [_to_table(v) for v in value]
    return value
