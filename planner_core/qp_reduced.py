"""Equality rows substituted out of a QP before the solver sees it (issue 12, planning speed).

``ReducedQP`` takes ``ClarabelQP``'s problem (minimise ``0.5 x^T P x + q^T x`` subject to
``l <= A x <= u``, rows with ``l == u`` equalities) and hands the solver only what it needs to
see: the variables the equalities leave free (``Elimination``: continuity at a leg's joints, its
rests and a reach's fixed endpoint values hold by construction), the inequality rows once
(``_DistinctRows``: rows without variables dropped, copies merged) and, for the collision loop, a
Hessian shift updated in place (``_Shifted``). Answers are checked against every row of the
original problem. A small problem (a reach) is built with numpy alone (``FixedValues``: its
endpoint rows fix the variables they touch), without importing scipy.sparse.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .qp import ClarabelQP, CscArrays, QPResult, _violation, checked

if TYPE_CHECKING:  # scipy.sparse only where a sparse problem needs it: 0.1 s of a cold start
    import scipy.sparse as sp

    from .qp import Matrix


@dataclass(frozen=True)
class Elimination:
    """Every ``x`` with ``E x = rhs`` as ``x = X rhs + Z y``: ``Z`` (sparse, N x (N - m)) spans the
    null space of ``E``, ``X`` (sparse, N x m) maps the right-hand side to a particular solution.

    The rows fall apart into independent blocks, the rows that share variables (one joint of one
    axis of a leg: its three continuity rows; one end of a reach: its three endpoint rows). In each
    block the pivots, the variables written in terms of the others, are chosen row after row as
    the variable of the largest remaining coefficient (Gaussian elimination with pivoting over the
    variables); the other variables are ``y`` itself. So ``Z`` is about as sparse as ``E``, and all
    the arithmetic is on blocks of a few rows, batched: a dense factorisation of the whole ``E``
    would go to multi-threaded LAPACK, whose hand-offs cost 100 ms on a busy 2-core machine
    (measured: 0.2 ms alone)."""

    Z: sp.csc_matrix
    X: sp.csr_matrix

    def particular(self, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``X rhs``, a solution of the rows."""
        x: NDArray[np.float64] = self.X @ rhs
        return x

    def expand(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``Z y``."""
        x: NDArray[np.float64] = self.Z @ y
        return x

    def project(self, g: NDArray[np.float64]) -> NDArray[np.float64]:
        """``Z^T g``."""
        out: NDArray[np.float64] = self.Z.T @ g
        return out

    def dense_Z(self) -> NDArray[np.float64]:
        Zd: NDArray[np.float64] = self.Z.toarray()
        return Zd

    @staticmethod
    def of(E: NDArray[np.float64]) -> Elimination | FixedValues | None:
        """The elimination of the rows ``E`` (dense, m x N), or None when they are rank deficient
        (a redundant or contradictory row) or leave no variable free."""
        m, N = E.shape
        if m == 0 or m >= N:
            return None
        used = np.flatnonzero(np.any(E != 0, axis=0))
        if len(used) == m and m <= 64:
            return _fixed_values(E, used)
        blocks = _blocks_by_shape(E)
        parts = [_eliminate_blocks(E, rows, cols) for rows, cols in blocks]
        if any(p is None for p in parts):
            return None
        import scipy.sparse as sp  # a sparse problem only

        pivots = np.concatenate([p[0].ravel() for p in parts if p is not None])
        free = np.setdiff1d(np.arange(N), pivots)
        col_of = np.full(N, -1)
        col_of[free] = np.arange(N - m)
        zr, zc, zv = [free], [np.arange(N - m)], [np.ones(N - m)]
        xr, xc, xv = [], [], []
        for part, (rows, _) in zip(parts, blocks):
            assert part is not None
            piv, others, W, inv = part
            b, r, k = W.shape
            zr.append(np.repeat(piv, k, axis=1).ravel())
            zc.append(col_of[np.tile(others, (1, r))].ravel())
            zv.append(W.ravel())
            xr.append(np.repeat(piv, r, axis=1).ravel())
            xc.append(np.tile(rows, (1, r)).ravel())
            xv.append(inv.ravel())
        Z = sp.csc_matrix(
            (np.concatenate(zv), (np.concatenate(zr), np.concatenate(zc))), shape=(N, N - m)
        )
        X = sp.csr_matrix(
            (np.concatenate(xv), (np.concatenate(xr), np.concatenate(xc))), shape=(N, m)
        )
        return Elimination(Z, X)  # ``ReducedQP`` checks every original row of its solutions


def _fixed_values(E: NDArray[np.float64], used: NDArray[np.int_]) -> FixedValues | None:
    """The elimination when the rows fix the values of the variables they touch (as many of them
    as rows: the endpoint rows of a reach): ``x_used = E_used^-1 rhs``, the others free; None when
    ``E_used`` is singular."""
    m, N = E.shape
    EB = E[:, used]
    with np.errstate(all="ignore"):
        try:
            inv = np.linalg.inv(EB)
        except np.linalg.LinAlgError:
            return None
    if not np.all(np.isfinite(inv)) or np.abs(EB @ inv - np.eye(m)).max() > 1e-9:
        return None
    return FixedValues(
        np.setdiff1d(np.arange(N), used), np.asarray(used), np.asarray(inv, float), N
    )


@dataclass(frozen=True)
class FixedValues:
    """``Elimination``'s ``x = X rhs + Z y`` when the rows fix the variables ``used`` (``x_used =
    inv rhs``) and leave the others, ``free``, to ``y``: ``Z`` selects, ``X`` is ``inv`` on the used
    rows. Applied with numpy alone (scipy.sparse's operations cost 30-100 us each at any size, and
    its import 0.1 s of a cold start), summing in the order scipy's CSC and CSR products do, so the
    same bits come out."""

    free: NDArray[np.int_]
    used: NDArray[np.int_]
    inv: NDArray[np.float64]
    size: int
    """``N``, the variables of the problem."""

    def particular(self, rhs: NDArray[np.float64]) -> NDArray[np.float64]:
        """``X rhs``: each used variable's products summed left to right from 0 (a CSR row)."""
        x = np.zeros(self.size)
        if len(self.used):
            x[self.used] = 0.0 + np.cumsum(self.inv * rhs, axis=1)[:, -1]
        return x

    def expand(self, y: NDArray[np.float64]) -> NDArray[np.float64]:
        """``Z y``."""
        x = np.zeros(self.size)
        x[self.free] += y
        return x

    def project(self, g: NDArray[np.float64]) -> NDArray[np.float64]:
        """``Z^T g``."""
        out: NDArray[np.float64] = 0.0 + g[self.free]
        return out

    def dense_Z(self) -> NDArray[np.float64]:
        Z = np.zeros((self.size, len(self.free)))
        Z[self.free, np.arange(len(self.free))] = 1.0
        return Z

    @property
    def Z(self) -> sp.csc_matrix:
        """``Z`` as a scipy matrix (the sparse path and the tests)."""
        import scipy.sparse as sp

        k = len(self.free)
        return sp.csc_matrix((np.ones(k), (self.free, np.arange(k))), shape=(self.size, k))

    @property
    def X(self) -> sp.csr_matrix:
        import scipy.sparse as sp

        m = len(self.used)
        rows, cols = np.repeat(self.used, m), np.tile(np.arange(m), m)
        return sp.csr_matrix((self.inv.ravel(), (rows, cols)), shape=(self.size, m))


