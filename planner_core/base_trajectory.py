"""Base trajectory (paper Sec. IV, after Gao et al. 2018): a piecewise Bezier in the corridor, as
QPs, timed as fast as its limits allow.

The whole task is flown as *legs* between rests: start -> the base position of task 0 -> ... ->
end.
The base is at rest at ``p_Bf`` during each grip, so consecutive legs share nothing but a point at
rest and each leg is its own (smaller) QP. A leg is a chain of cells, one or more Bezier segments
each:

    [departure tube]  moving cell ... moving cell  [approach tube]

The approach tube (``approach.py``) is the straight way from the task's hover point to the base
grasp position, flown in one segment over ``[t_B, t_G]`` while the arm reaches and lasting at least
a reach time; it ends at rest; the base then hovers for ``t_grip`` and flies out along the
departure tube while the arm retracts. Moving cells are the corridor polyhedra of the A* path; a
moving cell holds several segments where the flight accelerates, cruises and brakes in it.

QP of one leg for given durations ``s_k``, variables the control points ``c_{k,i}`` [m]:

    min  sum_k  int_0^{s_k} ||d^3 p_k / dt^3||^2 dt            (exact, ``bezier.cost_hessian``)
    s.t. A_k c_{k,i} <= b_k                     every control point in its cell (convex hull)
         |H_v D1 c_k / s_k|   <= v_k  per axis  velocity: control points of the derivative curve
         |H_a D2 c_k / s_k^2| <= a_k  per axis  acceleration   split into ``LIMIT_PIECES`` pieces
         p, v, a continuous at every joint; rest (v = a = 0) at both ends of the leg;
         the approach tube starts at the hover point, the departure tube ends at its point.

``H_v``, ``H_a`` map a derivative curve's control points to those of its ``LIMIT_PIECES`` de
Casteljau pieces: still a sufficient bound on the true curve (each piece lies in the hull of its
control points), but much closer to it than the curve's own control points, so the flight can use
nearly all of each limit. ``v_k = speed_fraction * base_v_max``; ``a_k`` likewise, and in a tube,
where the arm works, also at most ``a_tilt`` (``tilt_limited_acceleration``) so that the attitude
stays within the tilt the revised workspace was verified for, and both at most ``TUBE_EE_SHARE``
of the end-effector's limits (the EE moves with the base there).

Timing (``solve_leg``): the durations start from the time-optimal speed profile along the path
(``speed_profile``: bang-coast-bang at the limits, per axis, so faster along diagonals, slower
where the path turns) and are scaled by one factor ``alpha`` per leg. Scaling every duration by
``alpha`` only scales the limit rows' bounds (by ``alpha``, ``alpha^2``), so the QP is built once
(in reduced form, ``base_qp``) and solved for each scaling: first at the probe
(``probe_scaling``, the result whenever the bracket ``[1, FIRST_SCALING]`` is feasible
throughout: one solve on most legs), else grown until
feasible (at most ``time_retries`` times), then bisected to within ``TIME_TOLERANCE`` of the
shortest feasible scaling; after each
feasible solve, the same control points are flown as fast as their limit rows allow (exact, free).
A moving path segment is split at the profile's accelerate/cruise/brake changes and into pieces
of at most ``MAX_PIECE_S``, so a long stretch gets a cruise. When no scaling is feasible, the
failure names the constraint family that makes it infeasible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import bezier
from .base_qp import Chain, ReducedLegQP
from .errors import PlanningError
from .limits import MAX_PLAN_DURATION, MAX_PLAN_SAMPLES
from .params import Params
from .qp import ClarabelQP, QPResult, solve_qp
from .qp_reduced import ReducedQP
from .trajectory import PiecewiseBezier

if TYPE_CHECKING:  # the full problem only, imported there
    import scipy.sparse as sp

LIMIT_PIECES = 2
"""De Casteljau pieces whose control points bound each derivative curve (1: the curve's own)."""
TIME_TOLERANCE = 1.03
"""The bisection of a leg's time scaling stops when the feasible and the infeasible scaling are
within this ratio: the flight is at most 3 % slower than the shortest feasible one of its shape."""
MAX_PIECE_S = 4.0
"""Longest segment [s] of a moving cell: longer stretches are split so the QP can cruise."""
TUBE_EE_SHARE = 0.7
"""Share of the end-effector's velocity and acceleration limits the base may use in a tube: the EE
moves with the base there, and the other share is left to the arm's own reach relative to it."""
FIRST_SCALING = 1.1
"""The bracket the search starts from, ``[1, FIRST_SCALING]``: the profile itself (1) is the
time-optimal bound of a straight leg, which no smooth curve flies, so it is taken as infeasible
without a solve. The first solve is at the scaling the bisection of that bracket ends on when
every solve in it is feasible (``probe_scaling``): on most legs it is, and that one solve is the
search."""
STEP_AFTER_PROBE = 1.1
"""When the probe is infeasible the next two tries are each this many times the last, then each
grows by ``time_growth`` (the hard legs of the paper scenes need 1.06 to 1.15 times the profile:
a small step leaves a small bracket to bisect)."""
MIN_PIECE_S = 0.3
"""Shortest piece [s] a moving cell is cut into at a change of the speed profile."""
MIN_SEGMENT_S = 0.05
"""Shortest segment duration [s] the profile allocates (a degenerate path segment)."""


@dataclass(frozen=True)
class Cell:
    """One segment's safe set ``A p <= b`` and what it is for."""

    A: NDArray[np.float64]
    b: NDArray[np.float64]
    kind: str  # "moving", "approach" or "manipulation"
    task: int | None = None  # the task index of a manipulation or approach cell


@dataclass(frozen=True)
class Leg:
    """From ``p_start`` at rest to ``p_end`` at rest through ``cells``.

    ``path`` is the polyline the cells were built around (one cell per path segment); it drives
    the time allocation.
    """

    p_start: NDArray[np.float64]
    p_end: NDArray[np.float64]
    cells: tuple[Cell, ...]
    path: NDArray[np.float64]
    fixed_durations: dict[int, float] = field(default_factory=dict)
    """Cell index -> duration that the search never changes (one segment)."""
    min_durations: dict[int, float] = field(default_factory=dict)
    """Cell index -> shortest duration [s] (the approach and departure tubes last at least a
    reach)."""
    via: dict[int, NDArray[np.float64]] = field(default_factory=dict)
    """Cell index -> the point [m] its first segment starts at (a task's hover point begins its
    tube)."""


@dataclass(frozen=True)
class LegSolution:
    curve: PiecewiseBezier
    cells: tuple[Cell, ...]
    """The cell of each segment of ``curve`` (a moving cell may hold several)."""
    cell_of_segment: tuple[int, ...]
    """Index into the leg's cells of each segment."""
    retries: int
    """QP solves it took beyond the first."""
    qp_iterations: int
    qp_ms: float
    scaling: float
    """The time scaling ``alpha`` flown (1: the time-optimal profile of the path itself)."""
    longest_tried: float = 0.0
    """The longest leg duration [s] any solve tried: a leg started later must still pass the plan's
    length limit with it (``check_duration``) to fly the same solution."""


@dataclass(frozen=True)
class SpeedProfile:
    """The time-optimal speed along a polyline under per-segment speed caps and accelerations
    (bang-coast-bang between vertex speeds): ``t`` [s] at each vertex, ``w`` [m/s] the speed there,
    ``ramp_end`` / ``brake_start`` [s] each segment's change from accelerating to cruising and from
    cruising to braking (relative to its start)."""

    t: NDArray[np.float64]
    w: NDArray[np.float64]
    ramp_end: NDArray[np.float64]
    brake_start: NDArray[np.float64]


def speed_profile(path: ArrayLike, v: ArrayLike, a: ArrayLike, corner: bool = True) -> SpeedProfile:
    """Fastest rest-to-rest traversal of ``path`` (m+1, 3) [m] when segment ``j`` may be flown at
    speed ``v[j]`` [m/s] and accelerate at ``a[j]`` [m/s^2] (``axis_limits`` turns per-axis limits
    into these). Vertex speeds are capped by both neighbours' ``v`` and, where the path turns by
    ``theta``, by ``(1 + cos theta) / 2`` of it (``corner``): the curve must turn there within the
    corridor. A forward and a backward pass then make every change of speed reachable:
    ``w_{j+1}^2 <= w_j^2 + 2 a_j L_j`` and the same backwards.

    For one straight segment this is the bound of ``quality.rest_to_rest_bound``."""
    path = np.asarray(path, float)
    d = np.diff(path, axis=0)
    L = np.linalg.norm(d, axis=1)
    m = len(L)
    v, a = np.broadcast_to(np.asarray(v, float), (m,)), np.broadcast_to(np.asarray(a, float), (m,))
    w = np.zeros(m + 1)
    for j in range(1, m):
        cap = min(v[j - 1], v[j])
        if corner and L[j - 1] > 1e-9 and L[j] > 1e-9:
            cos = float(d[j - 1] @ d[j]) / (L[j - 1] * L[j])
            cap *= max(0.25, 0.5 * (1.0 + cos))
        w[j] = cap
    for j in range(m):  # forward: what the acceleration allows
        w[j + 1] = min(w[j + 1], math.sqrt(w[j] ** 2 + 2.0 * a[j] * L[j]))
    for j in range(m - 1, -1, -1):  # backward: what the braking allows
        w[j] = min(w[j], math.sqrt(w[j + 1] ** 2 + 2.0 * a[j] * L[j]))
    dur, ramp, brake = np.zeros(m), np.zeros(m), np.zeros(m)
    for j in range(m):
        wa, wb = w[j], w[j + 1]
        peak = min(v[j], math.sqrt(max(a[j] * L[j] + 0.5 * (wa * wa + wb * wb), 0.0)))
        t_up, t_down = max(peak - wa, 0.0) / a[j], max(peak - wb, 0.0) / a[j]
        cruise = L[j] - (peak * peak - wa * wa) / (2 * a[j]) - (peak * peak - wb * wb) / (2 * a[j])
        dur[j] = t_up + t_down + (max(cruise, 0.0) / peak if peak > 0 else 0.0)
        ramp[j], brake[j] = t_up, dur[j] - t_down
    return SpeedProfile(np.concatenate([[0.0], np.cumsum(dur)]), w, ramp, brake)


def axis_limits(
    path: ArrayLike, v: ArrayLike, a: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-segment speed and acceleration [m/s, m/s^2] along ``path`` that keep every axis within
    the per-axis limits ``v``, ``a``: along a unit direction ``u`` the box allows ``v / max|u_i|``
    (up to sqrt 3 times more along a diagonal)."""
    d = np.diff(np.asarray(path, float), axis=0)
    n = np.linalg.norm(d, axis=1)
    m = np.where(n > 1e-9, np.abs(d).max(axis=1) / np.maximum(n, 1e-12), 1.0)
    m = np.maximum(m, 1.0 / math.sqrt(3.0))
    return np.asarray(v, float) / m, np.asarray(a, float) / m


def tilt_limited_acceleration(params: Params) -> float:
    """Per-axis acceleration [m/s^2] that keeps the flatness attitude within ``tilt_max``:
    ``tan(tilt) = |a_xy| / (g + a_z) <= sqrt 2 a / (g - a)``, so
    ``a = g tan(theta) / (sqrt 2 + tan(theta))``."""
    tan = math.tan(params.tilt_max)
    return params.gravity * tan / (math.sqrt(2.0) + tan)


def _var(n1: int, k: int, ax: int) -> NDArray[np.int_]:
    """Columns of segment ``k``'s control points along axis ``ax`` (variables ordered segment, then
    axis, then control point; ``n1 = n + 1`` points per axis)."""
    return (k * 3 + ax) * n1 + np.arange(n1)


def _jerk_cost(n: int, durations: NDArray[np.float64]) -> NDArray[np.float64]:
    """Dense cost matrix: per segment and axis the exact jerk Hessian over ``s_k`` [s]
    (``bezier.cost_hessian``), twice the quadratic form (the solvers minimise ``x^T P x / 2``)."""
    n1, K = n + 1, len(durations)
    P = np.zeros((K * 3 * n1, K * 3 * n1))
    for k in range(K):
        H = 2.0 * bezier.cost_hessian(n, 3, float(durations[k]))
        for ax in range(3):
            i = (k * 3 + ax) * n1
            P[i : i + n1, i : i + n1] = H
    return P


def _cell_family(cell: Cell) -> str:
    """The constraint family of a cell's containment rows."""
    return {"moving": "corridor", "approach": "approach"}.get(cell.kind, "manipulation")


def _inequalities(
    n: int,
    cells: Sequence[Cell],
    durations: NDArray[np.float64],
    v_lim: NDArray[np.float64],
    a_lim: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], list[str]]:
    """Rows ``lo <= G x <= hi`` and their families, one block per segment ``k`` (variables ordered
    axis-major, then control point): containment ``A_k c_{k,i} <= b_k`` as ``kron(A_k, I)``, then
    the velocity and acceleration pieces per axis, ``|H_v D1 c / s_k| <= v_k`` and
    ``|H_a D2 c / s_k^2| <= a_k`` as ``kron(I_3, H D / s_k^r)``. Assembled dense (a few hundred
    thousand entries) and converted once: many small scipy.sparse blocks cost more than the
    solve."""
    n1 = n + 1
    V = bezier.hull_matrix(n - 1, LIMIT_PIECES) @ bezier.derivative_matrix(n, 1)
    Acc = bezier.hull_matrix(n - 2, LIMIT_PIECES) @ bezier.derivative_matrix(n, 2)
    I3, In = np.eye(3), np.eye(n1)
    G = np.zeros((sum(len(c.b) * n1 + 3 * (len(V) + len(Acc)) for c in cells), len(cells) * 3 * n1))
    lo: list[NDArray[np.float64]] = []
    hi: list[NDArray[np.float64]] = []
    fam: list[str] = []
    r = 0
    for k, cell in enumerate(cells):
        s = float(durations[k])
        blk = np.vstack([np.kron(cell.A, In), np.kron(I3, V / s), np.kron(I3, Acc / s**2)])
        G[r : r + len(blk), k * 3 * n1 : (k + 1) * 3 * n1] = blk
        r += len(blk)
        n_cell, n_v, n_a = len(cell.b) * n1, 3 * len(V), 3 * len(Acc)
        lo += [np.full(n_cell, -np.inf), np.full(n_v, -v_lim[k]), np.full(n_a, -a_lim[k])]
        hi += [np.repeat(cell.b, n1), np.full(n_v, v_lim[k]), np.full(n_a, a_lim[k])]
        fam += [_cell_family(cell)] * n_cell + ["velocity"] * n_v + ["acceleration"] * n_a
    return G, np.concatenate(lo), np.concatenate(hi), fam


