"""How good a flight is: its duration against the time-optimal bound, and how much of each limit it
uses.

For a rest-to-rest motion over a displacement ``d`` [m] along one axis with per-axis limits ``v``
[m/s] and ``a`` [m/s^2], no trajectory is faster than the bang-coast-bang profile:

    T(d) = d / v + v / a      if d >= v^2 / a   (it reaches the speed limit)
    T(d) = 2 sqrt(d / a)      otherwise

The largest ``T`` over the three axes is a lower bound on the duration of any leg between rests
(whatever path it takes: a detour only adds time). The plan's base flies one leg from each rest to
the next (start, each grasp, end); the grips in between are not flight. The ratio of the flown time
to the summed bound says how near the time-optimal the plan is (1 is unreachable with any obstacle
in the way, or with smooth jerk).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from .params import Params
    from .plan import Manipulation, Samples


def axis_bound(d: float, v: float, a: float) -> float:
    """Shortest time [s] to move ``|d|`` [m] from rest to rest along one axis under ``v``, ``a``."""
    d = abs(float(d))
    if d <= 0.0:
        return 0.0
    return d / v + v / a if d >= v * v / a else 2.0 * math.sqrt(d / a)


def axis_bound_from(d: float, v0: float, v: float, a: float) -> float:
    """Shortest time [s] to move ``d`` [m] along one axis starting at speed ``v0`` [m/s]
    (``|v0| <= v``) and ending at rest, under ``v``, ``a``: brake first if moving away or too fast
    to stop in ``d``, then the rest-to-rest bound for what is left, else accelerate, cruise and
    brake."""
    d, v0 = float(d), float(v0)
    if d < 0.0:
        d, v0 = -d, -v0
    v0 = max(-v, min(v, v0))
    stop = v0 * abs(v0) / (2.0 * a)  # where braking at once comes to rest
    if v0 < 0.0 or stop > d:
        return abs(v0) / a + axis_bound(d - stop, v, a)
    peak = min(v, math.sqrt(a * d + 0.5 * v0 * v0))
    cruise = d - (peak * peak - v0 * v0) / (2.0 * a) - peak * peak / (2.0 * a)
    return (peak - v0) / a + peak / a + (cruise / peak if peak > 0 else 0.0)


def arm_bound(
    p: NDArray[np.float64],
    v: NDArray[np.float64],
    target: NDArray[np.float64] | Sequence[float],
    v_max: float,
    a_max: float,
) -> float:
    """Per-axis lower bound [s] on an arm motion from ``p`` [m] moving at ``v`` [m/s] to rest at
    ``target`` under ``v_max``, ``a_max`` (``axis_bound_from``, the largest axis); a retract is that
    motion backwards in time, its end velocity reversed."""
    return max(
        axis_bound_from(float(target[k]) - float(p[k]), float(v[k]), v_max, a_max) for k in range(3)
    )


def rest_to_rest_bound(
    p0: NDArray[np.float64] | Sequence[float],
    p1: NDArray[np.float64] | Sequence[float],
    v: float,
    a: float,
) -> float:
    """Lower bound [s] on any rest-to-rest motion from ``p0`` to ``p1`` [m] under per-axis
    limits."""
    return max(axis_bound(x1 - x0, v, a) for x0, x1 in zip(p0, p1))


def flight_quality(
    samples: Samples,
    manipulations: Sequence[Manipulation],
    params: Params,
    start: ArrayLike,
    end: ArrayLike,
) -> dict[str, Any]:
    """The plan's ``quality``: ``flight_s`` (duration without the grips), ``bound_s`` (the summed
    rest-to-rest bounds), ``bound_ratio`` and per leg its span [s], bound [s] and the peak fraction
    of the base's velocity and acceleration limits it uses (largest per-axis magnitude over the
    limit); per manipulation the reach and retract durations, their per-axis lower bounds from the
    EE's state where the arm starts (or ends) moving (``axis_bound_from``), the ratios, and the
    peak fractions of the EE's limits over them."""
    t = np.asarray(samples.t, float)
    rests = (
        [np.asarray(start, float)]
        + [np.asarray(m.base_position, float) for m in manipulations]
        + [np.asarray(end, float)]
    )
    bounds_t = (
        [0.0] + [x for m in manipulations for x in (m.t_G, m.t_G + m.t_grip)] + [float(t[-1])]
    )
    legs = [
        _leg_quality(
            samples, t, bounds_t[2 * i], bounds_t[2 * i + 1], rests[i], rests[i + 1], params
        )
        for i in range(len(rests) - 1)
    ]
    arm = [_arm_quality(samples, t, m, params) for m in manipulations]
    flight = sum(leg["duration_s"] for leg in legs)
    bound = sum(leg["bound_s"] for leg in legs)
    return {
        "flight_s": flight,
        "bound_s": bound,
        "bound_ratio": flight / bound if bound > 0 else None,
        "duration_s": float(t[-1]),
        "legs": legs,
        "arm": arm,
    }


