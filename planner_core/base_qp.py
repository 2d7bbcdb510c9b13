"""The QP of one base leg built directly in reduced form (issue 12, planning speed).

``base_trajectory`` states the leg's QP over every control point ``c_{k,i}`` [m] with equality
rows for the rests, the via points and the continuity of ``p``, ``v``, ``a`` at each joint. Here
those equalities hold by construction: per axis, every control point is an affine function of the
free ones, ``x = x0 + T y`` (``Chain``):

- the first three points of the leg are ``p_start`` (rest: ``v = a = 0``), the last three
  ``p_end``; a via point fixes the last point of the segment before the one it starts;
- points ``3 .. n`` of every segment are free (unless fixed above);
- points ``0, 1, 2`` of segment ``k + 1`` follow from points ``n - 2, n - 1, n`` of segment ``k``
  (``c'_0 = c_n``, ``c'_1 - c'_0 = r (c_n - c_{n-1})``, ``c'_2 - 2 c'_1 + c'_0 = r^2 (c_n - 2
  c_{n-1} + c_{n-2})`` with ``r = s_{k+1} / s_k``): three points fed by three points, so ``T``
  has at most three nonzeros a row and no chain runs beyond one joint.

The solver sees the cost ``T^T P T`` (per axis the same, so ``kron(I_3, .)``) and the inequality
rows ``G T``, built segment by segment (``kron(A_k, T_k)``, ``kron(I_3, H D T_k / s^r)``), rows
without variables dropped and copies merged (``qp_reduced._DistinctRows``, each group kept as
its largest row, so that no merged row is violated by more than the kept one). The free values
are counted from the straight line between the leg's ends (``_straight``): any origin gives the
same problem, this one a small objective, which Clarabel's relative tolerances need. A time
scaling changes only the limit rows' bounds, so Clarabel is set up once per leg and re-solved
with new bounds. Every answer is checked against every row of the original problem, equalities
included, evaluated on the control points (no matrix of the original problem is built).

After an infeasible solve, the rows its certificate rests on are tried alone first at the next
scaling (``_InfeasibilityTest``): a relaxation of the leg's problem, so what it proves
infeasible is, in a tenth of the time of the whole solve.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from . import bezier
from .qp import ClarabelQP, QPResult, checked
from .qp_reduced import _DistinctRows
from .trajectory import PiecewiseBezier

FEAS_TOL = 1e-6
"""Largest violation [m, m/s, m/s^2] of any original row an accepted answer may have (as
``ClarabelQP``)."""
SUPPORT_SHARE = 1e-3
"""The rows an infeasibility certificate rests on: those whose weight in it is at least this
share of the largest (an interior-point certificate weighs every row a little; 40 to 60 of a
leg's 450 to 750 rows carry it)."""


@dataclass(frozen=True)
class Chain:
    """Per axis, the control points of a leg (``K (n + 1)`` of them, segment-major) as ``x0 + T y``
    of ``F`` free ones: ``T`` (K (n + 1), F), ``x0`` (K (n + 1), 3) [m], the same ``T`` for each
    axis."""

    T: NDArray[np.float64]
    x0: NDArray[np.float64]

    @staticmethod
    def of(
        n: int,
        durations: NDArray[np.float64],
        p_start: NDArray[np.float64],
        p_end: NDArray[np.float64],
        via: Mapping[int, NDArray[np.float64]],
    ) -> Chain | None:
        """The chain of a leg of ``len(durations)`` segments of degree ``n``; None when its
        equalities cannot be put so (a degree below 5, a via point at the leg's first segment,
        where ``p_start`` fixes the same point, or no point left free)."""
        n1, K = n + 1, len(durations)
        if n < 5 or K == 0 or any(k <= 0 or k >= K for k in via):
            return None
        fixed = {i: p_start for i in range(3)}
        fixed.update({(K - 1) * n1 + i: p_end for i in range(n - 2, n1)})
        fixed.update({(k - 1) * n1 + n: p for k, p in via.items()})
        free = [k * n1 + i for k in range(K) for i in range(3, n1) if k * n1 + i not in fixed]
        if not free:
            return None
        T, x0 = np.zeros((K * n1, len(free))), np.zeros((K * n1, 3))
        T[free, np.arange(len(free))] = 1.0
        x0[free] = _straight(n, durations, p_start, p_end)[free]
        for g, p in fixed.items():
            x0[g] = np.asarray(p, float)
        for k in range(1, K):
            r = float(durations[k] / durations[k - 1])
            J = np.array(
                [[0.0, 0.0, 1.0], [0.0, -r, 1.0 + r], [r * r, -2.0 * r * (1.0 + r), (1.0 + r) ** 2]]
            )
            prev = slice((k - 1) * n1 + n - 2, k * n1)
            T[k * n1 : k * n1 + 3] = J @ T[prev]
            x0[k * n1 : k * n1 + 3] = J @ x0[prev]
        return Chain(T, x0)

    @property
    def free(self) -> int:
        """How many free values per axis (``F``)."""
        return int(self.T.shape[1])

    def points(self, y: NDArray[np.float64], K: int) -> NDArray[np.float64]:
        """The control points (K, 3, n + 1) [m] of the free values ``y`` (3 F, axis-major)."""
        F = self.T.shape[1]
        x = self.x0 + self.T @ y.reshape(3, F).T  # (K (n + 1), 3)
        out: NDArray[np.float64] = x.reshape(K, -1, 3).transpose(0, 2, 1)
        return out


def _straight(
    n: int, durations: NDArray[np.float64], p_start: NDArray[np.float64], p_end: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Every control point (K (n + 1), 3) [m] on the straight line from ``p_start`` to ``p_end``,
    at its share of the leg's time: where the free values are counted from. Any origin gives the
    same problem; this one keeps the solver's objective small (counted from zero, its constant
    part is the jerk of points jumping to the origin, and Clarabel's relative gap tolerance on
    that large an objective leaves the jerk 1e-5 above its optimum)."""
    knots = np.concatenate([[0.0], np.cumsum(durations)])
    t = (knots[:-1, None] + durations[:, None] * np.arange(n + 1) / n).ravel() / knots[-1]
    line: NDArray[np.float64] = p_start + t[:, None] * (np.asarray(p_end, float) - p_start)
    return line


@dataclass(frozen=True)
class LegRows:
    """A leg's inequality rows in the free values: ``G`` (rows, 3 F); a row of power 0 is a cell's
    containment, ``G y <= bound - offset``; of power 1 (velocity) or 2 (acceleration) a limit,
    ``|G y + offset| <= bound alpha^power`` at the time scaling ``alpha``."""

    G: NDArray[np.float64]
    bound: NDArray[np.float64]
    offset: NDArray[np.float64]
    power: NDArray[np.int_]

    def bounds(self, alpha: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``lo <= G y <= hi`` at the scaling ``alpha``."""
        contain = self.power == 0
        lim = self.bound * np.where(contain, 1.0, alpha**self.power)
        lo = np.where(contain, -np.inf, -lim) - self.offset
        return lo, lim - self.offset


def limit_matrices(n: int, pieces: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The velocity and acceleration pieces' control points of a segment's points (``H_v D_1``,
    ``H_a D_2``, ``pieces`` de Casteljau pieces each)."""
    V = bezier.hull_matrix(n - 1, pieces) @ bezier.derivative_matrix(n, 1)
    Acc = bezier.hull_matrix(n - 2, pieces) @ bezier.derivative_matrix(n, 2)
    return V, Acc


def leg_rows(
    chain: Chain,
    cells: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
    durations: NDArray[np.float64],
    v_lim: NDArray[np.float64],
    a_lim: NDArray[np.float64],
    pieces: int,
) -> LegRows:
    """The rows of ``base_trajectory._inequalities`` (same order) in the free values of
    ``chain``: per segment ``k`` with cell ``A_k p <= b_k`` the containment ``kron(A_k, T_k)``,
    then per axis the velocity and acceleration pieces ``H D T_k / s_k^r``; written into one
    array (``np.kron`` costs more than the arithmetic at these sizes)."""
    K = len(durations)
    n1, F = chain.T.shape[0] // K, chain.T.shape[1]
    V, Acc = limit_matrices(n1 - 1, pieces)
    n_lim = 3 * (len(V) + len(Acc))
    starts = np.cumsum([0] + [len(b) * n1 + n_lim for _, b in cells])
    G = np.zeros((int(starts[-1]), 3 * F))
    bound, offset = np.empty(len(G)), np.empty(len(G))
    power = np.zeros(len(G), int)
    for k, (A, b) in enumerate(cells):
        s, r = float(durations[k]), int(starts[k])
        Tk, xk = chain.T[k * n1 : (k + 1) * n1], chain.x0[k * n1 : (k + 1) * n1]
        m = len(b) * n1
        G[r : r + m] = (A[:, None, :, None] * Tk[None, :, None, :]).reshape(m, 3 * F)
        offset[r : r + m] = (A @ xk.T).ravel()
        bound[r : r + m] = np.repeat(b, n1)
        r += m
        for H, p, lim in ((V / s, 1, v_lim[k]), (Acc / (s * s), 2, a_lim[k])):
            HT, h = H @ Tk, len(H)
            for ax in range(3):
                G[r + ax * h : r + (ax + 1) * h, ax * F : (ax + 1) * F] = HT
            offset[r : r + 3 * h] = (H @ xk).T.ravel()
            bound[r : r + 3 * h], power[r : r + 3 * h] = lim, p
            r += 3 * h
    return LegRows(G, bound, offset, power)


def reduced_cost(
    chain: Chain, durations: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The jerk cost in the free values: ``0.5 y^T P y + q^T y`` with ``P = kron(I_3, T^T H T)``
    and ``q = T^T H x0`` per axis (``H`` the exact jerk Hessians, twice the quadratic form, as
    ``base_trajectory._jerk_cost``)."""
    K = len(durations)
    N1, F = chain.T.shape
    n = N1 // K - 1
    H = np.array([2.0 * bezier.cost_hessian(n, 3, float(s)) for s in durations])  # (K, n1, n1)
    Tb, Xb = chain.T.reshape(K, n + 1, F), chain.x0.reshape(K, n + 1, 3)
    HT = np.einsum("kij,kjf->kif", H, Tb)
    Pr = np.einsum("kie,kif->ef", Tb, HT)
    Pr = 0.5 * (Pr + Pr.T)
    q = np.einsum("kif,kix->xf", HT, Xb).ravel()  # axis-major, as the free values
    return np.kron(np.eye(3), Pr), q


TEST_ITERATIONS = 40
"""Most interior-point iterations of an infeasibility test (``_InfeasibilityTest``, which proves
in 10 or 11 on the scenes' legs): one that runs out says nothing."""


class _InfeasibilityTest:
    """A cheap proof that a leg's QP is infeasible at a time scaling: the rows the last
    certificate of infeasibility rests on (``SUPPORT_SHARE``), as a feasibility problem in their
    variables alone (no cost). They are a subset of the rows, so their problem is a relaxation
    of the leg's: when it is infeasible, so is the leg's (the answer is still a QP's, an LP of 30
    to 90 rows instead of a QP of hundreds, set up once per certificate and re-solved with new
    bounds, proving in 10 or 11 iterations what the whole problem proves in 14 to 23); when it
    is not, nothing is known and the whole problem is solved. Feasible at one scaling, it is
    feasible at every longer one (the limits only widen), so it is not tried there."""

    def __init__(self) -> None:
        self.rows: NDArray[np.int_] | None = None
        self.qp: ClarabelQP | None = None
        self.feasible_from = math.inf

    def learn(self, certificate: NDArray[np.float64]) -> None:
        """Rest the test on the rows of a new certificate (weights per row of the problem)."""
        top = float(certificate.max(initial=0.0))
        if top > 0.0:
            self.rows, self.qp = np.flatnonzero(certificate >= SUPPORT_SHARE * top), None
            self.feasible_from = math.inf

    def proves(
        self, M: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64], scale: float
    ) -> tuple[bool, int]:
        """Whether the rows of ``M`` (``lo <= M y <= hi`` at ``scale``) are proved infeasible,
        and the iterations it took (0: not tried)."""
        rows = self.rows
        if rows is None or scale >= self.feasible_from:
            return False, 0
        if self.qp is None:
            sub = M[rows]
            sub = sub[:, np.any(sub != 0, axis=0)]
            n = sub.shape[1]
            self.qp = ClarabelQP(
                np.zeros((n, n)), np.zeros(n), sub, lo[rows], hi[rows], FEAS_TOL, TEST_ITERATIONS
            )
            res = self.qp.solve()
        else:
            res = self.qp.solve(l=lo[rows], u=hi[rows])
        if res.ok:
            self.feasible_from = min(self.feasible_from, scale)
        return res.status == "PrimalInfeasible", res.iterations


class ReducedLegQP:
    """One leg's QP at the durations ``durations`` [s], in the free values of its ``Chain``, set
    up once and solved at any time scaling ``alpha`` (the same leg flown ``alpha`` times slower:
    limit bounds times ``alpha`` and ``alpha^2``). The interface of ``base_trajectory._LegQP``'s
    Clarabel path: ``solve(scale)``, ``usage``, ``curve``."""

    def __init__(
        self,
        chain: Chain,
        cells: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
        durations: NDArray[np.float64],
        v_lim: NDArray[np.float64],
        a_lim: NDArray[np.float64],
        ends: tuple[NDArray[np.float64], NDArray[np.float64], Mapping[int, NDArray[np.float64]]],
        pieces: int,
    ) -> None:
        self.chain, self.K = chain, len(durations)
        self.n = chain.T.shape[0] // self.K - 1
        self.cells = [(np.asarray(A, float), np.asarray(b, float)) for A, b in cells]
        self.durations = np.asarray(durations, float)
        self.v_lim, self.a_lim = np.asarray(v_lim, float), np.asarray(a_lim, float)
        self.ends = ends
        self._V, self._Acc = limit_matrices(self.n, pieces)
        self.rows = leg_rows(chain, self.cells, self.durations, self.v_lim, self.a_lim, pieces)
        self._distinct = _DistinctRows(self.rows.G, largest=True)
        self._P, self._q = reduced_cost(chain, self.durations)
        self._inner: ClarabelQP | None = None
        self._test = _InfeasibilityTest()

    @property
    def variables(self) -> int:
        """How many variables the solver sees."""
        return int(self._P.shape[0])

    def solve(self, scale: float = 1.0) -> QPResult:
        """Solve at the time scaling ``scale``: the result's ``x`` is every control point (segment,
        axis, point), accepted only when every original row holds to ``FEAS_TOL``. Once a solve
        was infeasible, the rows of its certificate are tried alone first
        (``_InfeasibilityTest``): what they prove infeasible is not solved whole."""
        t0 = time.perf_counter()
        lo, hi, violated = self._distinct.bounds(*self.rows.bounds(scale))
        if violated:  # a row without variables out of its bounds: infeasible at every scaling
            return QPResult(False, None, "PrimalInfeasible", 0, 0.0, np.inf, False)
        proof, tested = self._test.proves(np.asarray(self._distinct.matrix), lo, hi, scale)
        if proof:
            ms = (time.perf_counter() - t0) * 1e3
            return QPResult(False, None, "PrimalInfeasible", tested, ms, np.inf, False)
        if self._inner is None:
            self._inner = ClarabelQP(self._P, self._q, self._distinct.matrix, lo, hi, FEAS_TOL)
            res = self._inner.solve()
        else:
            res = self._inner.solve(l=lo, u=hi)
        if res.certificate is not None:
            self._test.learn(res.certificate)
        res = replace(res, iterations=res.iterations + tested)
        x, viol = None, np.inf
        if res.x is not None:
            x = self.chain.points(res.x, self.K).ravel()
            viol = self.violation(x, scale)
        return checked(res, x, viol, FEAS_TOL, t0)

    def _limit_values(
        self, ctrl: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The velocity and acceleration pieces' control points (K, pieces, 3) of ``ctrl``."""
        s = self.durations[:, None, None]
        vel = np.einsum("ri,kxi->krx", self._V, ctrl) / s
        return vel, np.einsum("ri,kxi->krx", self._Acc, ctrl) / s**2

    def violation(self, x: NDArray[np.float64], scale: float = 1.0) -> float:
        """The largest violation of any row of the original problem at ``scale`` by the control
        points ``x``: containment, the limits, rests, via points and continuity."""
        ctrl = x.reshape(self.K, 3, self.n + 1)
        worst = max(float(np.max(A @ c - b[:, None])) for (A, b), c in zip(self.cells, ctrl))
        vel, acc = self._limit_values(ctrl)
        worst = max(
            worst,
            float(np.max(np.abs(vel) - scale * self.v_lim[:, None, None])),
            float(np.max(np.abs(acc) - scale**2 * self.a_lim[:, None, None])),
        )
        return max(worst, self._equality_violation(ctrl))

    def _equality_violation(self, ctrl: NDArray[np.float64]) -> float:
        """The largest residual of the rest, via and continuity rows (as
        ``base_trajectory._equalities`` states them) by the control points ``ctrl``
        (K, 3, n + 1)."""
        n, s = self.n, self.durations
        D1, D2 = bezier.derivative_matrix(n, 1), bezier.derivative_matrix(n, 2)
        p_start, p_end, via = self.ends
        head = np.stack([ctrl[:, :, 0], ctrl @ D1[0] / s[:, None], ctrl @ D2[0] / s[:, None] ** 2])
        tail = np.stack(
            [ctrl[:, :, -1], ctrl @ D1[-1] / s[:, None], ctrl @ D2[-1] / s[:, None] ** 2]
        )  # (3 orders, K, 3 axes)
        res = [
            np.abs(head[:, 0] - np.stack([p_start, np.zeros(3), np.zeros(3)])).ravel(),
            np.abs(tail[:, -1] - np.stack([p_end, np.zeros(3), np.zeros(3)])).ravel(),
            np.abs(tail[:, :-1] - head[:, 1:]).ravel(),
            np.zeros(1),
        ]
        res += [np.abs(ctrl[k, :, 0] - p) for k, p in via.items()]
        return float(max(np.max(r) for r in res))

    def usage(self, x: NDArray[np.float64], scale: float = 1.0) -> float:
        """The slowest uniform time scaling of the solution ``x`` (solved at ``scale``) that keeps
        its limits, as a factor of ``scale`` (``base_trajectory._LegQP.usage``)."""
        vel, acc = self._limit_values(x.reshape(self.K, 3, self.n + 1))
        v = float(np.max(np.abs(vel) / (scale * self.v_lim[:, None, None])))
        a = float(np.max(np.abs(acc) / (scale**2 * self.a_lim[:, None, None])))
        return max(v, math.sqrt(a))

    def curve(
        self, x: NDArray[np.float64], t0: float, durations: NDArray[np.float64]
    ) -> PiecewiseBezier:
        ctrl = x.reshape(self.K, 3, self.n + 1).transpose(0, 2, 1)
        return PiecewiseBezier(t0 + np.concatenate([[0.0], np.cumsum(durations)]), ctrl)