@dataclass
class _Equalities:
    """Equality rows ``E x = rhs`` filled one at a time, each tagged with its family."""

    E: NDArray[np.float64]
    rhs: NDArray[np.float64]
    family: list[str] = field(default_factory=list)
    r: int = 0

    def add(
        self,
        terms: Sequence[tuple[NDArray[np.int_] | int, NDArray[np.float64] | float]],
        value: float,
        family: str,
    ) -> None:
        """Row ``sum_j coefs_j . x[cols_j] = value`` for the ``(cols, coefs)`` of ``terms``."""
        for cols, coefs in terms:
            self.E[self.r, cols] = coefs
        self.rhs[self.r] = value
        self.family.append(family)
        self.r += 1


def _equalities(
    n: int,
    p_start: NDArray[np.float64],
    p_end: NDArray[np.float64],
    durations: NDArray[np.float64],
    via: dict[int, NDArray[np.float64]],
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[str]]:
    """Rows ``E x = rhs`` and their families: rest at both ends with the positions given and each
    via point ("endpoints"), then ``p``, ``v``, ``a`` continuous at every joint ("continuity")."""
    K = len(durations)
    n_rows = 9 * (K - 1) + 18 + 3 * len(via)
    rows = _Equalities(np.zeros((n_rows, K * 3 * (n + 1))), np.zeros(n_rows))
    _rest_rows(rows, n, p_start, p_end, durations)
    for k, point in via.items():
        for ax in range(3):
            rows.add([(_var(n + 1, k, ax)[0], 1.0)], float(point[ax]), "endpoints")
    _continuity_rows(rows, n, durations)
    return rows.E[: rows.r], rows.rhs[: rows.r], rows.family


