"""Scenario files: a TOML schema with defaults, types and valid ranges, checked field by field.

A scenario declares every parameter and bound. Unknown keys, wrong types and out-of-range values are
refused with a one-line :class:`ScenarioError` naming the field, the value and the valid range.
This is the only code that reads the file format: :func:`resolve` turns a raw table into the typed
:class:`scenarios.spec.Scenario`, and :func:`dumps` writes one back (next to a run's logs as
``scenario.toml``). Optional fields (``Field.optional``) resolve to None when absent or when a file
gives the older sentinel for "none" (0 for omega, gamma and force_lag; a negative value for
walk.stop_at and the certificate's budgets), so older scenario files keep working.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller.models import MODELS
from robots.config import GROUNDS, available
from scenarios import spec
from scenarios.spec import PROFILES, ScenarioError


@dataclass(frozen=True)
class Field:
    """One scalar field: its type, default, and either a numeric range or a set of choices."""

    kind: type
    default: Any
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    doc: str = ""
    # None when absent, and for the older files' sentinel: "zero" (a value <= 0) or "negative"
    none_when: str = ""
    length: int | None = None  # a list of exactly this many items (else any length)

    def check(self, path: str, value: Any) -> Any:
        if self.kind is list:
            if not isinstance(value, list) or (self.length and len(value) != self.length):
                count = f"{self.length} " if self.length else ""
                raise ScenarioError(f"{path}: expected a list of {count}numbers, got {value!r}")
            item = Field(float, 0.0, self.lo, self.hi)
            return tuple(item.check(f"{path}[{i}]", v) for i, v in enumerate(value))
        if self.none_when and isinstance(value, int | float) and not isinstance(value, bool) \
                and (value == 0.0 if self.none_when == "zero" else -1.0 <= value < 0.0):
            return None
        if self.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, self.kind) or (self.kind is int and isinstance(value, bool)):
            raise ScenarioError(f"{path}: expected {self.kind.__name__}, got {value!r}")
        if self.choices is not None and value not in self.choices:
            raise ScenarioError(f"{path}: {value!r} is not one of {', '.join(self.choices)}")
        if self.lo is not None and not self.lo <= value <= self.hi:
            raise ScenarioError(f"{path}: {value!r} outside the valid range [{self.lo}, {self.hi}]")
        return value


def _peak(doc: str, hi: float = 0.2) -> Field:
    return Field(float, 0.0, 0.0, hi, doc=doc)


def _profile() -> Field:
    return Field(str, "uniform", choices=PROFILES, doc="disturbance profile")


def _optional(doc: str, hi: float, lo: float = 0.0) -> Field:
    return Field(float, None, lo, hi, doc=doc, none_when="zero")


def _schema() -> dict[str, Any]:
    return {
        "name": Field(str, "unnamed", doc="scenario name"),
        "description": Field(str, "", doc="one line shown by `boundwalk list`"),
        "plant": Field(str, "mujoco", choices=("linear", "mujoco"), doc="exact LIP or MuJoCo"),
        "robot": Field(str, "talos", choices=tuple(available()), doc="robot (sets omega)"),
        "ground": Field(str, "stiff", choices=tuple(GROUNDS), doc="contact model"),
        "model": Field(str, "pcc", choices=MODELS, doc="CoM model of the feedback"),
        "omega": _optional("1/s; absent or 0: the robot's sqrt(g / c_z)", 20.0),
        "gamma": _optional("1/s CoP lag (pdxp); absent or 0: the ground's", 1000.0),
        "force_lag": _optional("1/s: the robot's force loop realises the cCoP through a "
                               "first-order lag (eq. 3.4) of this rate; needs model pdxp; "
                               "absent or 0: none", 1000.0),
        "tau": Field(float, 0.01, 0.001, 0.3, doc="feedback period [s], a multiple of 1 ms"),
        "sweep_tau": Field(list, [], 0.001, 0.3, doc="run once per period [s] (long-period)"),
        "duration": Field(float, 10.0, 0.01, 600.0, doc="simulated time [s]"),
        "seed": Field(int, 0, 0, 2**31 - 1, doc="random seed"),
        "gains": {
            "mode": Field(str, "optimal", choices=("optimal", "fixed"), doc="gain choice"),
            "k": Field(float, 2.0, 0.0, 1e4, doc="fixed k"),
            "lam": Field(float, 0.3, -1e3, 1e3, doc="fixed lam"),
        },
        "actuation": {
            "peak": _peak("actuation error a^ on the cCoP command [m]"),
            "profile": _profile(),
            "period": Field(float, 1.0, 0.002, 100.0, doc="square-wave period [s]"),
        },
        "model_error": {
            "peak": _peak("model error n^ [m]; force on the trunk = m omega^2 n^"),
            "rate_peak": Field(float, 0.0, 0.0, 10.0, doc="peak of n^'s rate [m/s] (pdxp)"),
            "profile": _profile(),
            "period": Field(float, 1.0, 0.002, 100.0, doc="square-wave period [s]"),
        },
        "estimation": {
            "c": _peak("CoM position estimation error [m]"),
            "cdot": _peak("CoM velocity estimation error [m/s]", 2.0),
            "xi": _peak("DCM estimation error [m]"),
            "pc": _peak("cCoP estimation error [m] (pdxp)"),
            "profile": _profile(),
            "period": Field(float, 1.0, 0.002, 100.0, doc="square-wave period [s]"),
        },
        "delay": {"seconds": Field(float, 0.0, 0.0, 0.3, doc="sensing-to-actuation delay [s]")},
        "worst_case": {
            "target": Field(str, "pc", choices=("pc", "c", "cdot", "xi"), doc="row L of the WCS"),
            "axis": Field(str, "x", choices=("x", "y", "both"), doc="axes driven by the WCS"),
        },
        "certificate": {
            "wbc_budget": Field(float, None, -1.0, 1.0, none_when="negative",
                                doc="WBC realisation budget added to u_peak [m]; absent or < 0: "
                                    "the robot's measured one (tools.calibrate)"),
            "w_perp": Field(float, None, -1.0, 1.0, none_when="negative",
                            doc="residual orthogonal to B [m]; absent or < 0: derived"),
            "wbc_instantaneous": Field(
                float, None, -1.0, 1.0, none_when="negative",
                doc="bound of the 1 ms realisation error [m] (half the within-period deviation "
                    "the 1 ms check allows); absent or < 0: the robot's measured one"),
            "wbc_impulse": Field(
                float, None, -1.0, 1.0, none_when="negative",
                doc="bound of the integral over a period of the realised cCoP's departure from "
                    "the period's input [m s] (the 1 ms check; an envelope's calibration); "
                    "absent or < 0: the sup bound of wbc_instantaneous serves"),
            "cop_margin": Field(
                float, 0.0, 0.0, 0.1,
                doc="distance the true CoP (MuJoCo's contact forces) must keep inside the "
                    "support polygon of the loaded soles, every 1 ms step [m]"),
        },
        "walk": {
            "enabled": Field(bool, False, doc="walk (MPC) or stand"),
            "speed": Field(float, 0.2, -0.5, 0.5, doc="commanded forward speed [m/s]"),
            "steps": Field(int, 10, 1, 200, doc="footsteps to take (standing: enabled = false)"),
            "stop_at": Field(float, None, -1.0, 600.0, none_when="negative",
                             doc="emergency stop time [s]; absent or < 0: none"),
            "t_mpc": Field(float, 0.1, 0.001, 1.0, doc="MPC period [s]; tau divides it"),
            "t_single": Field(float, 0.8, 0.01, 10.0, doc="single support [s], k t_mpc"),
            "t_double": Field(float, 0.1, 0.01, 10.0, doc="double support [s], k t_mpc"),
            "t_start": Field(float, 0.5, 0.0, 60.0, doc="standing time before the first step [s]"),
            "step_width": Field(list, [0.8, 1.6], 0.1, 5.0, length=2,
                                doc="lateral foot distance range, multiples of the initial width"),
        },
        "record": {
            "rerun": Field(bool, True, doc="write recording.rrd"),
            "meshes": Field(bool, True, doc="show the robot's meshes in Rerun"),
            "pose_every": Field(int, 40, 1, 10000, doc="body poses every N ms (25 Hz default)"),
        },
    }


SCHEMA: dict[str, Any] = _schema()


def _fields(schema: dict[str, Any], prefix: str = "") -> dict[str, Field]:
    out: dict[str, Field] = {}
    for key, value in schema.items():
        if isinstance(value, dict):
            out.update(_fields(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


# every field by its dotted name (``walk.speed``) and its default (a list field as a tuple)
SCHEMA_FIELDS: dict[str, Field] = _fields(SCHEMA)
SCHEMA_KEYS: tuple[str, ...] = tuple(SCHEMA_FIELDS)
DEFAULTS: dict[str, Any] = {k: tuple(f.default) if f.kind is list else f.default
                            for k, f in SCHEMA_FIELDS.items()}


def _resolve(schema: dict[str, Any], raw: dict[str, Any], prefix: str) -> dict[str, Any]:
    unknown = set(raw) - set(schema)
    if unknown:
        key = sorted(unknown)[0]
        raise ScenarioError(
            f"{prefix}{key}: unknown key; valid keys: {', '.join(sorted(schema))}"
        )
    out: dict[str, Any] = {}
    for key, field in schema.items():
        path = f"{prefix}{key}"
        if isinstance(field, dict):
            sub = raw.get(key, {})
            if not isinstance(sub, dict):
                raise ScenarioError(f"{path}: expected a table, got {sub!r}")
            out[key] = _resolve(field, sub, path + ".")
        elif key in raw:
            out[key] = field.check(path, raw[key])
        else:
            out[key] = tuple(field.default) if field.kind is list else field.default
    return out


def _multiple(name: str, value: float, period: float, unit: str) -> None:
    ratio = value / period
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ScenarioError(f"{name}: {value!r} must be a multiple of {unit}")


def _check_periods(sc: spec.Scenario) -> None:
    """tau (and every swept tau) a multiple of 1 ms dividing the MPC period; the delay in ms;
    the support durations multiples of the MPC period (its contact schedule needs them)."""
    taus = [("tau", sc.tau)] + [(f"sweep_tau[{i}]", t) for i, t in enumerate(sc.sweep_tau)]
    for name, tau in taus:
        _multiple(name, tau, 0.001, "0.001 s")
        if sc.walk.enabled:
            _multiple("walk.t_mpc", sc.walk.t_mpc, tau, f"{name} = {tau!r} s (tau divides the "
                      "MPC period)")
    if sc.delay.seconds > 0.0:
        _multiple("delay.seconds", sc.delay.seconds, 0.001, "1 ms")
    for name in ("t_single", "t_double"):
        _multiple(f"walk.{name}", getattr(sc.walk, name), sc.walk.t_mpc,
                  f"walk.t_mpc = {sc.walk.t_mpc!r} s")
    if sc.walk.t_start > 0.0:  # the MPC re-plans at multiples of t_mpc from t = 0
        _multiple("walk.t_start", sc.walk.t_start, sc.walk.t_mpc,
                  f"walk.t_mpc = {sc.walk.t_mpc!r} s (or 0)")
    low, high = sc.walk.step_width
    if not low <= 1.0 <= high:
        raise ScenarioError(f"walk.step_width: {[low, high]!r} must contain 1 (the initial width)")


def _check_consistency(sc: spec.Scenario) -> None:
    _check_periods(sc)
    if sc.force_lag is not None and (sc.model != "pdxp" or sc.ground != "stiff"):
        raise ScenarioError(
            f"force_lag: {sc.force_lag!r} needs model = \"pdxp\" and ground = \"stiff\" "
            f"(got {sc.model!r}, {sc.ground!r})")
    if sc.plant == "mujoco" and sc.model == "pdxp" and sc.model_error.peak > 0.0:
        # a per-tick force step makes the realised p_c (a state) jump: an unbounded n^' (3.19)
        raise ScenarioError(
            f"model_error.peak: {sc.model_error.peak!r} with model pdxp on MuJoCo is not "
            "supported (the injected force steps each tick, so n^' is unbounded); valid: 0")
    if sc.plant == "linear" and sc.walk.enabled:  # the exact LIP has no feet to step with
        raise ScenarioError('walk.enabled: true needs plant = "mujoco"; the linear plant '
                            "only stands (valid: false)")
    if sc.walk.enabled and sc.model == "px":  # the MPC's constraints are on the CoM or p_c
        raise ScenarioError('walk.enabled: the walking MPC plans with model "pcc" or "pdxp"; '
                            'got model = "px" (valid for standing only)')
    if sc.gains.mode == "fixed" and sc.gains.k <= 0.0:
        raise ScenarioError(f"gains.k: {sc.gains.k!r} must be > 0 with fixed gains")


_SECTIONS = {"gains": spec.GainSpec, "actuation": spec.SourceSpec,
             "model_error": spec.ModelErrorSpec, "estimation": spec.EstimationSpec,
             "delay": spec.DelaySpec, "worst_case": spec.WorstCaseSpec,
             "certificate": spec.CertificateSpec, "walk": spec.WalkSpec,
             "record": spec.RecordSpec}


def resolve(raw: dict[str, Any]) -> spec.Scenario:
    """Check a raw scenario table against the schema; the typed scenario, defaults filled in."""
    table = _resolve(SCHEMA, raw, "")
    sections = {key: cls(**table.pop(key)) for key, cls in _SECTIONS.items()}
    scenario = spec.Scenario(**table, **sections)
    _check_consistency(scenario)
    return scenario


def override(scenario: spec.Scenario, changes: dict[str, Any]) -> spec.Scenario:
    """A copy of ``scenario`` with fields changed, checked like a file's fields.

    ``changes`` maps a field, dotted for a section (``"duration"``, ``"walk.speed"``), to its
    new value; a bad one raises ``ScenarioError`` naming it and its valid range.
    """
    table = scenario.to_dict()
    for key, value in changes.items():
        *sections, leaf = key.split(".")
        node = table
        for i, section in enumerate(sections):
            node = node.setdefault(section, {})
            if not isinstance(node, dict):
                tables = ", ".join(k for k, v in SCHEMA.items() if isinstance(v, dict))
                raise ScenarioError(f"{'.'.join(sections[:i + 1])}: not a section; valid "
                                    f"sections: {tables}")
        node[leaf] = list(value) if isinstance(value, tuple) else value
    return resolve(table)


def load(path: str | Path) -> spec.Scenario:
    """Read and resolve a scenario TOML file."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"scenario: no such file {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario: {path} is not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario: {path} is not a text (TOML) file") from None
    if "name" not in raw:  # else an empty or unrelated TOML file runs a default stand
        raise ScenarioError(f"name: required in a scenario file; {path} has none (every other "
                            "field has a default, see scenarios/catalog/)")
    return resolve(raw)


def _toml_value(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(value)


def dumps(scenario: spec.Scenario) -> str:
    """Serialise a scenario as TOML (scalars first, then one table per section; None left out)."""
    table = scenario.to_dict()
    lines = [f"{k} = {_toml_value(v)}" for k, v in table.items() if not isinstance(v, dict)]
    for key, sub in table.items():
        if isinstance(sub, dict):
            lines += ["", f"[{key}]"] + [f"{k} = {_toml_value(v)}" for k, v in sub.items()]
    return "\n".join(lines) + "\n"