def _leg_quality(
    samples: Samples,
    t: NDArray[np.float64],
    t0: float,
    t1: float,
    p0: NDArray[np.float64],
    p1: NDArray[np.float64],
    params: Params,
) -> dict[str, Any]:
    """One leg's entry of ``quality["legs"]``: the flight from rest at ``p0`` at ``t0`` [s] to
    rest at ``p1`` at ``t1``, against its rest-to-rest bound and the base's limits."""
    sel = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    bound = rest_to_rest_bound(p0, p1, params.base_v_max, params.base_a_max)
    return {
        "t_start": t0,
        "t_end": t1,
        "duration_s": t1 - t0,
        "bound_s": bound,
        "ratio": (t1 - t0) / bound if bound > 0 else None,
        "peak_velocity_fraction": _peak(samples.base_velocity, sel, params.base_v_max),
        "peak_acceleration_fraction": _peak(samples.base_acceleration, sel, params.base_a_max),
    }


def _arm_quality(
    samples: Samples, t: NDArray[np.float64], m: Manipulation, params: Params
) -> dict[str, Any]:
    """One manipulation's entry of ``quality["arm"]``: its reach and retract against their
    bounds and the EE's limits."""
    sel = ((t >= m.t_B) & (t <= m.t_G)) | ((t >= m.t_G + m.t_grip) & (t <= m.t_retracted))
    reach, retract = m.t_G - m.t_B, m.t_retracted - m.t_G - m.t_grip
    # The reach starts moving with the base and ends at rest at the object; the retract is the
    # same motion backwards in time (from its end state, velocity reversed).
    reach_bound = _ee_bound(samples, m.t_B, m.position, 1.0, params)
    retract_bound = _ee_bound(samples, m.t_retracted, m.position, -1.0, params)
    return {
        "task": m.index,
        "reach_s": reach,
        "retract_s": retract,
        "reach_bound_s": reach_bound,
        "retract_bound_s": retract_bound,
        "reach_ratio": reach / reach_bound if reach_bound else None,
        "retract_ratio": retract / retract_bound if retract_bound else None,
        "peak_velocity_fraction": _peak(samples.ee_velocity, sel, params.ee_v_max),
        "peak_acceleration_fraction": _peak(samples.ee_acceleration, sel, params.ee_a_max),
    }


def _ee_bound(
    samples: Samples,
    t_at: float,
    target: NDArray[np.float64],
    sign: float,
    params: Params,
) -> float | None:
    """Per-axis lower bound [s] on an arm motion between the EE's state at ``t_at`` (the sample
    nearest it; velocity times ``sign``) and rest at ``target``, under the EE's limits."""
    if samples.ee_position is None or samples.ee_velocity is None:
        return None
    i = int(np.argmin(np.abs(np.asarray(samples.t, float) - t_at)))
    p, v = np.asarray(samples.ee_position)[i], sign * np.asarray(samples.ee_velocity)[i]
    return arm_bound(p, v, target, params.ee_v_max, params.ee_a_max)


def _peak(x: NDArray[np.float64] | None, sel: NDArray[np.bool_], limit: float) -> float | None:
    if x is None or not sel.any():
        return None
    return float(np.abs(np.asarray(x)[sel]).max() / limit)