def _rest_rows(
    rows: _Equalities,
    n: int,
    p_start: NDArray[np.float64],
    p_end: NDArray[np.float64],
    durations: NDArray[np.float64],
) -> None:
    """Per axis: ``p = p_start``, ``v = a = 0`` at the leg's start, then likewise at its end."""
    n1, K = n + 1, len(durations)
    D1, D2 = bezier.derivative_matrix(n, 1), bezier.derivative_matrix(n, 2)
    s0, sK = float(durations[0]), float(durations[-1])
    for ax in range(3):
        for k, coefs, val in (
            (0, (np.eye(n1)[0], D1[0] / s0, D2[0] / s0**2), p_start[ax]),
            (K - 1, (np.eye(n1)[-1], D1[-1] / sK, D2[-1] / sK**2), p_end[ax]),
        ):
            for i, c in enumerate(coefs):
                rows.add([(_var(n1, k, ax), c)], val if i == 0 else 0.0, "endpoints")


def _continuity_rows(rows: _Equalities, n: int, durations: NDArray[np.float64]) -> None:
    """Per joint and axis: position, velocity and acceleration of segment ``k`` at its end equal
    those of segment ``k + 1`` at its start (each derivative over its own duration)."""
    n1 = n + 1
    D1, D2 = bezier.derivative_matrix(n, 1), bezier.derivative_matrix(n, 2)
    for k in range(len(durations) - 1):
        sa, sb = float(durations[k]), float(durations[k + 1])
        for ax in range(3):
            a, b = _var(n1, k, ax), _var(n1, k + 1, ax)
            for left, right in (
                (np.eye(n1)[-1], np.eye(n1)[0]),
                (D1[-1] / sa, D1[0] / sb),
                (D2[-1] / sa**2, D2[0] / sb**2),
            ):
                rows.add([(a, left), (b, -right)], 0.0, "continuity")


