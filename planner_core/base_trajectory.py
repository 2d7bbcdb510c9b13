"""Base trajectory (paper Sec. IV, after Gao et al. 2018): a piecewise Bezier in the corridor, as QPs.

The whole task is flown as *legs* between rests: start -> the base position of task 0 -> ... -> end.
The base is at rest at ``p_Bf`` during each grip, so consecutive legs share nothing but a point at
rest and each leg is its own (smaller) QP. A leg is a chain of cells, one Bezier segment each:

    [departure tube]  moving cell ... moving cell  [approach tube]

The approach tube (``approach.py``) is the straight way from the task's hover point to the base
grasp position, flown over ``[t_B, t_G]`` while the arm reaches and lasting at least a reach time;
it ends at rest; the base then hovers for ``t_grip`` and flies out along the departure tube while
the arm retracts. Moving cells are the corridor polyhedra of the A* path.

QP of one leg, variables the control points ``c_{k,i}`` [m] of every segment ``k``:

    min  sum_k  int_0^{s_k} ||d^3 p_k / dt^3||^2 dt            (exact, ``bezier.cost_hessian``)
    s.t. A_k c_{k,i} <= b_k                     every control point in its cell (convex hull)
         |D1 c_k / s_k|   <= v_max  per axis    velocity control points
         |D2 c_k / s_k^2| <= a_max  per axis    acceleration control points
         p, v, a continuous at every joint; rest (v = a = 0) at both ends of the leg;
         the approach tube starts at the hover point, the departure tube ends at its point.

Durations come from a trapezoidal profile along the path at ``time_alloc_fraction`` of the limits;
when a QP is infeasible the moving durations grow by ``time_growth`` and it is solved again, at most
``time_retries`` times; then the failure names the constraint family that makes it infeasible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from . import bezier
from .errors import PlanningError
from .limits import MAX_PLAN_DURATION, MAX_PLAN_SAMPLES
from .params import Params
from .qp import QPResult, solve_qp
from .trajectory import PiecewiseBezier


@dataclass(frozen=True)
class Cell:
    """One segment's safe set ``A p <= b`` and what it is for."""

    A: np.ndarray
    b: np.ndarray
    kind: str  # "moving" or "manipulation"
    task: int | None = None  # the task index of a manipulation cell


@dataclass(frozen=True)
class Leg:
    """From ``p_start`` at rest to ``p_end`` at rest through ``cells``.

    ``path`` is the polyline the moving cells were built around (one moving cell per path
    segment); it drives the time allocation.
    """

    p_start: np.ndarray
    p_end: np.ndarray
    cells: tuple[Cell, ...]
    path: np.ndarray
    fixed_durations: dict[int, float] = field(default_factory=dict)
    """Cell index -> duration that the retries never change."""
    min_durations: dict[int, float] = field(default_factory=dict)
    """Cell index -> shortest duration [s] (the approach and departure tubes last at least a reach)."""
    via: dict[int, np.ndarray] = field(default_factory=dict)
    """Cell index -> the point [m] its segment starts at (a task's hover point begins its tube)."""


@dataclass(frozen=True)
class LegSolution:
    curve: PiecewiseBezier
    cells: tuple[Cell, ...]
    retries: int
    qp_iterations: int
    qp_ms: float


def trapezoid_time(distance: np.ndarray, v: float, a: float) -> np.ndarray:
    """Time [s] to cover ``distance`` [m] from rest under a trapezoidal speed profile that ends at
    rest at the total length (vectorised over cumulative distances)."""
    distance = np.asarray(distance, float)
    total = float(distance[-1]) if distance.size else 0.0
    d_acc = v * v / (2 * a)
    if total < 2 * d_acc:  # triangle profile
        v_peak = math.sqrt(a * total) if total > 0 else 0.0
        d_acc = total / 2
    else:
        v_peak = v
    t_acc = v_peak / a if a > 0 else 0.0
    t_cruise = (total - 2 * d_acc) / v_peak if v_peak > 0 else 0.0
    out = np.empty_like(distance)
    for i, d in enumerate(distance):
        if d <= d_acc:
            out[i] = math.sqrt(2 * d / a) if d > 0 else 0.0
        elif d <= total - d_acc:
            out[i] = t_acc + (d - d_acc) / v_peak
        else:
            rem = max(total - d, 0.0)
            out[i] = 2 * t_acc + t_cruise - math.sqrt(2 * rem / a)
    return out


def allocate_durations(path: np.ndarray, params: Params, min_duration: float = 0.3) -> np.ndarray:
    """Durations [s] of the path's segments from one rest-to-rest trapezoid over the whole polyline.

    Speed and acceleration are ``time_alloc_fraction`` of the per-axis limits: the limit along a
    diagonal is larger than per axis, so the fraction keeps every axis inside its box too.
    """
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    f = params.time_alloc_fraction
    t = trapezoid_time(cum, f * params.base_v_max, f * params.base_a_max)
    return np.maximum(np.diff(t), min_duration)


