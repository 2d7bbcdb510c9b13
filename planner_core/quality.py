"""How good a flight is: its duration against the time-optimal bound, and how much of each limit it uses.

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
from typing import Any

import numpy as np


def axis_bound(d: float, v: float, a: float) -> float:
    """Shortest time [s] to move ``|d|`` [m] from rest to rest along one axis under ``v``, ``a``."""
    d = abs(float(d))
    if d <= 0.0:
        return 0.0
    return d / v + v / a if d >= v * v / a else 2.0 * math.sqrt(d / a)


def rest_to_rest_bound(p0, p1, v: float, a: float) -> float:
    """Lower bound [s] on any rest-to-rest motion from ``p0`` to ``p1`` [m] under per-axis limits."""
    return max(axis_bound(x1 - x0, v, a) for x0, x1 in zip(p0, p1))


def flight_quality(samples, manipulations, params, start, end) -> dict[str, Any]:
    """The plan's ``quality``: ``flight_s`` (duration without the grips), ``bound_s`` (the summed
    rest-to-rest bounds), ``bound_ratio`` and per leg its span [s], bound [s] and the peak fraction
    of the base's velocity and acceleration limits it uses (largest per-axis magnitude over the
    limit); per manipulation the peak fractions of the EE's limits over the reach and retract."""
    t = np.asarray(samples.t, float)
    rests = [np.asarray(start, float)] + [np.asarray(m.base_position, float) for m in manipulations] + \
        [np.asarray(end, float)]
    bounds_t = [0.0] + [x for m in manipulations for x in (m.t_G, m.t_G + m.t_grip)] + [float(t[-1])]
    legs = []
    for i in range(len(rests) - 1):
        t0, t1 = bounds_t[2 * i], bounds_t[2 * i + 1]
        sel = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
        bound = rest_to_rest_bound(rests[i], rests[i + 1], params.base_v_max, params.base_a_max)
        legs.append({
            "t_start": t0, "t_end": t1, "duration_s": t1 - t0, "bound_s": bound,
            "ratio": (t1 - t0) / bound if bound > 0 else None,
            "peak_velocity_fraction": _peak(samples.base_velocity, sel, params.base_v_max),
            "peak_acceleration_fraction": _peak(samples.base_acceleration, sel, params.base_a_max),
        })
    arm = []
    for m in manipulations:
        sel = ((t >= m.t_B) & (t <= m.t_G)) | ((t >= m.t_G + m.t_grip) & (t <= m.t_retracted))
        arm.append({"task": m.index,
                    "peak_velocity_fraction": _peak(samples.ee_velocity, sel, params.ee_v_max),
                    "peak_acceleration_fraction": _peak(samples.ee_acceleration, sel, params.ee_a_max)})
    flight = sum(leg["duration_s"] for leg in legs)
    bound = sum(leg["bound_s"] for leg in legs)
    return {"flight_s": flight, "bound_s": bound, "bound_ratio": flight / bound if bound > 0 else None,
            "duration_s": float(t[-1]), "legs": legs, "arm": arm}


def _peak(x, sel: np.ndarray, limit: float) -> float | None:
    if x is None or not sel.any():
        return None
    return float(np.abs(np.asarray(x)[sel]).max() / limit)