class _LegQP:
    """The sparse QP of one leg for given durations and per-segment limits, over every control
    point with its equality rows; rows grouped by constraint family. ``cells[k]`` is segment
    ``k``'s cell; ``via`` maps a segment to the point it starts at. The search solves the leg
    in reduced form (``base_qp.ReducedLegQP``); this whole problem serves OSQP, the legs whose
    equalities have no chain, and the diagnosis of a failure (``_infeasible``)."""

    def __init__(
        self,
        p_start: NDArray[np.float64],
        p_end: NDArray[np.float64],
        cells: Sequence[Cell],
        durations: NDArray[np.float64],
        v_lim: NDArray[np.float64],
        a_lim: NDArray[np.float64],
        via: dict[int, NDArray[np.float64]],
        params: Params,
    ) -> None:
        n = params.base_degree
        self.n, self.K = n, len(cells)
        self.solver = params.base_qp_solver
        import scipy.sparse as sp  # the full problem only (``base_qp`` builds no sparse matrix)

        self.P = sp.csc_matrix(_jerk_cost(n, durations))
        self.q = np.zeros(self.K * 3 * (n + 1))
        G, lo, hi, fam = _inequalities(n, cells, durations, v_lim, a_lim)
        E, rhs, efam = _equalities(n, p_start, p_end, durations, via)
        self.A: sp.csc_matrix = sp.csc_matrix(np.vstack([G, E]))
        self.l = np.concatenate([lo, rhs])
        self.u = np.concatenate([hi, rhs])
        self.family = np.array(fam + efam)
        self._clarabel: ClarabelQP | ReducedQP | None = None

    def solve(self, relax: str | None = None, scale: float = 1.0) -> QPResult:
        """Solve; ``scale`` ``alpha`` solves the same leg flown ``alpha`` times slower instead: the
        velocity rows' bounds grow by ``alpha``, the acceleration rows' by ``alpha^2``, and since
        the continuity and rest rows are homogeneous and the jerk cost only scales by ``alpha^-5``,
        the control points that solve it are those of the QP built at ``alpha`` times the
        durations."""
        lo, u = self.l.copy(), self.u.copy()
        if scale != 1.0:
            for family, f in (("velocity", scale), ("acceleration", scale * scale)):
                m = self.family == family
                lo[m] *= f
                u[m] *= f
        if relax is not None:
            m = self.family == relax
            lo[m], u[m] = -np.inf, np.inf
            return solve_qp(self.P, self.q, self.A, lo, u, solver=self.solver)
        if self.solver != "clarabel":
            return solve_qp(self.P, self.q, self.A, lo, u, solver=self.solver)
        # The first solve goes to the problem as it is: most legs need no other (the probe). A
        # second one sets up the reduced problem (``ReducedQP``: continuity and rests
        # substituted out, 25 % cheaper per solve, about 3 ms to set up), re-solved at each
        # further scaling with new bounds only.
        if self._clarabel is None:
            self._clarabel = ClarabelQP(self.P, self.q, self.A, lo, u)
            return self._clarabel.solve()
        if not isinstance(self._clarabel, ReducedQP):
            self._clarabel = ReducedQP(self.P, self.q, self.A, lo, u)
            return self._clarabel.solve()
        return self._clarabel.solve(l=lo, u=u)

    def usage(self, x: NDArray[np.float64], scale: float = 1.0) -> float:
        """The slowest uniform time scaling of the solution ``x`` (solved at ``scale``) that keeps
        its limit rows within their bounds, as a factor of ``scale``: at most 1, and less when no
        limit is active (the same control points then fly the leg faster, exactly)."""
        ax = self.A @ x
        worst = 0.0
        for family, power in (("velocity", 1.0), ("acceleration", 2.0)):
            m = self.family == family
            if m.any():
                bound = self.u[m] * scale**power
                worst = max(worst, float(np.max(np.abs(ax[m]) / bound)) ** (1.0 / power))
        return worst

    def curve(
        self, x: NDArray[np.float64], t0: float, durations: NDArray[np.float64]
    ) -> PiecewiseBezier:
        ctrl = x.reshape(self.K, 3, self.n + 1).transpose(0, 2, 1)
        return PiecewiseBezier(t0 + np.concatenate([[0.0], np.cumsum(durations)]), ctrl)