class _LegQP:
    """The sparse QP of one leg for given durations; rows grouped by constraint family."""

    def __init__(self, leg: Leg, durations: np.ndarray, params: Params):
        n = params.base_degree
        n1 = n + 1
        K = len(leg.cells)
        self.n, self.K = n, K
        self.solver = params.base_qp_solver
        nv = K * 3 * n1
        D1 = bezier.derivative_matrix(n, 1)
        D2 = bezier.derivative_matrix(n, 2)

        def var(k, ax):
            return (k * 3 + ax) * n1 + np.arange(n1)

        # Cost: jerk Hessian per segment and axis; P is 2x the quadratic form (OSQP's 1/2).
        P = np.zeros((nv, nv))
        for k in range(K):
            H = 2.0 * bezier.cost_hessian(n, 3, float(durations[k]))
            for ax in range(3):
                i = (k * 3 + ax) * n1
                P[i:i + n1, i:i + n1] = H
        self.P = sp.csc_matrix(P)
        self.q = np.zeros(nv)

        # Per segment, one block of inequality rows (variables ordered axis-major, then control
        # point): every control point in its cell, kron(A_k, I); velocity and acceleration control
        # points per axis, kron(I_3, D/s^r). Assembled dense (a few hundred thousand entries) and
        # converted once: many small scipy.sparse blocks cost more than the solve.
        I3, In = np.eye(3), np.eye(n1)
        lo, hi, fam = [], [], []
        n_rows = sum(len(c.b) * n1 + 3 * n + 3 * (n - 1) for c in leg.cells)
        ineq = np.zeros((n_rows, nv))
        r = 0
        for k, cell in enumerate(leg.cells):
            s = float(durations[k])
            m = len(cell.b)
            cols = slice(k * 3 * n1, (k + 1) * 3 * n1)
            blk = np.vstack([np.kron(cell.A, In), np.kron(I3, D1 / s), np.kron(I3, D2 / s**2)])
            ineq[r:r + len(blk), cols] = blk
            r += len(blk)
            lo += [np.full(m * n1, -np.inf), np.full(3 * n, -params.base_v_max), np.full(3 * (n - 1), -params.base_a_max)]
            hi += [np.repeat(cell.b, n1), np.full(3 * n, params.base_v_max), np.full(3 * (n - 1), params.base_a_max)]
            fam += [{"moving": "corridor", "approach": "approach"}.get(cell.kind, "manipulation")] * (m * n1) + ["velocity"] * (3 * n) \
                + ["acceleration"] * (3 * (n - 1))

        # Equalities: rest at both ends with positions given; p, v, a continuous at each joint.
        eq = np.zeros((9 * (K - 1) + 18 + 3 * len(leg.via), nv))
        rhs = np.zeros(len(eq))
        efam: list[str] = []
        r = 0
        s0, sK = float(durations[0]), float(durations[-1])
        for ax in range(3):
            for k, coefs, val in ((0, (np.eye(n1)[0], D1[0] / s0, D2[0] / s0**2), leg.p_start[ax]),
                                  (K - 1, (np.eye(n1)[-1], D1[-1] / sK, D2[-1] / sK**2), leg.p_end[ax])):
                for i, c in enumerate(coefs):
                    eq[r, var(k, ax)] = c
                    rhs[r] = val if i == 0 else 0.0
                    efam.append("endpoints")
                    r += 1
        for k, point in leg.via.items():
            for ax in range(3):
                eq[r, var(k, ax)[0]] = 1.0
                rhs[r] = float(point[ax])
                efam.append("endpoints")
                r += 1
        for k in range(K - 1):
            sa, sb = float(durations[k]), float(durations[k + 1])
            for ax in range(3):
                a, b = var(k, ax), var(k + 1, ax)
                for left, right in ((np.eye(n1)[-1], np.eye(n1)[0]), (D1[-1] / sa, D1[0] / sb),
                                    (D2[-1] / sa**2, D2[0] / sb**2)):
                    eq[r, a] = left
                    eq[r, b] = -right
                    efam.append("continuity")
                    r += 1
        self.A = sp.csc_matrix(np.vstack([ineq, eq[:r]]))
        self.l = np.concatenate(lo + [rhs[:r]])
        self.u = np.concatenate(hi + [rhs[:r]])
        self.family = np.array(fam + efam)

    def solve(self, relax: str | None = None) -> QPResult:
        l, u = self.l.copy(), self.u.copy()
        if relax is not None:
            m = self.family == relax
            l[m], u[m] = -np.inf, np.inf
        return solve_qp(self.P, self.q, self.A, l, u, solver=self.solver)

    def curve(self, x: np.ndarray, t0: float, durations: np.ndarray) -> PiecewiseBezier:
        ctrl = x.reshape(self.K, 3, self.n + 1).transpose(0, 2, 1)
        return PiecewiseBezier(t0 + np.concatenate([[0.0], np.cumsum(durations)]), ctrl)


