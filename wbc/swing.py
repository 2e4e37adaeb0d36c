"""Swing-foot trajectory between two footholds: quintic horizontally, bell-shaped vertically.

Position, velocity and acceleration are all zero at lift-off. With the default landing
(``land_speed = 0``) they are zero at touch-down too; a soft landing (``land_speed`` v > 0,
``press`` d > 0) instead ends the swing d below the floor, moving down at v, and continues down at
v after the swing's end: the sole meets the floor at a few cm/s about d / v before the scheduled
touch-down, wherever the floor really is, so contact can be detected from the contact itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SwingSample:
    """One sample of a sole trajectory, world frame: position (3,) m, velocity (3,) m/s,
    acceleration (3,) m/s^2."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def _quintic(tau: float) -> tuple[float, float, float]:
    """s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 and its first two tau-derivatives."""
    return (tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2),
            30.0 * tau**2 * (1.0 - tau) ** 2,
            60.0 * tau * (1.0 - tau) * (1.0 - 2.0 * tau))


def _bell(tau: float) -> tuple[float, float, float]:
    """b(tau) = 64 tau^3 (1 - tau)^3 (b(1/2) = 1) and its first two tau-derivatives."""
    u = 1.0 - tau
    return (64.0 * tau**3 * u**3,
            192.0 * tau**2 * u**2 * (1.0 - 2.0 * tau),
            384.0 * tau * u * (1.0 - 5.0 * tau + 5.0 * tau**2))


def _approach(tau: float) -> tuple[float, float, float]:
    """g(tau) = tau^3 (tau - 1) and its first two tau-derivatives: g(0) = g'(0) = g''(0) = 0,
    g(1) = 0, g'(1) = 1 (it turns a vertical speed on at tau = 1 without moving the end)."""
    return tau**3 * (tau - 1.0), 4.0 * tau**3 - 3.0 * tau**2, 12.0 * tau**2 - 6.0 * tau


def swing_trajectory(start: np.ndarray, end: np.ndarray, t: float, duration: float,
                     apex: float = 0.05, land_speed: float = 0.0,
                     press: float = 0.0, xy_fraction: float = 1.0,
                     approach_speed: float = 0.0, approach_time: float = 0.0) -> SwingSample:
    """Sole position/velocity/acceleration at time t (s) of a swing from `start` to `end` (3,) m.

    Horizontally and in the start-to-end height change: quintic s(t/T). Vertically on top: a
    bell apex * 64 tau^3 (1 - tau)^3, apex height `apex` m at mid-swing. Velocity and
    acceleration are zero at t = 0 and t = T; t outside [0, T] is clamped (the foot rests).

    xy_fraction < 1: the horizontal quintic ends at xy_fraction T (the sole then only descends,
    so that it meets the floor with no horizontal speed left to be stopped by friction).

    Soft landing: the height gets -press s(t/T) - land_speed T (t/T)^3 (t/T - 1) (zero rate at
    t = 0; at t = T the sole is `press` m below `end` moving down at `land_speed` m/s), and for
    t > T it keeps descending at land_speed (the caller stops the swing at touch-down).

    Slow approach (approach_speed v_a > 0 m/s, approach_time t_a in (0, T) s): the vertical
    motion (bell and height change) takes T - t_a and ends h_a = v_a t_a above `end`, already
    descending at v_a; the sole then goes straight down at v_a, reaching `end` at T and going on
    below it after T (the caller stops it at touch-down). The sole meets the floor at v_a,
    wherever within h_a of `end` the floor (or the sole's tracking error) really puts it. The
    horizontal motion ends at min(xy_fraction T, T - t_a).
    """
    if approach_speed > 0.0 and 0.0 < approach_time < duration:
        return _with_approach(start, end, t, duration, apex, xy_fraction,
                              approach_speed, approach_time)
    # plain floats, axis by axis: the same operations in the same order as with (3,) arrays,
    # without the ~40 small numpy calls (15 us a step of every swing)
    p0 = np.asarray(start, float).tolist()
    delta = [e - p for e, p in zip(np.asarray(end, float).tolist(), p0, strict=True)]
    late = max(t - duration, 0.0)
    tau = min(max(t / duration, 0.0), 1.0)
    s, ds, dds = _quintic(tau)
    b, db, ddb = _bell(tau)
    up = (0.0, 0.0, apex)
    pos = [p0[i] + s * delta[i] + b * up[i] for i in range(3)]
    vel = [(ds * delta[i] + db * up[i]) / duration for i in range(3)]
    acc = [(dds * delta[i] + ddb * up[i]) / duration**2 for i in range(3)]
    if xy_fraction < 1.0:  # the horizontal quintic over the first xy_fraction of the swing
        T_xy = xy_fraction * duration
        sx, dsx, ddsx = _quintic(min(max(t / T_xy, 0.0), 1.0))
        for i in range(2):
            pos[i] = p0[i] + sx * delta[i]
            vel[i] = dsx * delta[i] / T_xy
            acc[i] = ddsx * delta[i] / T_xy**2
    if land_speed > 0.0 or press > 0.0:
        v, T = land_speed, duration
        if late > 0.0:  # past the swing's end: straight down at land_speed
            pos[2] -= press + v * late
            vel = [0.0, 0.0, -v]
            acc = [0.0, 0.0, 0.0]
        else:
            g, dg, ddg = _approach(tau)
            pos[2] -= press * s + v * T * g
            vel[2] -= press * ds / T + v * dg
            acc[2] -= press * dds / T**2 + v * ddg / T
    return SwingSample(position=np.array(pos), velocity=np.array(vel), acceleration=np.array(acc))


def _with_approach(start, end, t, duration, apex, xy_fraction, v_a, t_a) -> SwingSample:
    """swing_trajectory with a slow vertical approach (see there)."""
    t1 = duration - t_a  # the vertical motion's end [s]
    # the horizontal end stays at xy_fraction of the whole swing (past t1: at t1, clamped)
    base = swing_trajectory(start, end, t, t1, apex=apex, xy_fraction=xy_fraction * duration / t1)
    pos, vel, acc = base.position, base.velocity, base.acceleration
    h_a = v_a * t_a
    if t >= t1:  # the approach: straight down at v_a through `end` (at t = duration)
        pos[2] = float(end[2]) + h_a - v_a * (t - t1)
        vel[2], acc[2] = -v_a, 0.0
        return base
    tau = max(t / t1, 0.0)
    s, ds, dds = _quintic(tau)
    g, dg, ddg = _approach(tau)
    pos[2] += h_a * s - v_a * t1 * g
    vel[2] += h_a * ds / t1 - v_a * dg
    acc[2] += h_a * dds / t1**2 - v_a * ddg / t1
    return base