@dataclass(frozen=True)
class _Profile:
    """A leg cut into segments: each segment's cell index, its duration at scaling 1, whether the
    scaling applies to it, its shortest duration and its limits."""

    cell: NDArray[np.int_]
    base: NDArray[np.float64]
    variable: NDArray[np.bool_]
    minimum: NDArray[np.float64]
    v_lim: NDArray[np.float64]
    a_lim: NDArray[np.float64]

    def durations(self, alpha: float) -> NDArray[np.float64]:
        return np.where(self.variable, np.maximum(alpha * self.base, self.minimum), self.base)

    def uniform(self, alpha: float) -> bool:
        """Whether ``durations(alpha)`` is ``alpha * base`` throughout (every segment scales)."""
        return bool(self.variable.all() and np.all(alpha * self.base >= self.minimum - 1e-12))


def _cell_limits(leg: Leg, params: Params) -> list[tuple[float, float]]:
    """Per cell the speed and acceleration limits [m/s, m/s^2] per axis: ``speed_fraction`` of the
    base's, and in an approach tube also at most ``TUBE_EE_SHARE`` of the EE's and (acceleration)
    ``tilt_limited_acceleration``."""
    f = params.speed_fraction
    v_tube = min(f * params.base_v_max, TUBE_EE_SHARE * params.ee_v_max)
    a_tube = min(
        f * params.base_a_max, tilt_limited_acceleration(params), TUBE_EE_SHARE * params.ee_a_max
    )
    return [
        (v_tube, a_tube) if c.kind == "approach" else (f * params.base_v_max, f * params.base_a_max)
        for c in leg.cells
    ]


def _path_profile(
    leg: Leg, path: NDArray[np.float64], limits: list[tuple[float, float]]
) -> SpeedProfile | None:
    """The speed profile of the leg's path (None without a path segment), path segment ``j``
    under the limits of the ``j``-th cell whose duration is not fixed (the last cell's beyond)."""
    free = [i for i in range(len(leg.cells)) if i not in leg.fixed_durations]
    n_seg = max(len(path) - 1, 0)
    if not n_seg:
        return None
    per_seg = [limits[free[j]] if j < len(free) else limits[-1] for j in range(n_seg)]
    v, a = axis_limits(path, np.array([x[0] for x in per_seg]), np.array([x[1] for x in per_seg]))
    return speed_profile(path, v, a)


