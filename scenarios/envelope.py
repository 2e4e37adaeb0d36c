"""Certified envelopes: the declared conditions in which a robot's certificate is claimed.

An envelope file (``scenarios/envelopes/<name>.toml``) names a family of scenarios
(``[applies]``: robot, plant, ground, walking or not) and, for each field a user may vary, its
certified values (``[certified]``): a range ``{low = .., high = ..}``, a list of choices, or
``"any"``. Every other field of a scenario of the family must keep its default: the WBC budget
was calibrated with it. ``[calibration]`` and ``[validation]`` say how ``python -m
tools.calibrate`` samples the envelope (the cells of the budget table: tau x speed class) and
how ``tools.validate`` samples it afresh (other seeds, never the calibration's values).

A scenario of a family is judged before it runs (:func:`judge`): inside, it runs certified with
the envelope's calibrated budget; outside, it is refused naming the field and the certified
range, unless run with ``uncertified`` (then its summary says so). A scenario of no family (the
linear plant, the compliant ground, force-lag robots, G1) keeps its example calibration, and its
summary says that no envelope covers it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from scenarios.spec import Scenario, ScenarioError

__all__ = ["ENVELOPE_DIR", "Envelope", "Limit", "Verdict", "envelope_of", "envelopes",
           "judge", "load_envelope"]

ENVELOPE_DIR = Path(__file__).parent / "envelopes"
# fields that say who or how, not the conditions the budget depends on; the true CoP's
# required margin only makes the verdict stricter, the run is the same
FREE_FIELDS = ("name", "description", "seed", "record.", "certificate.cop_margin")
TOP_KEYS = ("name", "description", "applies", "certified", "excluded", "calibration",
            "validation")


@dataclass(frozen=True)
class Limit:
    """A field's certified values: ``low``..``high`` (numbers), ``choices``, or any value."""

    low: float | None = None
    high: float | None = None
    choices: tuple[Any, ...] | None = None

    def admits(self, value: Any) -> bool:
        if self.choices is not None:
            return any(_same(value, c) for c in self.choices)
        if self.low is None:
            return True
        if value is None:  # an optional field left out (no stop, no delay)
            return False
        return self.low - 1e-12 <= float(value) <= self.high + 1e-12

    def describe(self) -> str:
        if self.choices is not None:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.low is None:
            return "any value"
        return f"[{self.low:g}, {self.high:g}]"


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


