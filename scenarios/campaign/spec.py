"""Campaign files: a base scenario, fixed changes and the axes to vary, expanded into runs.

    name = "stand-seeds"          # optional: the file's stem
    base = "stand"                # a catalogue name, or a scenario file (relative to this file)
    combine = "product"           # or "zip": the i-th values of every axis together
    uncertified = false           # true: run scenarios outside their envelope, marked so

    [set]                         # applied to every run (dotted keys)
    duration = 1.0

    [axes]
    seed = [1, 2, 3]                                           # a list
    "walk.speed" = {start = 0.0, stop = 0.3, step = 0.1}       # a range, stop included
    "actuation.peak" = {random = "uniform", low = 0.0, high = 0.004, count = 5, seed = 7}
    "actuation.profile" = {random = "choice", values = ["uniform", "extreme"], count = 5, seed = 8}
    "seed" = {random = "integers", low = 0, high = 1000, count = 5, seed = 9}  # high included

A uniform sample may be rounded to a quantum (``round = 0.001`` for tau or a delay, which must be
multiples of 1 ms). Every run is the base scenario overridden by ``set`` and its axis values
through ``scenarios.schema.override``, so a bad value is refused, naming the field and its valid
range, before any run starts. A run's id is the hash of its scenario's TOML text: the same run
keeps its id (and its directory) when the axes are reordered or extended.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from controller.errors import BoundwalkError
from scenarios import catalog, schema
from scenarios.spec import Scenario

__all__ = ["Campaign", "CampaignError", "RunSpec", "expand", "load_campaign", "parse_set"]

RANDOM_KINDS = ("uniform", "integers", "choice")
MAX_RUNS = 100_000
TOP_KEYS = ("name", "description", "base", "combine", "set", "axes", "uncertified")


class CampaignError(BoundwalkError):
    """A campaign file or ``--set`` value outside its valid form."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: its id, its axis values and its scenario (``text`` = its TOML)."""

    run_id: str
    params: dict[str, Any]
    scenario: Scenario
    text: str


@dataclass
class Campaign:
    """A campaign: its name, base scenario, fixed changes and axes (key -> list of values)."""

    name: str
    base: str
    fixed: dict[str, Any] = field(default_factory=dict)
    axes: dict[str, list[Any]] = field(default_factory=dict)
    combine: str = "product"
    description: str = ""
    # run scenarios outside their declared envelope (marked uncertified) instead of refusing
    uncertified: bool = False