def _moving_pieces(span: float, ramp_end: float, brake_start: float) -> list[float]:
    """Durations [s] a moving cell flown in ``span`` is cut into: at the profile's changes from
    accelerating to cruising and from cruising to braking where both sides last at least
    ``MIN_PIECE_S``, then each piece into equal parts of at most ``MAX_PIECE_S``."""
    cuts = (
        [0.0]
        + [x for x in (ramp_end, brake_start) if MIN_PIECE_S <= x <= span - MIN_PIECE_S]
        + [span]
    )
    cuts = [
        x
        for k, x in enumerate(cuts)
        if k == 0 or x - cuts[k - 1] >= MIN_PIECE_S or k == len(cuts) - 1
    ]
    pieces: list[float] = []
    for u0, u1 in zip(cuts, cuts[1:]):
        k = max(1, math.ceil((u1 - u0) / MAX_PIECE_S - 1e-9))
        pieces += [(u1 - u0) / k] * k
    return pieces


def _cell_pieces(
    leg: Leg, i: int, prof: SpeedProfile | None, j: int, n_seg: int
) -> tuple[list[float], bool, int]:
    """Cell ``i``'s segment durations [s] at scaling 1, whether the scaling applies to them, and
    the path segment of the next cell (``j`` that of this one when its duration is not fixed)."""
    if i in leg.fixed_durations:
        return [float(leg.fixed_durations[i])], False, j
    if prof is None or j >= n_seg:
        return [1.0], True, j
    span = float(prof.t[j + 1] - prof.t[j])
    if leg.cells[i].kind != "moving":
        return [span], True, j + 1
    return _moving_pieces(span, float(prof.ramp_end[j]), float(prof.brake_start[j])), True, j + 1


def _profile(leg: Leg, params: Params) -> _Profile:
    """Durations at the time-optimal speed profile of the path (``speed_profile``), with moving
    cells split where the profile changes from accelerating to cruising to braking (when both
    pieces last at least ``MIN_PIECE_S``) and into pieces of at most ``MAX_PIECE_S``. Cells and
    path segments correspond in order, fixed cells aside."""
    limits = _cell_limits(leg, params)
    path = np.asarray(leg.path, float)
    n_seg = max(len(path) - 1, 0)
    prof = _path_profile(leg, path, limits)
    cell, base, variable, minimum, v_lim, a_lim = [], [], [], [], [], []
    j = 0  # path segment of the next cell that is not fixed
    for i in range(len(leg.cells)):
        pieces, var, j = _cell_pieces(leg, i, prof, j, n_seg)
        least = leg.min_durations.get(i, 0.0) if len(pieces) == 1 else 0.0
        for d in pieces:
            cell.append(i)
            base.append(max(d, MIN_SEGMENT_S, least if var else 0.0))
            variable.append(var)
            minimum.append(least)
            v_lim.append(limits[i][0])
            a_lim.append(limits[i][1])
    return _Profile(*(np.array(x) for x in (cell, base, variable, minimum, v_lim, a_lim)))


@dataclass
class _LegSearch:
    """The solves of one leg's time-scaling search and what they cost: ``qp`` the last QP solved
    (the one a failure diagnoses), ``longest`` the longest leg duration [s] tried."""

    leg: Leg
    prof: _Profile
    params: Params
    t0: float
    leg_name: str
    cells: tuple[Cell, ...]
    via: dict[int, NDArray[np.float64]]
    shared: _LegQP | ReducedLegQP | None
    qp: _LegQP | ReducedLegQP | None = None
    last: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    """The durations [s] of the last solve (what a failure diagnoses)."""
    iters: int = 0
    ms: float = 0.0
    solves: int = 0
    longest: float = 0.0

    @classmethod
    def start(cls, leg: Leg, params: Params, t0: float, leg_name: str) -> _LegSearch:
        """The leg cut into segments (``_profile``); its QP built once at the profile's durations
        when every segment scales (a scaling of all of them is then a change of bounds only)."""
        prof = _profile(leg, params)
        cells = tuple(leg.cells[i] for i in prof.cell)
        first = {int(i): k for k, i in reversed(list(enumerate(prof.cell)))}
        via = {first[i]: p for i, p in leg.via.items() if i in first}
        search = cls(leg, prof, params, t0, leg_name, cells, via, None)
        if prof.uniform(1.0):
            search.shared = search._qp(prof.base)
        return search

    def attempt(self, alpha: float) -> tuple[PiecewiseBezier, float] | None:
        """Solve at scaling ``alpha``: (curve, the scaling it flies at) or None when infeasible.
        Raises when the plan would get too long (``check_duration``)."""
        prof = self.prof
        durations = prof.durations(alpha)
        self.longest = max(self.longest, float(durations.sum()))
        check_duration(self.t0 + float(durations.sum()), self.params, self.leg_name)
        if self.shared is not None and prof.uniform(alpha):
            qp, scale = self.shared, alpha
            durations = alpha * prof.base
        else:
            qp, scale = self._qp(durations), 1.0
        self.qp, self.last = qp, durations
        res = qp.solve(scale=scale)
        self.iters += res.iterations
        self.ms += res.solve_ms
        self.solves += 1
        if not res.ok:
            return None
        x = res.x
        assert x is not None  # an accepted result has its solution
        # Where no limit is active the same control points fly faster: shrink for free.
        if qp is self.shared:
            shrink = max(qp.usage(x, scale), float(np.max(prof.minimum / (alpha * prof.base))))
            if shrink < 1.0:
                alpha, durations = alpha * shrink, alpha * shrink * prof.base
        return qp.curve(x, 0.0, durations), alpha

    def _qp(self, durations: NDArray[np.float64]) -> _LegQP | ReducedLegQP:
        """The leg's QP built at ``durations`` [s]: in reduced form for Clarabel (``base_qp``),
        whole for OSQP or when its equalities cannot be put so."""
        leg, prof = self.leg, self.prof
        n = self.params.base_degree
        chain = Chain.of(n, durations, leg.p_start, leg.p_end, self.via)
        if self.params.base_qp_solver == "clarabel" and chain is not None:
            return ReducedLegQP(
                chain,
                [(c.A, c.b) for c in self.cells],
                durations,
                prof.v_lim,
                prof.a_lim,
                (leg.p_start, leg.p_end, self.via),
                LIMIT_PIECES,
            )
        return self._full_qp(durations)

    def _full_qp(self, durations: NDArray[np.float64]) -> _LegQP:
        """The leg's whole QP (every control point, equality rows) built at ``durations`` [s]."""
        leg, prof = self.leg, self.prof
        return _LegQP(
            leg.p_start,
            leg.p_end,
            self.cells,
            durations,
            prof.v_lim,
            prof.a_lim,
            self.via,
            self.params,
        )

    def diagnosis_qp(self) -> _LegQP:
        """The whole QP at the last durations tried (the longest), whose families
        ``_infeasible`` relaxes one at a time."""
        return self._full_qp(self.last)