def _blocks_by_shape(E: NDArray[np.float64]) -> list[tuple[NDArray[np.int_], NDArray[np.int_]]]:
    """The independent blocks of ``E``'s rows (rows sharing a variable, transitively), grouped by
    their shape: per group the rows (b, r) and the variables (b, c) of its ``b`` blocks."""
    import scipy.sparse as sp
    from scipy.sparse.csgraph import connected_components

    m, N = E.shape
    i, j = np.nonzero(E)
    graph = sp.csr_matrix((np.ones(len(i)), (i, m + j)), shape=(m + N, m + N))
    _, label = connected_components(graph, directed=False)
    rl, cl = label[:m], label[m:]
    row_order, col_order = np.argsort(rl, kind="stable"), np.argsort(cl, kind="stable")
    labels = np.unique(rl)
    r_start = np.searchsorted(rl[row_order], labels)
    r_count = np.diff(np.append(r_start, m))
    c_start = np.searchsorted(cl[col_order], labels)
    c_count = np.searchsorted(cl[col_order], labels, side="right") - c_start
    groups: dict[tuple[int, int], list[int]] = {}
    for block, key in enumerate(zip(r_count.tolist(), c_count.tolist())):
        groups.setdefault(key, []).append(block)
    out = []
    for (r, c), members in groups.items():
        mb = np.array(members)
        out.append(
            (
                row_order[r_start[mb][:, None] + np.arange(r)],
                col_order[c_start[mb][:, None] + np.arange(c)],
            )
        )
    return out


