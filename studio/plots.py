"""The studio's plots (viser's uPlot): velocities and accelerations against their limits, the
end-effector relative to the base in the task's yaw frame against ``w_min``/``w_max``, and the
clearance to the nearest obstacle, each over time, with a vertical cursor at the timeline's time.

Everything here is a function of the plan: ``plot_specs(plan)`` gives, per chart, the x data,
the series (label, values, style) and the limit lines. Samples over a limit are an extra series
of red points (``over``), and a limit that is exceeded is drawn red, so a violation shows at a
glance. ``violation_points(plan)`` gives where the verifier's failed checks happened (their
``at_t``), drawn as red markers in the 3D view.

The cursor is a series of its own: the time ``t`` is inserted twice into the x data, the other
series are interpolated there, and the cursor series goes from the chart's bottom to its top
between those two points: a vertical line (uPlot accepts repeated x values).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from planner_core.plan import Plan
from planner_core.verify import point_box_signed_distance

MAX_PLOT_POINTS = 600
LIMIT_OK = "#888888"
LIMIT_BAD = "#e02020"
OVER = "#e02020"
CURSOR = "#222222"
AXIS_COLORS = ("#d9534f", "#3a9d3a", "#2f6fd6")  # x, y, z
NORM_COLOR = "#111111"
EE_CHECKS = (
    "ee_velocity",
    "ee_acceleration",
    "geometric_feasibility",
    "reachability",
    "grasp_hold",
    "grasp_cone",
    "collision",
)


@dataclass
class Line:
    label: str
    y: np.ndarray
    color: str
    width: float = 1.5
    dash: tuple[float, ...] | None = None
    kind: str = "data"  # "data" | "limit" | "over"


@dataclass
class Chart:
    key: str
    title: str
    t: np.ndarray
    lines: list[Line] = field(default_factory=list)
    violated: bool = False

    def over_count(self) -> int:
        return int(sum(np.isfinite(ln.y).sum() for ln in self.lines if ln.kind == "over"))


def _keep(n: int, important: np.ndarray, limit: int = MAX_PLOT_POINTS) -> np.ndarray:
    step = max(1, int(math.ceil(n / limit)))
    m = np.zeros(n, bool)
    m[::step] = True
    m[-1] = True
    m |= important
    return np.flatnonzero(m)


def _limit_chart(key, title, t, v, mask, limit, unit) -> Chart:
    """Per-axis values ``v`` (m, 3) and their norm against +-``limit`` (per axis), which applies
    inside ``mask`` only (uPlot bridges NaN gaps, so the values are drawn everywhere)."""
    v = np.asarray(v, float)
    over = mask & np.any(np.abs(v) > limit + 1e-6, axis=1)
    c = Chart(key, f"{title} [{unit}]", t)
    for i, a in enumerate("xyz"):
        c.lines.append(Line(f"{a}", v[:, i], AXIS_COLORS[i]))
    c.lines.append(
        Line(
            "|v|" if "velocity" in key else "|a|",
            np.linalg.norm(v, axis=1),
            NORM_COLOR,
            1.0,
            (4.0, 3.0),
        )
    )
    bad = bool(over.any())
    col = LIMIT_BAD if bad else LIMIT_OK
    c.lines.append(Line(f"+limit {limit:g}", np.full(len(t), limit), col, 1.5, (6.0, 4.0), "limit"))
    c.lines.append(Line("-limit", np.full(len(t), -limit), col, 1.5, (6.0, 4.0), "limit"))
    j = np.argmax(np.where(np.isfinite(v), np.abs(v), -1.0), axis=1)
    peak = np.where(
        over, v[np.arange(len(t)), j], np.nan
    )  # the worst axis of each sample over the limit
    c.lines.append(Line("over limit", peak, OVER, 0.0, None, "over"))
    c.violated = bad
    return c


def manipulation_windows(plan: Plan, t: np.ndarray) -> np.ndarray:
    m = np.zeros(len(t), bool)
    for mp in plan.manipulations:
        m |= (t >= mp.t_B - 1e-9) & (t <= mp.t_retracted + 1e-9)
    return m


def ee_in_task_frame(
    plan: Plan, t: np.ndarray, p_B: np.ndarray, p_E: np.ndarray, yaw_B: np.ndarray
) -> np.ndarray:
    """``R_z(psi)^T (p_E - p_B)`` [m]: ``psi`` is the task's yaw ``psi_O`` during each
    manipulation and the base's yaw elsewhere."""
    psi = np.asarray(yaw_B, float).copy()
    for mp in plan.manipulations:
        psi[(t >= mp.t_B - 1e-9) & (t <= mp.t_retracted + 1e-9)] = mp.yaw
    c, s = np.cos(psi), np.sin(psi)
    d = p_E - p_B
    return np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]])