def solve_leg(leg: Leg, params: Params, t0: float, leg_name: str) -> LegSolution:
    """Solve one leg at the shortest time scaling whose QP is feasible (to ``TIME_TOLERANCE``),
    starting at ``t0`` [s]. The leg is solved from 0 and shifted to ``t0``: the solution does not
    depend on when the leg is flown, only on the plan's length limit (``longest_tried``).

    The scaling starts at the probe (``probe_scaling``) and grows until a solve is feasible (at most
    ``time_retries`` times after the first growth; else the failure names the family to blame),
    then is bisected."""
    search = _LegSearch.start(leg, params, t0, leg_name)
    lo, best = _grow(search)
    if best is None:
        assert search.qp is not None  # attempt() ran at least once (time_retries >= 0)
        raise _infeasible(search.diagnosis_qp(), leg_name, params)
    best, hi = _bisect(search, lo, best)
    return LegSolution(
        best[0].shifted(t0),
        search.cells,
        tuple(int(i) for i in search.prof.cell),
        search.solves - 1,
        search.iters,
        search.ms,
        hi,
        search.longest,
    )


def probe_scaling() -> float:
    """The scaling the geometric bisection of ``[1, FIRST_SCALING]`` ends on when every try is
    feasible (1.1 -> 1.049 -> 1.024): what the search returns then, found with one solve."""
    hi = FIRST_SCALING
    while hi > TIME_TOLERANCE:
        hi = math.sqrt(hi)
    return hi


def _grow(search: _LegSearch) -> tuple[float, tuple[PiecewiseBezier, float] | None]:
    """Try the probe (``probe_scaling``), then grow by ``STEP_AFTER_PROBE`` twice and by
    ``time_growth`` until a solve is feasible: the largest infeasible scaling (1 when the probe is
    feasible) and the feasible solution, or None after ``time_retries`` growths by
    ``time_growth``."""
    alpha, lo = probe_scaling(), 1.0
    steps = [STEP_AFTER_PROBE] * 2 + [search.params.time_growth] * search.params.time_retries
    for step in [*steps, 0.0]:
        best = search.attempt(alpha)
        if best is not None:
            return lo, best
        lo, alpha = alpha, alpha * step
    return lo, None


def _bisect(
    search: _LegSearch, lo: float, best: tuple[PiecewiseBezier, float]
) -> tuple[tuple[PiecewiseBezier, float], float]:
    """Bisect (geometrically) between the infeasible scaling ``lo`` and the feasible ``best``
    until they are within ``TIME_TOLERANCE``: the fastest solution found and its scaling."""
    hi = best[1]
    lo = min(lo, hi)
    while hi / lo > TIME_TOLERANCE:
        mid = math.sqrt(lo * hi)
        found = search.attempt(mid)
        if found is None:
            lo = mid
        else:
            best, hi = found, found[1]
    return best, hi


def _infeasible(qp: _LegQP, leg_name: str, params: Params) -> PlanningError:
    """Which family makes the longest allocation infeasible: the first whose removal lets it
    solve."""
    culprit = None
    for family in ("approach", "manipulation", "corridor", "acceleration", "velocity"):
        if np.any(qp.family == family) and qp.solve(relax=family).ok:
            culprit = family
            break
    reasons: dict[str | None, str] = {
        "manipulation": "the manipulation polyhedron (the base cannot come to rest at the grasp "
        "position inside the workspace box in the reach time)",
        "approach": "the straight approach or departure tube of a task (the base cannot fly it "
        "from the corridor in the time allocated)",
        "corridor": "the corridor polyhedra (too thin an overlap or too little room)",
        "acceleration": "the acceleration limits",
        "velocity": "the velocity limits",
    }
    what = reasons.get(culprit, "the combination of corridor, limits and endpoints")
    return PlanningError(
        "base_trajectory",
        f"no feasible base trajectory for {leg_name} after {params.time_retries} longer "
        f"time allocations; infeasible because of {what}",
        details={"family": culprit or "combined"},
    )