def solve_leg(leg: Leg, params: Params, t0: float, leg_name: str) -> LegSolution:
    """Solve one leg, lengthening the moving durations after an infeasible QP."""
    moving = allocate_durations(leg.path, params) if len(leg.path) > 1 else np.zeros(0)
    durations = np.empty(len(leg.cells))
    mi = 0
    for i in range(len(leg.cells)):
        if i in leg.fixed_durations:
            durations[i] = leg.fixed_durations[i]
        else:
            durations[i] = max(moving[mi] if mi < len(moving) else 1.0, leg.min_durations.get(i, 0.0))
            mi += 1
    variable = np.array([i not in leg.fixed_durations for i in range(len(leg.cells))])
    iters, ms = 0, 0.0
    qp = None
    for attempt in range(params.time_retries + 1):
        _check_duration(t0 + float(durations.sum()), params, leg_name)
        qp = _LegQP(leg, durations, params)
        res = qp.solve()
        iters += res.iterations
        ms += res.solve_ms
        if res.ok:
            return LegSolution(qp.curve(res.x, t0, durations), leg.cells, attempt, iters, ms)
        durations = np.where(variable, durations * params.time_growth, durations)
    # Which family makes it infeasible: the first whose removal lets the QP solve.
    culprit = None
    for family in ("approach", "manipulation", "corridor", "acceleration", "velocity"):
        if np.any(qp.family == family) and qp.solve(relax=family).ok:
            culprit = family
            break
    what = {
        "manipulation": "the manipulation polyhedron (the base cannot come to rest at the grasp position "
                        "inside the workspace box in the reach time)",
        "approach": "the straight approach or departure tube of a task (the base cannot fly it from the "
                    "corridor in the time allocated)",
        "corridor": "the corridor polyhedra (too thin an overlap or too little room)",
        "acceleration": "the acceleration limits",
        "velocity": "the velocity limits",
    }.get(culprit, "the combination of corridor, limits and endpoints")
    raise PlanningError("base_trajectory",
                        f"no feasible base trajectory for {leg_name} after {params.time_retries} longer "
                        f"time allocations; infeasible because of {what}",
                        details={"family": culprit or "combined"})


def _check_duration(t_end: float, params: Params, leg_name: str) -> None:
    """Refuse a plan longer than ``limits.MAX_PLAN_DURATION`` or ``limits.MAX_PLAN_SAMPLES``
    samples (the scene's loader refuses what even a straight flight makes too long)."""
    longest = min(MAX_PLAN_DURATION, MAX_PLAN_SAMPLES * params.sample_dt)
    if not t_end <= longest:
        raise PlanningError("base_trajectory",
                            f"the plan would last {t_end:,.0f} s by the end of {leg_name}, beyond the limit of "
                            f"{longest:,.0f} s ({MAX_PLAN_DURATION:,.0f} s and {MAX_PLAN_SAMPLES:,} samples of "
                            f"{params.sample_dt:g} s, docs/scene-format.md)", details={"duration_s": t_end})


def smoothstep5(x: np.ndarray) -> np.ndarray:
    """Quintic 0 -> 1 with zero first and second derivatives at both ends."""
    x = np.clip(x, 0.0, 1.0)
    return x**3 * (10 - 15 * x + 6 * x**2)


@dataclass(frozen=True)
class YawProfile:
    """Piecewise yaw: constant pieces joined by quintic transitions; ``(t0, t1, psi0, psi1)`` rows."""

    pieces: np.ndarray  # (m, 4)

    def __call__(self, t, order: int = 0) -> np.ndarray:
        """Yaw [rad] (``order`` 0) or its first or second time derivative at ``t``."""
        t = np.atleast_1d(np.asarray(t, float))
        out = np.full(t.shape, self.pieces[0, 2] if order == 0 else 0.0)
        for t0, t1, p0, p1 in self.pieces:
            m = t >= t0
            if t1 <= t0:
                out[m] = p1 if order == 0 else 0.0
                continue
            d = t1 - t0
            x = np.clip((t[m] - t0) / d, 0.0, 1.0)
            if order == 0:
                out[m] = p0 + (p1 - p0) * smoothstep5(x)
            elif order == 1:
                out[m] = (p1 - p0) * 30 * x**2 * (1 - x) ** 2 / d
            else:
                out[m] = (p1 - p0) * 60 * x * (1 - x) * (1 - 2 * x) / d**2
        return out