def clearance(scene, points: np.ndarray) -> np.ndarray:
    """Distance [m] from each point to the nearest obstacle box (negative inside; inf with none)."""
    d = np.full(len(points), np.inf)
    for o in scene.obstacles:
        half = 0.5 * np.asarray(o.size, float)
        d = np.minimum(
            d, point_box_signed_distance(points, np.asarray(o.center, float), half, o.yaw)
        )
    return d


ChartBuilder = Callable[[Plan, np.ndarray, np.ndarray], Chart | None]
"""One chart of a plan from its sample times ``t`` [s] and the mask of the manipulation windows
(``manipulation_windows``); None when the plan has nothing for that chart."""


@dataclass(frozen=True)
class LimitPlot:
    """A ``_limit_chart`` of the samples' ``field`` against ``params.<limit>`` [``unit``]. An
    end-effector plot (``ee``) is drawn only with end-effector samples, and its limit applies
    while manipulating only."""

    key: str
    title: str
    field: str
    limit: str
    unit: str
    ee: bool = False

    def __call__(self, plan: Plan, t: np.ndarray, man: np.ndarray) -> Chart | None:
        s = plan.samples
        assert s is not None  # plot_specs draws only plans with samples
        if self.ee and s.ee_position is None:
            return None
        mask = man if self.ee else np.ones(len(t), bool)
        v = np.asarray(getattr(s, self.field))
        return _limit_chart(
            self.key, self.title, t, v, mask, getattr(plan.params, self.limit), self.unit
        )


def _workspace_chart(plan: Plan, t: np.ndarray, man: np.ndarray) -> Chart | None:
    """The end-effector relative to the base in the task's yaw frame (``ee_in_task_frame``)
    against ``w_min <= rel <= w_max`` [m], which applies during the manipulations."""
    s = plan.samples
    assert s is not None  # plot_specs draws only plans with samples
    if s.ee_position is None or plan.w_min is None or not plan.manipulations:
        return None
    rel = ee_in_task_frame(
        plan,
        t,
        np.asarray(s.base_position),
        np.asarray(s.ee_position),
        np.asarray(s.base_yaw),
    )
    c = Chart("workspace", "EE - base in the task's yaw frame vs w_min, w_max [m]", t)
    lo, hi = np.asarray(plan.w_min, float), np.asarray(plan.w_max, float)
    over = np.zeros(len(t), bool)
    for i, a in enumerate("xyz"):
        c.lines.append(Line(a, rel[:, i], AXIS_COLORS[i]))
    for i, a in enumerate("xyz"):  # the bounds apply during the manipulations
        bad_i = man & ((rel[:, i] < lo[i] - 1e-6) | (rel[:, i] > hi[i] + 1e-6))
        over |= bad_i
        col = LIMIT_BAD if bad_i.any() else AXIS_COLORS[i]
        c.lines.append(Line(f"w_min {a}", np.full(len(t), lo[i]), col, 1.0, (6.0, 4.0), "limit"))
        c.lines.append(Line(f"w_max {a}", np.full(len(t), hi[i]), col, 1.0, (6.0, 4.0), "limit"))
    worst = np.where(
        over,
        rel[np.arange(len(t)), np.argmax(np.maximum(lo - rel, rel - hi), axis=1)],
        np.nan,
    )
    c.lines.append(Line("outside", worst, OVER, 0.0, None, "over"))
    c.violated = bool(over.any())
    return c


def _clearance_chart(plan: Plan, t: np.ndarray, man: np.ndarray) -> Chart | None:
    """The clearance [m] of the base sphere (``clearance - r_S``) and of the end-effector to the
    nearest obstacle, against zero; None in a scene without obstacles."""
    s = plan.samples
    assert s is not None  # plot_specs draws only plans with samples
    if not plan.scene.obstacles:
        return None
    has_ee = s.ee_position is not None
    c = Chart("clearance", "Clearance to the nearest obstacle [m]", t)
    base = clearance(plan.scene, np.asarray(s.base_position)) - plan.params.r_S
    c.lines.append(Line("base sphere (r_S)", base, AXIS_COLORS[2]))
    if has_ee:
        ee = np.asarray(s.ee_position)
        fin = np.all(np.isfinite(ee), axis=1)
        e = np.full(len(t), np.nan)
        e[fin] = clearance(plan.scene, ee[fin])
        c.lines.append(Line("end-effector", e, AXIS_COLORS[0]))
    # in contact: the base sphere anywhere, the end-effector while manipulating (as the verifier)
    lows = np.vstack([c.lines[0].y] + ([np.where(man, c.lines[1].y, np.inf)] if has_ee else []))
    low = np.min(np.where(np.isfinite(lows), lows, np.inf), axis=0)
    over = low < -1e-6
    c.violated = bool(over.any())
    zero_color = LIMIT_BAD if c.violated else LIMIT_OK
    c.lines.append(Line("zero", np.zeros(len(t)), zero_color, 1.5, (6.0, 4.0), "limit"))
    c.lines.append(Line("in contact", np.where(over, low, np.nan), OVER, 0.0, None, "over"))
    return c