def _eliminate_blocks(
    E: NDArray[np.float64], rows: NDArray[np.int_], cols: NDArray[np.int_]
) -> tuple[NDArray[np.int_], NDArray[np.int_], NDArray[np.float64], NDArray[np.float64]] | None:
    """For ``b`` blocks of the same shape (rows (b, r), variables (b, c) of ``E``): the pivot
    variables (b, r), the other variables (b, c - r), the pivots in terms of the others
    ``W = -E_piv^-1 E_other`` (b, r, c - r) and ``E_piv^-1`` (b, r, r); None when a block is
    rank deficient."""
    b, r = rows.shape
    c = cols.shape[1]
    if c < r:
        return None
    Eb = E[rows[:, :, None], cols[:, None, :]]  # (b, r, c)
    work, ib = Eb.copy(), np.arange(b)
    chosen = np.zeros((b, c), bool)
    tol = 1e-10 * np.abs(Eb).max(axis=(1, 2))
    for i in range(r):
        cand = np.where(chosen, -1.0, np.abs(work[:, i, :]))
        j = np.argmax(cand, axis=1)
        if np.any(cand[ib, j] <= tol):
            return None
        chosen[ib, j] = True
        f = work[ib, i + 1 :, j] / work[ib, i, j][:, None]  # (b, r - i - 1)
        work[:, i + 1 :, :] -= f[:, :, None] * work[:, i, None, :]
    piv_local = np.nonzero(chosen)[1].reshape(b, r)  # sorted within each block
    oth_local = np.nonzero(~chosen)[1].reshape(b, c - r)
    inv = np.asarray(np.linalg.inv(np.take_along_axis(Eb, piv_local[:, None, :], axis=2)), float)
    W = np.asarray(-inv @ np.take_along_axis(Eb, oth_local[:, None, :], axis=2), float)
    W[np.abs(W) <= 1e-14 * np.maximum(1.0, np.abs(W).max(initial=0.0))] = 0.0
    piv = np.take_along_axis(cols, piv_local, axis=1)
    others = np.take_along_axis(cols, oth_local, axis=1)
    return piv, others, W, inv


def _full_symmetric(P: Any, dense: bool = False) -> Any:
    """``P`` (sparse or dense) given whole or as its upper triangle, whole: a CSC matrix, or an
    array when ``dense``."""
    if dense:
        Pd: NDArray[np.float64] = (
            np.asarray(P, np.float64) if isinstance(P, np.ndarray) else P.toarray()
        )
        if np.any(np.tril(Pd, -1)):
            return Pd
        whole: NDArray[np.float64] = np.triu(Pd) + np.triu(Pd, 1).T
        return whole
    import scipy.sparse as sp  # a sparse problem only

    Pc = sp.csc_matrix(P)
    cols = np.repeat(np.arange(Pc.shape[1]), np.diff(Pc.indptr))
    if np.any(Pc.indices > cols):
        return Pc  # entries below the diagonal: given whole
    full: sp.csc_matrix = (Pc + sp.triu(Pc, 1).T).tocsc()
    return full