@dataclass(frozen=True)
class Envelope:
    """A declared envelope: its family, certified limits and sampling plans."""

    name: str
    path: Path
    applies: dict[str, Any]
    certified: dict[str, Limit]
    calibration: dict[str, Any] = field(default_factory=dict)
    validation: dict[str, Any] = field(default_factory=dict)
    description: str = ""
    # budget cells (``Envelope.cell`` keys) left out of the box, each with its reason
    excluded: dict[str, str] = field(default_factory=dict)

    def covers_family(self, flat: dict[str, Any]) -> bool:
        return all(_same(flat.get(k), v) for k, v in self.applies.items())

    @property
    def taus(self) -> tuple[float, ...]:
        """The certified feedback periods [s]: the budget table has one cell per value."""
        limit = self.certified["tau"]
        if limit.choices is None:
            raise ScenarioError(f"{self.path}: certified.tau must list its values (one budget "
                                "cell per tau)")
        return tuple(float(t) for t in limit.choices)

    @property
    def speed_classes(self) -> tuple[float, ...]:
        """Upper ends of the speed classes [m/s] (|walk.speed|), increasing; () when standing."""
        return tuple(float(s) for s in self.calibration.get("speed_classes", ()))

    @property
    def speed_signs(self) -> tuple[float, ...]:
        """The walking directions the budget cells are split by: (1.0, -1.0), forward
        (walk.speed >= 0) and backward (< 0), when the calibration declares ``split_direction =
        true``; (1.0,) otherwise (a speed class then bounds |walk.speed| in either direction).
        Backward touch-downs meet the floor harder than forward ones (README "Backward walking
        sets the 0.2 m/s budgets"), so one table for both gives forward walks the backward
        budget."""
        return (1.0, -1.0) if self.splits_direction else (1.0,)

    @property
    def splits_direction(self) -> bool:
        """Forward and backward walks have budget cells of their own (``split_direction``)."""
        return bool(self.calibration.get("split_direction"))

    def cell(self, tau: float, speed: float) -> str:
        """The budget cell of a run: ``tau=0.01``, ``tau=0.01,speed<=0.2`` or, split by
        direction, ``tau=0.01,speed<=0.2,backward`` (walk.speed < 0) / ``...,forward``."""
        key = f"tau={tau:g}"
        if not self.speed_classes:
            return key
        top = next((t for t in self.speed_classes if abs(speed) <= t + 1e-9),
                   self.speed_classes[-1])
        key = f"{key},speed<={top:g}"
        if self.splits_direction:
            key += ",backward" if speed < 0 else ",forward"
        return key

    @property
    def calibration_key(self) -> str:
        """sha256 of what a calibration depends on (the family, the certified limits, the
        calibration plan): a budget table calibrated under another key is stale. Exclusions
        and the validation plan may change without it."""
        limits = {k: [v.low, v.high, v.choices] for k, v in sorted(self.certified.items())}
        text = json.dumps([sorted(self.applies.items()), limits,
                           sorted(self.calibration.items())], default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def cells(self) -> dict[str, tuple[float, float]]:
        """Every budget cell: key -> (tau [s], the fastest walk.speed of its class [m/s], capped
        at the certified maximum in its direction, negative for a backward cell; 0 when
        standing)."""
        out = {}
        for tau in self.taus:
            for sign in self.speed_signs:
                for top in self.speed_classes or (0.0,):
                    fastest = sign * min(top, self.fastest_speed(sign))
                    out[self.cell(tau, fastest)] = (tau, fastest)
        return out

    def fastest_speed(self, sign: float = 1.0) -> float:
        """The largest certified |walk.speed| [m/s] in the direction ``sign`` (inf if walking
        speed is not limited)."""
        speed = self.certified.get("walk.speed")
        if speed is None or speed.low is None:
            return math.inf
        return speed.high if sign > 0 else -speed.low

    def is_excluded(self, tau: float, speed: float) -> bool:
        return self.cell(tau, speed) in self.excluded


@dataclass(frozen=True)
class Verdict:
    """An envelope's judgement of a scenario: the envelope (None if no family has one), whether
    the scenario is inside, and what is outside (one message per field)."""

    envelope: Envelope | None
    outside: tuple[str, ...] = ()

    @property
    def certified(self) -> bool:
        return self.envelope is not None and not self.outside

    def summary(self) -> dict[str, Any]:
        """The summary.json entry."""
        if self.envelope is None:
            return {"name": None, "certified": False,
                    "note": "no declared envelope covers this scenario's family; its WBC "
                    "budget comes from an example calibration (tools.calibrate)"}
        return {"name": self.envelope.name, "certified": self.certified,
                "file": self.envelope.path.name, "outside": list(self.outside)}


def _limit(path: Path, key: str, spec: Any) -> Limit:
    if spec == "any":
        return Limit()
    if isinstance(spec, list) and spec:
        return Limit(choices=tuple(spec))
    if isinstance(spec, dict) and set(spec) == {"low", "high"}:
        low, high = spec["low"], spec["high"]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in (low, high)) \
                or low > high:
            raise ScenarioError(f"{path}: certified.{key}: need numbers low <= high, got {spec}")
        return Limit(float(low), float(high))
    raise ScenarioError(f"{path}: certified.{key}: expected {{low = .., high = ..}}, a non-empty "
                        f"list of values or \"any\", got {spec!r}")


