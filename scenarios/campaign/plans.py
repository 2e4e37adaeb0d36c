"""Campaigns that sample a declared envelope: the calibration's (stratified by budget cell) and
the validation's (the whole envelope afresh, other seeds).

Each certified field is drawn independently per run: a range uniformly (rounded to the quantum
its field needs: 1 ms for times, 0.01 m/s for speeds, 0.1 mm for magnitudes), a list of choices
uniformly, ``"any"`` (the emergency stop) as no stop for half of the runs and a uniform instant
of the run for the other half. In the calibration the stops are stratified by the gait phase
they fall in instead (``STOP_CLASSES``, in turn over a cell's stopping runs: the weight shift
before the first lift-off, the first or second half of a single support, a double support; the
step drawn uniformly among those the run reaches), so that every class of stop is measured by
design: a rare one (a stop in the 0.5 s before the first step) is not left to chance. One run
in four (the calibration: one in ``corner_every``) is a
corner: every magnitude at the top of its
range (the largest disturbances, the fastest walk of its cell, the longest delay), the events
that dominate the WBC's error (touch-downs at speed, stops) being kept random. The base of both
is the envelope's family with the fields of the catalogue's ``walk`` left at their defaults.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from scenarios.campaign.spec import Campaign
from scenarios.envelope import Envelope, Limit

__all__ = ["STOP_CLASSES", "calibration_campaign", "corner_scenario", "stop_instant",
           "validation_campaign"]

# fields a corner run does not push to their top (they are not disturbance magnitudes)
NOT_MAGNITUDES = ("duration", "walk.steps", "walk.stop_at", "actuation.period",
                  "model_error.period", "estimation.period")
CORNER_EVERY = 4


def _quantum(key: str) -> float:
    if key in ("duration", "walk.stop_at", "delay.seconds", "tau") or key.endswith(".period"):
        return 0.001
    if key == "walk.speed":
        return 0.01
    return 1e-4


def _tidy(value: float, key: str) -> float:
    q = _quantum(key)
    return float(f"{round(value / q) * q:.10g}")


def _draw(key: str, limit: Limit, rng: np.random.Generator, corner: bool, duration: float):
    if limit.choices is not None:
        return limit.choices[int(rng.integers(len(limit.choices)))]
    if limit.low is None:  # "any": the stop, at any instant of the run or none
        return _tidy(float(rng.uniform(0.0, duration)), key) if rng.random() < 0.5 else -1.0
    if key == "walk.steps":
        return int(rng.integers(int(limit.low), int(limit.high), endpoint=True))
    if corner and key not in NOT_MAGNITUDES:
        if key == "walk.speed" and limit.low < 0 and rng.random() < 0.5:
            return _tidy(limit.low, key)  # backward walking certified: its fastest is a corner
        return _tidy(limit.high, key)
    return _tidy(float(rng.uniform(limit.low, limit.high)), key)


STOP_CLASSES = ("weight_shift", "single_early", "single_late", "double")


def _gait_timing() -> tuple[float, float, float]:
    """(t_start, t_single, t_double) [s] of the campaigns' base walk (the envelope does not
    certify the schedule, so every run keeps it)."""
    from scenarios import catalog

    walk = catalog.load("walk").walk
    return walk.t_start, walk.t_single, walk.t_double


def stop_instant(stop_class: str, rng: np.random.Generator, duration: float, steps: int,
                 timing: tuple[float, float, float]) -> float:
    """An emergency-stop instant [s, 1 ms quantum] in phase class ``stop_class`` (one of
    STOP_CLASSES) of a walk of ``steps`` steps with schedule ``timing`` (t_start, t_single,
    t_double), inside a run of ``duration`` s: the step uniformly among those the walk takes
    that end inside the run, the instant uniformly in the class's part of it. A run too short
    for any step gets a weight-shift stop."""
    t_start, t_single, t_double = timing
    t_step = t_single + t_double
    reached = min(int(steps), math.floor((duration - t_start) / t_step))
    if stop_class == "weight_shift" or reached <= 0:
        return _tidy(float(rng.uniform(0.0, min(t_start, duration))), "walk.stop_at")
    t0 = t_start + int(rng.integers(reached)) * t_step
    window = {"single_early": (0.0, 0.5 * t_single), "single_late": (0.5 * t_single, t_single),
              "double": (t_single, t_step)}[stop_class]
    q = _quantum("walk.stop_at")  # kept a quantum off the class's edges after rounding
    return _tidy(t0 + float(rng.uniform(window[0] + q, window[1] - q)), "walk.stop_at")


def _stratify_stops(sets: list[dict], rng: np.random.Generator, duration: float,
                    timing: tuple[float, float, float]) -> None:
    """Give the stopping runs of one cell (walk.stop_at >= 0) a stop instant of each class of
    STOP_CLASSES in turn (stop_instant, schedule ``timing``)."""
    stopping = [p for p in sets if p.get("walk.stop_at", -1.0) >= 0.0]
    for j, params in enumerate(stopping):
        params["walk.stop_at"] = stop_instant(STOP_CLASSES[j % len(STOP_CLASSES)], rng,
                                              duration, int(params.get("walk.steps", 10**6)),
                                              timing)


def _class_speed(cell: Limit, speed: Limit, rng: np.random.Generator, corner: bool,
                 duration: float, sign: float | None = None) -> float:
    """A walking speed [m/s] of a speed class: its magnitude drawn in the class (``cell``, a
    range of |walk.speed|), in the direction ``sign`` of a cell split by direction; without
    one, backward for half the runs when the envelope certifies backward walking
    (``speed.low`` < 0, the magnitude capped at -speed.low)."""
    magnitude = _draw("walk.speed", cell, rng, corner, duration)
    if sign is not None:
        return math.copysign(magnitude, sign)
    if speed.low < 0 and rng.random() < 0.5:
        return -min(magnitude, -speed.low)
    return magnitude


def _class_limits(envelope: Envelope, sign: float) -> list[tuple[float | None, Limit | None]]:
    """(top, the range of |walk.speed| its runs draw from) of each speed class in the
    direction ``sign`` (one entry (None, None) when standing). Unsplit, a class spans both
    directions' magnitudes; a backward class starts one quantum above 0 (a speed of 0 is
    forward)."""
    speed = envelope.certified.get("walk.speed")
    if not envelope.speed_classes:
        return [(None, None)]
    split, q = envelope.splits_direction, _quantum("walk.speed")
    cap = envelope.fastest_speed(sign) if split else max(speed.high, -speed.low)
    low = q if split and sign < 0 else max(speed.low, 0.0)
    out = []
    for top in envelope.speed_classes:
        out.append((top, Limit(low, min(top, cap))))
        low = top + q
    return out


def _run(envelope: Envelope, rng: np.random.Generator, duration: float, fixed: dict,
         corner: bool) -> dict:
    """One parameter set over the certified fields (``fixed`` ones held) and a seed."""
    params = {key: fixed[key] if key in fixed else _draw(key, limit, rng, corner, duration)
              for key, limit in envelope.certified.items() if key != "duration"}
    params["seed"] = int(rng.integers(1, 2**31 - 1))
    return params


def _campaign(envelope: Envelope, name: str, runs: list[dict], fixed: dict,
              uncertified: bool) -> Campaign:
    keys = sorted({k for r in runs for k in r})
    axes = {k: [r[k] for r in runs] for k in keys}
    return Campaign(name, "walk" if envelope.applies.get("walk.enabled") else "stand",
                    {**_base_fields(envelope), **fixed}, axes, "zip",
                    f"sampled from envelope {envelope.name}", uncertified)


def _base_fields(envelope: Envelope) -> dict:
    """The family's values; every other field the base (catalogue ``walk`` or ``stand``) sets
    is a certified field, hence an axis of the campaign."""
    return {**envelope.applies, "record.rerun": False}


def text_seed(text: str) -> int:
    """A 64-bit seed named by ``text`` (the first 8 bytes of its sha256): stable across
    processes and versions, unlike hash()."""
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")


def _cell_rng(seed: int, cell: str) -> np.random.Generator:
    """The generator of one calibration cell: the plan's seed and the cell's name."""
    return np.random.default_rng([int(seed), text_seed(cell)])


def calibration_campaign(envelope: Envelope, name: str | None = None,
                         only: str | None = None) -> Campaign:
    """The calibration's campaign: ``runs_per_cell`` runs in every budget cell (tau x speed
    class) not excluded, each declaring the provisional budget and run uncertified (the budget it
    measures does not exist yet). Each cell draws from its own generator (the plan's seed and
    the cell's name), so excluding a cell or probing one leaves every other cell's sample as it
    was. ``only``: that one cell's sample, excluded or not (a probe of whether it would
    certify: the very runs a calibration of that cell would make)."""
    if only is not None and only not in envelope.cells():
        from scenarios.campaign.spec import CampaignError

        raise CampaignError(f"cell: {only!r} is not a cell of {envelope.name}; valid: "
                            f"{', '.join(envelope.cells())}")
    plan = envelope.calibration
    duration = float(plan["duration"])
    # the corners set a cell's largest errors: the calibration may sample them more often
    every = int(plan.get("corner_every", CORNER_EVERY))
    timing = _gait_timing()
    speed = envelope.certified.get("walk.speed")
    runs = []
    for tau in envelope.taus:
        for sign in envelope.speed_signs:
            for top, cell_limit in _class_limits(envelope, sign):
                key = envelope.cell(tau, sign * (top or 0.0))
                if (key != only) if only is not None else (key in envelope.excluded):
                    continue
                rng = _cell_rng(plan["seed"], key)
                sets = [_run(envelope, rng, duration, {"tau": tau}, i % every == 0)
                        for i in range(int(plan["runs_per_cell"]))]
                _stratify_stops(sets, rng, duration, timing)
                for i, params in enumerate(sets):
                    if top is not None:
                        params["walk.speed"] = _class_speed(
                            cell_limit, speed, rng, i % every == 0, duration,
                            sign if envelope.splits_direction else None)
                runs += sets
    provisional = float(plan["provisional_wbc_budget"])
    fixed = {"duration": duration, "certificate.wbc_budget": provisional,
             "certificate.wbc_instantaneous": float(plan.get("provisional_instantaneous",
                                                             provisional))}
    return _campaign(envelope, name or f"calibrate-{envelope.path.stem}", runs, fixed, True)


def validation_campaign(envelope: Envelope, runs: int | None = None,
                        duration: float | None = None, seed: int | None = None,
                        name: str | None = None) -> Campaign:
    """The validation's campaign: ``runs`` draws over the whole envelope with its own seed
    (never the calibration's), each run certified (refused if outside the envelope)."""
    plan = envelope.validation
    seed = int(plan["seed"] if seed is None else seed)
    if seed == int(envelope.calibration.get("seed", -1)):
        from scenarios.campaign.spec import CampaignError

        raise CampaignError(f"seed: {seed} is the calibration's; valid: any other seed")
    rng = np.random.default_rng(seed)
    duration = float(plan["duration"] if duration is None else duration)
    count = int(plan["runs"] if runs is None else runs)
    sets = []
    while len(sets) < count:  # the excluded cells are not part of the envelope
        corner = len(sets) % CORNER_EVERY == 0
        params = _run(envelope, rng, duration, {}, corner)
        speed = params.get("walk.speed", 0.0)
        if corner and envelope.is_excluded(params["tau"], speed):
            # a corner is the top of what is certified at its tau (and direction): the fastest
            # class left in
            top = _fastest_certified(envelope, params["tau"], speed)
            if top is None:
                continue
            params["walk.speed"] = math.copysign(top, speed)
        if not envelope.is_excluded(params["tau"], params.get("walk.speed", 0.0)):
            sets.append(params)
    return _campaign(envelope, name or f"validate-{envelope.path.stem}", sets,
                     {"duration": duration}, False)


def _fastest_certified(envelope: Envelope, tau: float, speed: float) -> float | None:
    """The top |walk.speed| of the fastest speed class not excluded at ``tau`` in the direction
    of ``speed`` when the cells are split by direction (None: none)."""
    tops = [abs(top) for key, (t, top) in envelope.cells().items()
            if abs(t - tau) < 1e-12 and key not in envelope.excluded
            and not (envelope.splits_direction and (top < 0) != (speed < 0))]
    return max(tops) if tops else None


def corner_scenario(envelope: Envelope, tau: float, speed: float, budgets: dict[str, float]):
    """The envelope's worst point for the certificate at (tau, speed): every magnitude at the
    top of its range, the other fields at a value inside, the ``budgets`` declared
    (``certificate.<key>``). The bounds grow with every magnitude, so if this point is
    certifiable every point of the cell is."""
    from scenarios import catalog, schema

    params: dict = {}
    for key, limit in envelope.certified.items():
        if limit.choices is not None:
            params[key] = limit.choices[0]
        elif limit.low is not None and key not in NOT_MAGNITUDES:
            params[key] = limit.high
    params.update({"tau": tau, "walk.speed": speed, "duration": 1.0, "walk.steps": 1,
                   **{f"certificate.{k}": v for k, v in budgets.items()}})
    base = catalog.load("walk" if envelope.applies.get("walk.enabled") else "stand")
    return schema.override(base, {**_base_fields(envelope), **params})