DENSE_SIZE = 20_000
"""Below this many entries (rows times variables) ``ReducedQP`` builds the reduced problem with
dense arrays."""


class _Shifted:
    """The reduced Hessian ``Z^T (P + mu I) Z`` for any ``mu``, in one sparsity pattern (the upper
    triangle where either term is nonzero, listed in CSC order): ``values(mu)`` is what the solver
    updates, no matrix rebuilt."""

    def __init__(self, Pd: NDArray[np.float64], Id: NDArray[np.float64]) -> None:
        cols, rows = np.nonzero(np.triu(np.abs(Pd) + np.abs(Id) > 0).T)  # column-major order
        self.rows, self.cols = rows, cols
        self._p, self._i = Pd[rows, cols], Id[rows, cols]

    def values(self, mu: float) -> NDArray[np.float64]:
        v: NDArray[np.float64] = self._p + mu * self._i
        return v

    def matrix(self, mu: float) -> CscArrays:
        """The upper triangle at ``mu`` as CSC arrays (the entries are listed in that order)."""
        n = int(max(self.rows.max(initial=-1), self.cols.max(initial=-1))) + 1
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(self.cols, minlength=n), out=indptr[1:])
        return CscArrays(self.values(mu), self.rows.astype(np.int64), indptr, (n, n))