def load_envelope(path: str | Path) -> Envelope:
    """Read an envelope file; a malformed one raises ScenarioError naming the key."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioError(f"{path}: cannot read the envelope ({exc})") from exc
    unknown = set(raw) - set(TOP_KEYS)
    if unknown:
        raise ScenarioError(f"{path}: unknown key {sorted(unknown)[0]!r}; valid keys: "
                            f"{', '.join(TOP_KEYS)}")
    for key in ("applies", "certified"):
        if not isinstance(raw.get(key), dict) or not raw[key]:
            raise ScenarioError(f"{path}: [{key}] missing or empty")
    from scenarios.schema import SCHEMA_KEYS

    for key in (*raw["applies"], *raw["certified"]):
        if key not in SCHEMA_KEYS:
            raise ScenarioError(f"{path}: {key!r} is not a scenario field; valid: "
                                f"{', '.join(sorted(SCHEMA_KEYS))}")
    certified = {k: _limit(path, k, v) for k, v in raw["certified"].items()}
    _check_calibration(path, raw.get("calibration", {}), certified.get("walk.speed"))
    envelope = Envelope(raw.get("name", path.stem), path, dict(raw["applies"]), certified,
                        dict(raw.get("calibration", {})), dict(raw.get("validation", {})),
                        raw.get("description", ""))
    return dataclasses.replace(envelope, excluded=_excluded(envelope, raw.get("excluded", [])))


# [calibration] probabilities: key -> (lowest, highest), both excluded
PROBABILITIES = {"exceedance": (0.0, 0.5), "confidence": (0.5, 1.0)}


def _check_calibration(path: Path, plan: dict, speed: Limit | None) -> None:
    """The calibration's probabilities inside their open ranges, and a split by direction only
    where both directions are certified (a one-line error if not)."""
    split = plan.get("split_direction", False)
    if not isinstance(split, bool):
        raise ScenarioError(f"{path}: calibration.split_direction: {split!r}; valid: true or "
                            "false")
    if split and (speed is None or speed.low is None or not speed.low < 0.0 < speed.high):
        raise ScenarioError(f"{path}: calibration.split_direction: needs certified walk.speed "
                            "with low < 0 < high (forward and backward walking)")
    for key, (low, high) in PROBABILITIES.items():
        value = plan.get(key)
        if value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not low < value < high:
            raise ScenarioError(f"{path}: calibration.{key}: {value!r}; valid: a number in "
                                f"({low:g}, {high:g})")


def _excluded(envelope: Envelope, entries: Any) -> dict[str, str]:
    """``[[excluded]]`` tables (``cells = [...]``, ``reason = "..."``) as cell -> reason."""
    if not isinstance(entries, list):
        raise ScenarioError(f"{envelope.path}: excluded: expected [[excluded]] tables")
    valid = set(envelope.cells())
    out = {}
    for i, entry in enumerate(entries):
        cells, reason = entry.get("cells"), entry.get("reason")
        if not isinstance(cells, list) or not isinstance(reason, str) or not reason:
            raise ScenarioError(f"{envelope.path}: excluded[{i}]: needs cells = [...] and a "
                                "reason")
        for cell in cells:
            if cell not in valid:
                raise ScenarioError(f"{envelope.path}: excluded[{i}]: {cell!r} is not a cell; "
                                    f"valid: {', '.join(sorted(valid))}")
            out[cell] = reason
    return out


def envelopes() -> list[Envelope]:
    """Every declared envelope (``scenarios/envelopes/*.toml``), by file name."""
    return [load_envelope(p) for p in sorted(ENVELOPE_DIR.glob("*.toml"))]


def flat_fields(scenario: Scenario) -> dict[str, Any]:
    """The scenario's fields as dotted keys (``walk.speed``); an absent optional is None."""
    from scenarios.schema import SCHEMA_KEYS

    table = scenario.to_dict()
    out = {}
    for key in SCHEMA_KEYS:
        node: Any = table
        for part in key.split("."):
            node = node.get(part) if isinstance(node, dict) else None
        out[key] = tuple(node) if isinstance(node, list) else node
    return out


def envelope_of(scenario: Scenario) -> Envelope | None:
    """The envelope whose family the scenario belongs to, or None."""
    flat = flat_fields(scenario)
    found = [e for e in envelopes() if e.covers_family(flat)]
    return found[0] if found else None


def judge(scenario: Scenario) -> Verdict:
    """Is the scenario inside its family's envelope? Every field outside, one message each."""
    envelope = envelope_of(scenario)
    if envelope is None:
        return Verdict(None)
    from scenarios.schema import DEFAULTS

    flat = flat_fields(scenario)
    outside = []
    for key, value in flat.items():
        if key in envelope.applies or key.startswith(FREE_FIELDS):
            continue
        limit = envelope.certified.get(key)
        if limit is not None:
            if not limit.admits(value):
                outside.append(f"{key}: {value!r} outside the certified {limit.describe()}")
        elif not _same(value, DEFAULTS[key]):
            outside.append(f"{key}: {value!r} differs from the calibrated default "
                           f"{DEFAULTS[key]!r} (not a certified field)")
    if not outside and "tau" in envelope.certified:
        cell = envelope.cell(scenario.tau, scenario.walk.speed if scenario.walk.enabled else 0.0)
        if cell in envelope.excluded:
            outside.append(f"tau, walk.speed: cell {cell} excluded from the envelope "
                           f"({envelope.excluded[cell]})")
    return Verdict(envelope, tuple(outside))


def refuse_outside(verdict: Verdict) -> None:
    """Raise ScenarioError for a scenario outside its envelope (the first field, the count)."""
    if verdict.envelope is None or not verdict.outside:
        return
    more = f" (and {len(verdict.outside) - 1} more)" if len(verdict.outside) > 1 else ""
    raise ScenarioError(f"{verdict.outside[0]} of envelope {verdict.envelope.name!r} "
                        f"(scenarios/envelopes/{verdict.envelope.path.name}){more}; run with "
                        "--uncertified to run it anyway, marked uncertified")