def check_duration(t_end: float, params: Params, leg_name: str) -> None:
    """Refuse a plan longer than ``limits.MAX_PLAN_DURATION`` or ``limits.MAX_PLAN_SAMPLES``
    samples (the scene's loader refuses what even a straight flight makes too long)."""
    longest = min(MAX_PLAN_DURATION, MAX_PLAN_SAMPLES * params.sample_dt)
    if not t_end <= longest:
        raise PlanningError(
            "base_trajectory",
            f"the plan would last {t_end:,.0f} s by the end of {leg_name}, beyond the limit of "
            f"{longest:,.0f} s ({MAX_PLAN_DURATION:,.0f} s and {MAX_PLAN_SAMPLES:,} samples of "
            f"{params.sample_dt:g} s, docs/scene-format.md)",
            details={"duration_s": t_end},
        )


def smoothstep5(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Quintic 0 -> 1 with zero first and second derivatives at both ends."""
    x = np.clip(x, 0.0, 1.0)
    y: NDArray[np.float64] = x**3 * (10 - 15 * x + 6 * x**2)
    return y


@dataclass(frozen=True)
class YawProfile:
    """Piecewise yaw: constant pieces joined by quintic transitions; ``(t0, t1, psi0, psi1)``
    rows. At a time ``t`` the last row with ``t >= t0`` decides (before every row: the first
    row's ``psi0``); a row with ``t1 <= t0`` is a step to ``psi1``."""

    pieces: NDArray[np.float64]  # (m, 4)
    _cols: tuple[NDArray[np.float64], ...] = field(init=False, repr=False, compare=False)
    """Per row, made once (``_yaw_columns``)."""
    _sorted: bool = field(init=False, repr=False, compare=False)
    """Whether the rows' ``t0`` never decrease (then a binary search finds a time's row)."""

    def __post_init__(self) -> None:
        cols = _yaw_columns(np.asarray(self.pieces, float).reshape(-1, 4))
        object.__setattr__(self, "_cols", cols)
        object.__setattr__(self, "_sorted", bool(np.all(np.diff(cols[0]) >= 0)))

    def __call__(self, t: ArrayLike, order: int = 0) -> NDArray[np.float64]:
        """Yaw [rad] (``order`` 0) or its first or second time derivative at ``t``."""
        return self.orders(t, (order,))[0]

    def orders(self, t: ArrayLike, orders: Sequence[int] = (0, 1, 2)) -> list[NDArray[np.float64]]:
        """``[self(t, r) for r in orders]`` with the row of each time found once, in one pass over
        the times (no loop over the rows): the same values bit for bit (the same operations on the
        same numbers as the row's own formula)."""
        t = np.atleast_1d(np.asarray(t, float))
        t0s, p0s, rises, rises30, rises60, ds, d2s, steps, p1s = self._cols
        if self._sorted:
            j = np.searchsorted(t0s, t, side="right") - 1
            has = j >= 0
            j = np.maximum(j, 0)
            has &= t >= t0s[j]  # NaN begins no row
        else:
            begun = t[..., None] >= t0s
            has = np.asarray(begun.any(axis=-1))
            j = len(t0s) - 1 - np.argmax(begun[..., ::-1], axis=-1)
        step, d = steps[j] > 0, ds[j]
        x = np.clip((t - t0s[j]) / d, 0.0, 1.0)
        still = ~has | step
        outs = []
        for order in orders:
            if order == 0:
                v = np.where(step, p1s[j], p0s[j] + rises[j] * smoothstep5(x))
                out = np.where(has, v, self.pieces[0, 2])
            elif order == 1:
                out = np.where(still, 0.0, rises30[j] * x**2 * (1 - x) ** 2 / d)
            else:
                out = np.where(still, 0.0, rises60[j] * x * (1 - x) * (1 - 2 * x) / d2s[j])
            outs.append(out)
        return outs


def _yaw_columns(pieces: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
    """For rows ``(t0, t1, psi0, psi1)``: ``t0, psi0, psi1 - psi0, 30 (psi1 - psi0),
    60 (psi1 - psi0), d, d**2, step, psi1`` with ``d = t1 - t0`` (1 on a step, ``t1 <= t0``),
    step 1 on a step (else 0), each made by the operations ``YawProfile``'s formula applies to
    the row's numbers."""
    rows = []
    for t0, t1, p0, p1 in pieces:
        d = t1 - t0 if t1 > t0 else np.float64(1.0)
        rise = p1 - p0
        rows.append((t0, p0, rise, rise * 30, rise * 60, d, d**2, t1 <= t0, p1))
    return tuple(c.copy() for c in np.array(rows, float).reshape(-1, 9).T)