CHARTS: tuple[ChartBuilder, ...] = (
    LimitPlot("base_velocity", "Base velocity", "base_velocity", "base_v_max", "m/s"),
    LimitPlot("base_acceleration", "Base acceleration", "base_acceleration", "base_a_max", "m/s^2"),
    LimitPlot(
        "ee_velocity",
        "EE velocity (limit while manipulating)",
        "ee_velocity",
        "ee_v_max",
        "m/s",
        ee=True,
    ),
    LimitPlot(
        "ee_acceleration",
        "EE acceleration (limit while manipulating)",
        "ee_acceleration",
        "ee_a_max",
        "m/s^2",
        ee=True,
    ),
    _workspace_chart,
    _clearance_chart,
)
"""The charts ``plot_specs`` draws, in order."""


def plot_specs(plan: Plan) -> list[Chart]:
    """The charts of ``plan`` (none without samples): each of ``CHARTS`` the plan has data for."""
    s = plan.samples
    if s is None or len(s.t) < 2:
        return []
    t = np.asarray(s.t, float)
    man = manipulation_windows(plan, t)
    return [c for build in CHARTS if (c := build(plan, t, man)) is not None]


def uplot_args(chart: Chart, t_cursor: float | None) -> dict:
    """``server.gui.add_uplot`` keyword arguments of ``chart`` with the cursor at ``t_cursor``."""
    t = chart.t
    important = np.zeros(len(t), bool)
    for ln in chart.lines:
        if ln.kind == "over":
            important |= np.isfinite(ln.y)
    idx = _keep(len(t), important)
    x = t[idx]
    ys = [ln.y[idx] for ln in chart.lines]
    finite = np.concatenate([y[np.isfinite(y)] for y in ys] + [np.zeros(1)])
    lo, hi = float(finite.min()), float(finite.max())
    pad = 0.05 * max(hi - lo, 1e-3)
    lo, hi = lo - pad, hi + pad
    cur = np.full(len(x), np.nan)
    if t_cursor is not None and len(x):
        tc = float(np.clip(t_cursor, x[0], x[-1]))
        k = int(np.searchsorted(x, tc, side="right"))
        x = np.concatenate([x[:k], [tc, tc], x[k:]])
        ys = [np.concatenate([y[:k], [_interp(x, y, k, tc)] * 2, y[k:]]) for y in ys]
        cur = np.concatenate([cur[:k], [lo, hi], cur[k:]])
    series: list[dict[str, Any]] = [{"label": "t [s]"}]
    for ln in chart.lines:
        sd: dict = {"label": ln.label, "stroke": ln.color, "width": ln.width}
        if ln.dash:
            sd["dash"] = ln.dash
        if ln.kind == "over":
            sd["points"] = {"show": True, "size": 7.0, "fill": OVER, "stroke": OVER}
        series.append(sd)
    series.append({"label": "now", "stroke": CURSOR, "width": 1.5})
    data = tuple(np.asarray(a, float) for a in [x, *ys, cur])
    return {
        "data": data,
        "series": tuple(series),
        "title": chart.title + ("  (VIOLATED)" if chart.violated else ""),
        # both ranges explicit: a chart the page keeps across plans must not keep the x range
        # of an earlier plan (seen after an Open and its undo: the old duration, the cursor off)
        "scales": {
            "x": {"time": False, "auto": False, "range": (float(t[0]), float(t[-1]))},
            "y": {"auto": False, "range": (lo, hi)},
        },
    }


def _interp(x: np.ndarray, y: np.ndarray, k: int, tc: float) -> float:
    """``y`` at ``tc`` between samples ``k-1`` and ``k`` of ``x`` (before the insertion)."""
    if k <= 0:
        return float(y[0])
    if k >= len(y):
        return float(y[-1])
    a, b = y[k - 1], y[k]
    if not (np.isfinite(a) and np.isfinite(b)):
        return float("nan")
    x0, x1 = x[k - 1], x[k + 2]  # x already holds the two inserted copies at k, k+1
    w = 0.0 if x1 <= x0 else (tc - x0) / (x1 - x0)
    return float(a + w * (b - a))


def violation_points(plan: Plan) -> list[tuple[str, np.ndarray, float]]:
    """``(check name, position [m], t [s])`` of every failed verifier check with a time: on the
    end-effector trajectory for the arm's checks, on the base trajectory for the others."""
    v: dict[str, Any] = plan.verification or {}
    s = plan.samples
    if s is None or len(s.t) == 0:
        return []
    t = np.asarray(s.t, float)
    out = []
    for name, c in (v.get("checks") or {}).items():
        if c.get("ok", True) or c.get("at_t") is None:
            continue
        k = int(np.clip(np.searchsorted(t, float(c["at_t"])), 0, len(t) - 1))
        p = None
        if name in EE_CHECKS and s.ee_position is not None:
            q = np.asarray(s.ee_position[k], float)
            if np.all(np.isfinite(q)):
                p = q
        if p is None:
            p = np.asarray(s.base_position[k], float)
        out.append((name, p, float(c["at_t"])))
    return out
