"""Scenario files: a TOML schema with defaults, types and valid ranges, checked field by field.

A scenario declares every parameter and bound. Unknown keys, wrong types and out-of-range values are
refused with a one-line :class:`ScenarioError` naming the field, the value and the valid range.
The resolved scenario (defaults filled in) is written next to a run's logs as ``scenario.toml``.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controller.errors import BoundwalkError
from scenarios.sim.injection import PROFILES


class ScenarioError(BoundwalkError):
    """A scenario field with a wrong key, type or value."""


@dataclass(frozen=True)
class Field:
    """One scalar field: its type, default, and either a numeric range or a set of choices."""

    kind: type
    default: Any
    lo: float | None = None
    hi: float | None = None
    choices: tuple[str, ...] | None = None
    doc: str = ""

    def check(self, path: str, value: Any) -> Any:
        if self.kind is list:
            if not isinstance(value, list):
                raise ScenarioError(f"{path}: expected a list of periods [s], got {value!r}")
            item = Field(float, 0.0, self.lo, self.hi)
            return [item.check(f"{path}[{i}]", v) for i, v in enumerate(value)]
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


SCHEMA: dict[str, Any] = {
    "name": Field(str, "unnamed", doc="scenario name"),
    "description": Field(str, "", doc="one line shown by `boundwalk list`"),
    "plant": Field(str, "mujoco", choices=("linear", "mujoco"), doc="exact LIP or MuJoCo robot"),
    "robot": Field(str, "talos", choices=("talos", "g1"), doc="robot (sets omega)"),
    "ground": Field(str, "stiff", choices=("stiff", "compliant"), doc="contact model"),
    "model": Field(str, "pcc", choices=("pcc", "px", "pdxp"), doc="CoM model of the feedback"),
    "omega": Field(float, 0.0, 0.0, 20.0, doc="1/s; 0 takes the robot's sqrt(g / c_z)"),
    "gamma": Field(float, 0.0, 0.0, 1000.0, doc="1/s CoP lag (pdxp); 0 takes the ground's"),
    "force_lag": Field(float, 0.0, 0.0, 1000.0,
                       doc="1/s: the robot's force loop realises the cCoP through a first-order "
                           "lag (eq. 3.4) of this rate; needs model pdxp; 0: none"),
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
        "wbc_budget": Field(float, -1.0, -1.0, 1.0,
                            doc="WBC realisation budget added to u_peak [m]; -1: the robot's "
                                "measured one (tools.calibrate)"),
        "w_perp": Field(float, -1.0, -1.0, 1.0,
                        doc="bound of the residual orthogonal to B [m]; -1: derived"),
    },
    "walk": {
        "enabled": Field(bool, False, doc="walk (MPC) or stand"),
        "speed": Field(float, 0.2, -0.5, 0.5, doc="commanded forward speed [m/s]"),
        "steps": Field(int, 10, 0, 200, doc="footsteps to take"),
        "stop_at": Field(float, -1.0, -1.0, 600.0, doc="emergency stop time [s]; < 0: none"),
    },
    "record": {
        "rerun": Field(bool, True, doc="write recording.rrd"),
        "meshes": Field(bool, True, doc="show the robot's meshes in Rerun"),
        "pose_every": Field(int, 40, 1, 10000, doc="body poses every N ms (25 Hz default)"),
    },
}


def _resolve(schema: dict[str, Any], raw: dict[str, Any], prefix: str) -> dict[str, Any]:
    unknown = set(raw) - set(schema)
    if unknown:
        key = sorted(unknown)[0]
        raise ScenarioError(
            f"{prefix}{key}: unknown key; valid keys: {', '.join(sorted(schema))}"
        )
    out: dict[str, Any] = {}
    for key, spec in schema.items():
        path = f"{prefix}{key}"
        if isinstance(spec, dict):
            sub = raw.get(key, {})
            if not isinstance(sub, dict):
                raise ScenarioError(f"{path}: expected a table, got {sub!r}")
            out[key] = _resolve(spec, sub, path + ".")
        else:
            out[key] = spec.check(path, raw[key]) if key in raw else spec.default
    return out


def _check_consistency(cfg: dict[str, Any]) -> None:
    for i, tau in enumerate([cfg["tau"], *cfg["sweep_tau"]]):
        ticks = tau / 0.001
        if abs(ticks - round(ticks)) > 1e-9:
            name = "tau" if i == 0 else f"sweep_tau[{i - 1}]"
            raise ScenarioError(f"{name}: {tau!r} must be a multiple of 0.001 s")
    delay_ms = cfg["delay"]["seconds"] / 0.001
    if abs(delay_ms - round(delay_ms)) > 1e-9:
        raise ScenarioError(
            f"delay.seconds: {cfg['delay']['seconds']!r} must be a multiple of 1 ms")
    if cfg["plant"] == "linear" and cfg["omega"] == 0.0 and cfg["robot"] not in ("talos", "g1"):
        raise ScenarioError("omega: the linear plant needs omega > 0 or a known robot")
    if cfg["force_lag"] > 0.0 and (cfg["model"] != "pdxp" or cfg["ground"] != "stiff"):
        raise ScenarioError(
            f"force_lag: {cfg['force_lag']!r} needs model = \"pdxp\" and ground = \"stiff\" "
            f"(got {cfg['model']!r}, {cfg['ground']!r})")
    if cfg["plant"] == "mujoco" and cfg["model"] == "pdxp" and cfg["model_error"]["peak"] > 0.0:
        # a per-tick force step makes the realised p_c (a state) jump: an unbounded n^' (3.19)
        raise ScenarioError(
            f"model_error.peak: {cfg['model_error']['peak']!r} with model pdxp on MuJoCo is not "
            "supported (the injected force steps each tick, so n^' is unbounded); valid: 0")
    if cfg["gains"]["mode"] == "fixed" and cfg["gains"]["k"] <= 0.0:
        raise ScenarioError(f"gains.k: {cfg['gains']['k']!r} must be > 0 with fixed gains")


def resolve(raw: dict[str, Any]) -> dict[str, Any]:
    """Check a raw scenario table against the schema; return it with every default filled in."""
    cfg = _resolve(SCHEMA, raw, "")
    _check_consistency(cfg)
    return cfg


def load(path: str | Path) -> dict[str, Any]:
    """Read and resolve a scenario TOML file."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"scenario: no such file {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario: {path} is not valid TOML ({exc})") from None
    return resolve(raw)


def _toml_value(value: Any) -> str:
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return repr(value)


def dumps(cfg: dict[str, Any]) -> str:
    """Serialise a resolved scenario as TOML (scalars first, then one table per section)."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in cfg.items() if not isinstance(v, dict)]
    for key, sub in cfg.items():
        if isinstance(sub, dict):
            lines += ["", f"[{key}]"] + [f"{k} = {_toml_value(v)}" for k, v in sub.items()]
    return "\n".join(lines) + "\n"