def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    """Nested tables to dotted keys; an axis table (``start`` or ``random``) stays a value."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and not ({"start", "random"} & set(value)):
            out.update(_flatten(value, path + "."))
        else:
            out[path] = value
    return out


def _number(path: str, spec: dict, key: str) -> float:
    value = spec.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise CampaignError(f"axes.{path}.{key}: expected a finite number, got {value!r}")
    return value


def _tidy(value: float) -> float | int:
    """A grid value without binary noise (0.30000000000000004 -> 0.3)."""
    return float(f"{value:.12g}")


def _range(path: str, spec: dict) -> list[Any]:
    unknown = set(spec) - {"start", "stop", "step"}
    if unknown:
        raise CampaignError(f"axes.{path}: unknown key {sorted(unknown)[0]!r} in a range; "
                            "valid keys: start, stop, step")
    start, stop, step = (_number(path, spec, k) for k in ("start", "stop", "step"))
    if step <= 0 or stop < start:
        raise CampaignError(f"axes.{path}: a range needs step > 0 and stop >= start, got "
                            f"start = {start!r}, stop = {stop!r}, step = {step!r}")
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > MAX_RUNS:
        raise CampaignError(f"axes.{path}: {count} values; valid: at most {MAX_RUNS}")
    ints = all(isinstance(v, int) for v in (start, stop, step))
    return [start + i * step if ints else _tidy(start + i * step) for i in range(count)]


def _random(path: str, spec: dict) -> list[Any]:
    kind = spec["random"]
    allowed = {"random", "count", "seed"} | ({"values"} if kind == "choice" else
                                             {"low", "high", "round"})
    if kind not in RANDOM_KINDS:
        raise CampaignError(f"axes.{path}.random: {kind!r} is not one of "
                            f"{', '.join(RANDOM_KINDS)}")
    unknown = set(spec) - allowed
    if unknown:
        raise CampaignError(f"axes.{path}: unknown key {sorted(unknown)[0]!r} for random = "
                            f"{kind!r}; valid keys: {', '.join(sorted(allowed))}")
    count, seed = spec.get("count"), spec.get("seed")
    for name, value, lo in (("count", count, 1), ("seed", seed, 0)):
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= 2**31 - 1:
            raise CampaignError(f"axes.{path}.{name}: expected an integer in [{lo}, 2147483647], "
                                f"got {value!r}")
    if count > MAX_RUNS:
        raise CampaignError(f"axes.{path}.count: {count}; valid: at most {MAX_RUNS}")
    rng = np.random.default_rng(seed)
    if kind == "choice":
        values = spec.get("values")
        if not isinstance(values, list) or not values:
            raise CampaignError(f"axes.{path}.values: expected a non-empty list, got {values!r}")
        return [values[int(i)] for i in rng.integers(0, len(values), count)]
    low, high = _number(path, spec, "low"), _number(path, spec, "high")
    if high < low:
        raise CampaignError(f"axes.{path}: high = {high!r} must be >= low = {low!r}")
    if kind == "integers":
        if not all(isinstance(v, int) for v in (low, high)):
            raise CampaignError(f"axes.{path}: integers need integer low and high, got "
                                f"{low!r}, {high!r}")
        return [int(v) for v in rng.integers(low, high, count, endpoint=True)]
    samples = rng.uniform(low, high, count)
    quantum = spec.get("round")
    if quantum is not None:
        q = _number(path, spec, "round")
        if q <= 0:
            raise CampaignError(f"axes.{path}.round: must be > 0, got {q!r}")
        samples = np.clip(np.round(samples / q) * q, low, high)
    return [_tidy(float(v)) for v in samples]


def axis_values(path: str, spec: Any) -> list[Any]:
    """The values of one axis: a list, a range table or a random table."""
    if isinstance(spec, list):
        if not spec:
            raise CampaignError(f"axes.{path}: an empty list; give at least one value")
        return list(spec)
    if isinstance(spec, dict) and "start" in spec:
        return _range(path, spec)
    if isinstance(spec, dict) and "random" in spec:
        return _random(path, spec)
    return [spec]  # one value: the axis is a constant


def _scalar(text: str) -> Any:
    low = text.strip()
    if low in ("true", "false"):
        return low == "true"
    for kind in (int, float):
        try:
            return kind(low)
        except ValueError:
            pass
    return low


def parse_set(item: str) -> tuple[str, list[Any]]:
    """``key=v1,v2,...`` or ``key=start:stop:step`` (a range, stop included) of ``--set``."""
    key, sep, values = item.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise CampaignError(f"--set: {item!r} must be KEY=V1,V2,... or KEY=START:STOP:STEP")
    parts = values.split(":")
    if len(parts) == 3 and "," not in values:
        nums = [_scalar(p) for p in parts]
        if not all(isinstance(n, int | float) and not isinstance(n, bool) for n in nums):
            raise CampaignError(f"--set {key}: a range START:STOP:STEP needs numbers, "
                                f"got {values!r}")
        return key, _range(key, dict(zip(("start", "stop", "step"), nums, strict=True)))
    return key, [_scalar(v) for v in values.split(",")]


def _load_table(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CampaignError(f"campaign: no such file {path}") from None
    except tomllib.TOMLDecodeError as exc:
        raise CampaignError(f"campaign: {path} is not valid TOML ({exc})") from None


def load_campaign(spec: str | Path, sets: list[str] = ()) -> Campaign:
    """A campaign file, or a scenario (name or file) to sweep with ``sets`` alone.

    ``sets``: ``--set`` items; each replaces the file's axis of the same key.
    """
    path = Path(spec)
    table = _load_table(path) if path.suffix == ".toml" else {}
    if "base" in table:
        unknown = set(table) - set(TOP_KEYS)
        if unknown:
            raise CampaignError(f"{sorted(unknown)[0]}: unknown key of a campaign file; "
                                f"valid keys: {', '.join(TOP_KEYS)}")
        base = table["base"]
        if not isinstance(base, str):
            raise CampaignError(f"base: expected a scenario name or path, got {base!r}")
        if base.endswith(".toml") and not Path(base).is_absolute():
            base = str(path.parent / base)
        name = table.get("name", path.stem)
        fixed = _flatten(table.get("set", {}))
        axes = {k: axis_values(k, v) for k, v in _flatten(table.get("axes", {})).items()}
        combine = table.get("combine", "product")
    else:  # a scenario: the campaign is its --set axes
        base = str(spec)
        name = f"{catalog.load(base).name}-sweep"
        fixed, axes, combine = {}, {}, "product"
    if combine not in ("product", "zip"):
        raise CampaignError(f"combine: {combine!r} is not one of product, zip")
    if not isinstance(name, str) or not name or "/" in name:
        raise CampaignError(f"name: {name!r} must be a non-empty name without '/'")
    for item in sets:
        key, values = parse_set(item)
        axes[key] = values
    uncertified = table.get("uncertified", False)
    if not isinstance(uncertified, bool):
        raise CampaignError(f"uncertified: expected true or false, got {uncertified!r}")
    return Campaign(name, base, fixed, axes, combine, table.get("description", ""), uncertified)


def _combinations(campaign: Campaign) -> list[dict[str, Any]]:
    keys = list(campaign.axes)
    columns = [campaign.axes[k] for k in keys]
    if campaign.combine == "zip":
        lengths = {len(c) for c in columns}
        if len(lengths) > 1:
            sizes = ", ".join(f"{k}: {len(c)}" for k, c in zip(keys, columns, strict=True))
            raise CampaignError(f"combine: zip needs axes of one length, got {sizes}")
        return [dict(zip(keys, row, strict=True)) for row in zip(*columns, strict=True)]
    count = math.prod(len(c) for c in columns)
    if count > MAX_RUNS:
        raise CampaignError(f"axes: {count} runs; valid: at most {MAX_RUNS}")
    return [dict(zip(keys, row, strict=True)) for row in itertools.product(*columns)]


def scenario_hash(text: str) -> str:
    """The resume key of a run: sha256 of its scenario's TOML text."""
    return hashlib.sha256(text.encode()).hexdigest()


def expand(campaign: Campaign) -> list[RunSpec]:
    """Every run of a campaign, checked: a bad value raises ``ScenarioError`` naming the axis
    value's field and valid range. Runs of identical scenarios are kept once.

    A base with ``sweep_tau`` (long-period) becomes an axis on tau unless tau is an axis.
    Recording to Rerun is off unless ``set`` or an axis turns it on (data.mcap is what
    ``boundwalk check`` reads).
    """
    base = catalog.load(campaign.base)
    defaults: dict[str, Any] = {"record.rerun": False, "sweep_tau": []}
    axes = dict(campaign.axes)
    if base.sweep_tau and "tau" not in axes and "tau" not in campaign.fixed:
        axes["tau"] = list(base.sweep_tau)
    campaign = dataclasses.replace(campaign, axes=axes)
    runs, seen = [], set()
    for params in _combinations(campaign):
        scenario = schema.override(base, {**defaults, **campaign.fixed, **params})
        text = schema.dumps(scenario)
        key = scenario_hash(text)
        if key in seen:
            continue
        seen.add(key)
        runs.append(RunSpec(key[:12], params, scenario, text))
    return runs