def _row_scale_and_first(
    G: sp.csr_matrix | NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per row of ``G`` its largest absolute coefficient and its first nonzero one (0, 0 when the
    row is empty)."""
    m = G.shape[0]
    scale, first = np.zeros(m), np.zeros(m)
    if isinstance(G, np.ndarray):
        if G.size:
            scale = np.abs(G).max(axis=1)
            first = G[np.arange(m), np.argmax(G != 0, axis=1)]
        return scale, first
    nonempty = np.diff(G.indptr) > 0
    starts = G.indptr[:-1][nonempty]
    if G.nnz:
        scale[nonempty] = np.maximum.reduceat(np.abs(G.data), starts)
        first[nonempty] = G.data[starts]
    return scale, first


@lru_cache(maxsize=None)
def _directions(n: int) -> NDArray[np.float64]:
    """Three fixed random directions in ``n`` variables (n, 3), the same for every set-up
    (read-only)."""
    R = np.random.default_rng(0).normal(size=(n, 3))
    R.setflags(write=False)
    return R


def _equal_key_runs(keys: NDArray[np.float64]) -> tuple[NDArray[np.int_], NDArray[np.bool_]]:
    """An order of the rows of ``keys`` (m, 3) in which equal rows are neighbours, ties in row
    order, and where in it each run of equal rows begins. Sorted by the first key alone unless
    two different rows share it (then by all three): the same runs as a sort by all three."""
    order = np.argsort(keys[:, 0], kind="stable")
    sk = keys[order]
    same = np.all(sk[1:] == sk[:-1], axis=1)
    if np.any((sk[1:, 0] == sk[:-1, 0]) & ~same):
        order = np.lexsort(keys.T[::-1])
        sk = keys[order]
        same = np.all(sk[1:] == sk[:-1], axis=1)
    new = np.ones(len(order), bool)
    new[1:] = ~same
    return order, new


class _DistinctRows:
    """The rows of ``G`` (reduced inequality rows ``lo <= G y <= hi``) as the solver needs them:
    rows that are multiples of one another once (found by their scaled forms: largest coefficient
    1, first coefficient positive; their bounds intersected), zero rows dropped. After the
    elimination the derivative bounds at a leg's rest ends become 0, and the limit rows that two
    neighbouring segments or de Casteljau pieces share become copies: 15 to 20 % of the rows.
    ``bounds`` maps the bounds of all rows to those of the kept ones and says whether a zero row's
    bounds exclude it (the problem is then infeasible).

    Each group is kept as its first row, or with ``largest`` as its row of the largest
    coefficients: every other row of the group is then at most as large a multiple of it, so no
    row is violated by more than the solver's answer violates the kept one (with the first row
    kept, a row ten times it is violated ten times as much, and a feasible answer can fail the
    check of the original rows)."""

    def __init__(self, G: sp.csr_matrix | NDArray[np.float64], largest: bool = False) -> None:
        scale, first = _row_scale_and_first(G)
        self.zero = scale <= 1e-12 * max(1.0, float(scale.max(initial=0.0)))
        self.rows = np.flatnonzero(~self.zero)
        factor = np.where(self.zero, 1.0, np.sign(first) * scale)
        # Equal scaled rows have equal projections on three fixed random directions; distinct
        # ones (almost surely) do not. A wrong merge could only make ``ReducedQP``'s check of
        # the original rows reject a solution, never accept a wrong one.
        keys = np.round((G @ _directions(G.shape[1]))[self.rows] / factor[self.rows, None], 9)
        order, new = _equal_key_runs(keys)
        run = np.cumsum(new) - 1
        first_pos = order[np.flatnonzero(new)]  # each run's first row (index into self.rows)
        rank = np.empty(len(first_pos), int)
        rank[np.argsort(first_pos)] = np.arange(len(first_pos))  # runs in row order
        self.group = np.empty(len(order), int)
        self.group[order] = rank[run]
        first_of = self.rows[np.sort(first_pos)]
        if largest:  # per group (in the groups' order) its member of the largest |factor|
            by_size = np.argsort(-np.abs(factor[self.rows]), kind="stable")  # ties: row order
            pick = by_size[np.argsort(self.group[by_size], kind="stable")]
            starts = np.flatnonzero(np.r_[True, np.diff(self.group[pick]) != 0])
            first_of = self.rows[pick[starts]]
        # The solver sees each group's first row as it is (scaling rows would scale the meaning
        # of its tolerances); row i is ``ratio_i`` times it.
        self.ratio = factor[self.rows] / factor[first_of][self.group]
        self.matrix: Matrix = G[first_of]

    def bounds(
        self, lo: NDArray[np.float64], hi: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
        """Bounds of the kept rows from those of every row, and whether a zero row is violated."""
        r, lo_k, hi_k = self.ratio, lo[self.rows], hi[self.rows]
        a, b = np.where(r > 0, lo_k / r, hi_k / r), np.where(r > 0, hi_k / r, lo_k / r)
        n = self.matrix.shape[0]
        lk, hk = np.full(n, -np.inf), np.full(n, np.inf)
        np.maximum.at(lk, self.group, a)
        np.minimum.at(hk, self.group, b)
        z = self.zero
        return lk, hk, bool(np.any(lo[z] > 1e-9) or np.any(hi[z] < -1e-9))


def _plus_identity(P: Any, mu: float) -> Any:
    """``P + mu I``, sparse or dense as ``P`` is."""
    if not mu:
        return P
    if isinstance(P, np.ndarray):
        return P + mu * np.eye(P.shape[0])
    import scipy.sparse as sp

    return (P + mu * sp.eye(P.shape[0])).tocsc()


class ReducedQP:
    """``ClarabelQP``'s problem with its equality rows (``l == u``) substituted out: the solver sees
    ``min 0.5 y^T Z^T P Z y + (q + P x0)^T Z y`` subject to the other rows ``l - G x0 <= G Z y <=
    u - G x0``, with ``x = x0 + Z y`` (``Elimination``; ``x0 = X rhs``). Fewer variables and no
    zero cone: the interior-point iterations are cheaper (base QPs 40 %, EE QPs 45 %, measured),
    and continuity, rest and fixed endpoints hold by construction. Falls back to the plain problem
    when the rows cannot be eliminated (``Elimination.of`` is None).

    ``solve`` takes what ``ClarabelQP.solve`` takes (new bounds with the same pattern of finite and
    equal ones, ``q``, the values of ``P``) and ``shift``: solve with ``P + shift I`` instead
    (the collision loop's weights), which updates the solver's values only when the problem was
    set up with ``shifts=True``. A result is accepted only when every row of the *original*
    problem holds to ``feas_tol``."""

    def __init__(
        self,
        P: sp.spmatrix | NDArray[np.float64],
        q: ArrayLike,
        A: Matrix,
        lo: ArrayLike,
        u: ArrayLike,
        feas_tol: float = 1e-6,
        shifts: bool = False,
    ) -> None:
        dense = A.shape[0] * A.shape[1] <= DENSE_SIZE
        self.A: sp.csr_matrix | NDArray[np.float64]
        if dense:
            self.A = np.asarray(A, float) if isinstance(A, np.ndarray) else A.toarray()
        else:
            import scipy.sparse as sp  # a sparse problem only

            self.A = sp.csr_matrix(A)
        self.l, self.u = np.asarray(lo, float), np.asarray(u, float)
        self.feas_tol = feas_tol
        self._eq = np.isfinite(self.l) & (self.l == self.u)
        self._q, self._shift = np.asarray(q, float), 0.0
        self._P: sp.csc_matrix | NDArray[np.float64] = _full_symmetric(P, dense)
        E = self.A[self._eq]
        self.elimination = (
            Elimination.of(E if isinstance(E, np.ndarray) else E.toarray())
            if self._eq.any()
            else None
        )
        if self.elimination is None:
            self._inner = ClarabelQP(self._P, self._q, self.A, self.l, self.u, self.feas_tol)
            return
        self._x0: NDArray[np.float64] = self.elimination.particular(self.u[self._eq])
        Pr, G = self._reduced_matrices(shifts)
        self._rows = _DistinctRows(G)
        lo_r, hi_r, self._constant_violated = self._reduced_bounds()
        self._inner = ClarabelQP(
            Pr if self._shifted is None else self._shifted.matrix(0.0),
            self._reduced_q(),
            self._rows.matrix,
            lo_r,
            hi_r,
            self.feas_tol,
        )

    def _reduced_matrices(
        self, shifts: bool
    ) -> tuple[sp.csc_matrix | NDArray[np.float64], sp.csr_matrix | NDArray[np.float64]]:
        """``Z^T P Z`` and ``G Z`` (and the shifted Hessian's pattern when ``shifts``). A small
        problem (a reach: 33 variables, 300 rows) goes through dense arrays: each scipy.sparse
        operation costs 30-100 us however small, a dense one of this size a few."""
        assert self.elimination is not None
        A_in = self.A[~self._eq]
        self._A_in: NDArray[np.float64] | sp.csr_matrix = A_in
        if isinstance(A_in, np.ndarray) and isinstance(self._P, np.ndarray):
            Zd = self.elimination.dense_Z()
            Pr_d = Zd.T @ self._P @ Zd
            self._shifted = _Shifted(Pr_d, Zd.T @ Zd) if shifts else None
            return Pr_d, A_in @ Zd
        import scipy.sparse as sp

        Z = self.elimination.Z
        Pr = (Z.T @ (self._P @ Z)).tocsc()
        ZtZ = (Z.T @ Z).toarray() if shifts else None
        self._shifted = _Shifted(Pr.toarray(), ZtZ) if ZtZ is not None else None
        return Pr, sp.csr_matrix(A_in @ Z)

    @property
    def variables(self) -> int:
        """How many variables the solver sees."""
        return int(self._inner.A.shape[1])

    def adopt_solver(self, donor: ReducedQP) -> bool:
        """Take ``donor``'s Clarabel set-up when the solver's problems have the same patterns
        (``ClarabelQP.adopt_solver``: an arm window grown, new values only)."""
        return self._inner.adopt_solver(donor._inner)

    def _reduced_bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64], bool]:
        """The bounds of the solver's rows, and whether a row without variables is violated."""
        off = self._A_in @ self._x0
        return self._rows.bounds(self.l[~self._eq] - off, self.u[~self._eq] - off)

    def _reduced_q(self) -> NDArray[np.float64]:
        assert self.elimination is not None
        g = self._q + self._P @ self._x0 + self._shift * self._x0
        qr: NDArray[np.float64] = self.elimination.project(g)
        return qr

    def solve(
        self,
        l: ArrayLike | None = None,  # noqa: E741  OSQP's name; callers pass ``l=``
        u: ArrayLike | None = None,
        q: ArrayLike | None = None,
        P: sp.spmatrix | None = None,
        shift: float | None = None,
    ) -> QPResult:
        t0 = time.perf_counter()
        new_l = self.l if l is None else np.asarray(l, float)
        new_u = self.u if u is None else np.asarray(u, float)
        if self.elimination is None or not np.array_equal(
            np.isfinite(new_l) & (new_l == new_u), self._eq
        ):
            return self._plain(new_l, new_u, q, P, shift)
        kw: dict[str, Any] = {}
        moved = not np.array_equal(new_u[self._eq], self.u[self._eq])
        self.l, self.u = new_l, new_u
        if moved:
            self._x0 = self.elimination.particular(self.u[self._eq])
        if l is not None or u is not None or moved:
            kw["l"], kw["u"], self._constant_violated = self._reduced_bounds()
        if P is not None or (shift is not None and self._shifted is None):
            dense = isinstance(self._P, np.ndarray)
            self._P = _full_symmetric(P, dense) if P is not None else self._P
            self._shift = self._shift if shift is None else shift
            Z = self.elimination.Z
            kw["P"] = Z.T @ (_plus_identity(self._P, self._shift) @ Z)
        elif shift is not None and self._shifted is not None:
            self._shift = shift
            kw["P_data"] = self._shifted.values(shift)
        if q is not None:
            self._q = np.asarray(q, float)
        if moved or kw.keys() & {"P", "P_data"} or q is not None:
            kw["q"] = self._reduced_q()
        if self._constant_violated:  # a row without variables out of its bounds: no solve
            bad = QPResult(False, None, "PrimalInfeasible", 0, 0.0, np.inf, False)
            return self._expanded(bad, t0)
        return self._expanded(self._inner.solve(**kw), t0)

    def _plain(
        self,
        lo: NDArray[np.float64],
        u: NDArray[np.float64],
        q: ArrayLike | None,
        P: sp.spmatrix | None,
        shift: float | None,
    ) -> QPResult:
        """The problem solved without elimination: when it cannot be eliminated, or when the
        equality rows change their pattern (a new problem, set up again)."""
        Pw = self._P if P is None else _full_symmetric(P, isinstance(self._P, np.ndarray))
        mu = self._shift if shift is None else shift
        Pm = _plus_identity(Pw, mu)
        qv = self._q if q is None else np.asarray(q, float)
        if self.elimination is None:
            self.l, self.u, self._P, self._q, self._shift = lo, u, Pw, qv, mu
            return self._inner.solve(l=lo, u=u, q=qv, P=Pm)
        return ReducedQP(Pm, qv, self.A, lo, u, self.feas_tol).solve()

    def _expanded(self, res: QPResult, t0: float) -> QPResult:
        """``res`` of the reduced problem as a result of the original one."""
        assert self.elimination is not None
        x = None
        viol = np.inf
        if res.x is not None:
            x = self._x0 + self.elimination.expand(res.x)
            viol = _violation(self.A, x, self.l, self.u)
        return checked(res, x, viol, self.feas_tol, t0)


def solve_reduced(
    P: sp.spmatrix | NDArray[np.float64],
    q: ArrayLike,
    A: Matrix,
    lo: ArrayLike,
    u: ArrayLike,
    feas_tol: float = 1e-6,
) -> QPResult:
    """Set up and solve once with the equality rows substituted out (``ReducedQP``)."""
    return ReducedQP(P, q, A, lo, u, feas_tol).solve()
