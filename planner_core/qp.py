"""One thin wrapper over the QP solver, with the status discipline written once.

Problem form (OSQP's): minimise ``0.5 x^T P x + q^T x`` subject to ``l <= A x <= u``.
A result is accepted only when the solver reports SOLVED *and* our own check finds every
constraint met to ``feas_tol``; OSQP's ``x`` after an infeasible solve is garbage (~2e9), not NaN.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:  # scipy.sparse only where a sparse problem needs it: 0.1 s of a cold start
    import scipy.sparse as sp

_SETTINGS = dict(
    verbose=False,
    eps_abs=1e-6,
    eps_rel=1e-6,
    polishing=True,
    max_iter=20000,
    # Ruiz scaling and adaptive rho help; check_dualgap stays on (flat directions of min-jerk
    # costs).
    scaling=10,
    adaptive_rho=True,
)


if TYPE_CHECKING:
    Matrix = sp.csc_matrix | sp.csr_matrix | NDArray[np.float64]
    """A constraint or cost matrix as the wrappers take it: sparse, or dense for a small
    problem."""


@dataclass(frozen=True)
class QPResult:
    ok: bool
    x: NDArray[np.float64] | None
    status: str
    iterations: int
    solve_ms: float
    max_violation: float
    polished: bool
    certificate: NDArray[np.float64] | None = None
    """After a PrimalInfeasible solve by ``ClarabelQP``: per row of ``A`` the weight of the row
    in Clarabel's certificate of infeasibility (``|z|`` summed over the row's cone entries), the
    rows that prove it; None otherwise."""


def checked(
    res: QPResult,
    x: NDArray[np.float64] | None,
    violation: float,
    feas_tol: float,
    t0: float,
) -> QPResult:
    """The answer of a solve in other variables (a reduced problem's), ``x`` mapped back to the
    original ones with its ``violation`` [row units] of every original row: ok only when the solve
    was and the violation is within ``feas_tol``; the time [ms] counted from ``t0``
    (``time.perf_counter``)."""
    ok = bool(res.ok and violation <= feas_tol)
    return QPResult(
        ok=ok,
        x=x if ok else None,
        status=res.status,
        iterations=res.iterations,
        solve_ms=(time.perf_counter() - t0) * 1e3,
        max_violation=violation,
        polished=False,
    )


def _violation(
    A: Matrix,
    x: NDArray[np.float64],
    lo: NDArray[np.float64],
    u: NDArray[np.float64],
) -> float:
    ax = A @ x
    return float(max(np.max(ax - u, initial=0.0), np.max(lo - ax, initial=0.0)))


@dataclass(frozen=True)
class CscArrays:
    """A matrix in compressed sparse column form as plain arrays: what Clarabel reads of a matrix
    (``data``, ``indices``, ``indptr``, ``shape``, ``nnz`` and the two format flags), built from a
    dense array without scipy.sparse (each of its operations costs 30-100 us however small, and
    its import 0.1 s of a cold start). Row indices sorted within each column, no explicit
    zeros."""

    data: NDArray[np.float64]
    indices: NDArray[np.int64]
    indptr: NDArray[np.int64]
    shape: tuple[int, int]
    has_canonical_format = True
    has_sorted_indices = True

    @property
    def nnz(self) -> int:
        return len(self.data)

    @staticmethod
    def of_dense(D: NDArray[np.float64]) -> CscArrays:
        """The nonzeros of the dense ``D`` (what ``scipy.sparse.csc_matrix(D)`` holds)."""
        m, n = D.shape
        Dt = np.ascontiguousarray(np.asarray(D, np.float64).T)
        idx = np.flatnonzero(Dt != 0)
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(idx // max(m, 1), minlength=n), out=indptr[1:])
        return CscArrays(Dt.ravel()[idx], idx % max(m, 1), indptr, (m, n))

    @staticmethod
    def of_rows(
        A: NDArray[np.float64], rows: NDArray[np.int_], sign: NDArray[np.float64]
    ) -> CscArrays:
        """``of_dense(A[rows] * sign[:, None])`` without building that array (a leg's rows are
        4 % nonzero, and the limit rows come twice, once per bound): the nonzeros of ``A`` row by
        row, taken for each selected row, then ordered by column (stable, so by row within
        one)."""
        m, n = A.shape
        flat = np.flatnonzero(A != 0)  # row-major; a 2-D ``np.nonzero`` costs 7 times as much
        r, c = flat // max(n, 1), flat % max(n, 1)
        start = np.zeros(m + 1, np.int64)
        np.cumsum(np.bincount(r, minlength=m), out=start[1:])
        count = start[1:][rows] - start[:-1][rows]
        k = np.repeat(np.arange(len(rows)), count)  # the selected row of each entry
        first = np.cumsum(count) - count
        src = np.repeat(start[:-1][rows] - first, count) + np.arange(len(k))
        col = c[src]
        order = np.argsort(col, kind="stable")
        indptr = np.zeros(n + 1, np.int64)
        np.cumsum(np.bincount(col, minlength=n), out=indptr[1:])
        data = A.ravel()[flat[src]] * sign[k]
        return CscArrays(data[order], k[order].astype(np.int64), indptr, (len(rows), n))

    def with_data(self, data: NDArray[np.float64]) -> CscArrays:
        """The same pattern with the values ``data`` (one per stored entry)."""
        if len(data) != self.nnz:
            raise ValueError("CscArrays.with_data: one value per stored entry")
        return CscArrays(np.asarray(data, np.float64), self.indices, self.indptr, self.shape)


def _same_pattern(P: sp.spmatrix, old: CscArrays | sp.csc_matrix, who: str) -> sp.csc_matrix:
    """The upper triangle of ``P`` (sorted CSC), which must have ``old``'s sparsity pattern."""
    import scipy.sparse as sp  # a sparse problem only

    Pu: sp.csc_matrix = sp.triu(sp.csc_matrix(P), format="csc")
    Pu.sort_indices()
    if Pu.nnz != old.nnz or not (
        np.array_equal(Pu.indices, old.indices) and np.array_equal(Pu.indptr, old.indptr)
    ):
        raise ValueError(f"{who}: P must keep its sparsity pattern")
    return Pu


class QP:
    """A set-up OSQP problem that can be re-solved after changing ``q`` or the values of ``P``
    (same pattern), warm-started from the previous solution (``base_qp_solver = "osqp"``)."""

    def __init__(
        self,
        P: sp.spmatrix,
        q: ArrayLike,
        A: sp.spmatrix,
        lo: ArrayLike,
        u: ArrayLike,
        feas_tol: float = 1e-6,
        **settings: float,
    ) -> None:
        import scipy.sparse as sp

        self.P: sp.csc_matrix = sp.triu(sp.csc_matrix(P), format="csc")
        self.P.sort_indices()
        self.A = sp.csc_matrix(A)
        self.l, self.u = np.asarray(lo, float), np.asarray(u, float)
        self.feas_tol = feas_tol
        self._q = np.asarray(q, float)
        import osqp  # only when asked for: its import costs about 20 ms of a cold start

        self._solver = osqp.OSQP()
        self._solver.setup(self.P, self._q, self.A, self.l, self.u, **{**_SETTINGS, **settings})

    def update(self, q: ArrayLike | None = None, P: sp.spmatrix | None = None) -> None:
        kw: dict[str, NDArray[Any]] = {}
        if q is not None:
            self._q = np.asarray(q, float)
            kw["q"] = self._q
        if P is not None:
            Pu = _same_pattern(P, self.P, "QP.update")
            self.P = Pu
            kw["Px"] = Pu.data
        if kw:
            self._solver.update(**kw)

    def solve(self) -> QPResult:
        """Solve (warm-started from the previous solution). When ADMM stops short of our tolerance
        (its polishing can fail on degenerate active sets) the same problem goes to Clarabel once:
        a result is never accepted on OSQP's word alone."""
        import osqp

        t0 = time.perf_counter()
        r = self._solver.solve(raise_error=False)
        ms = (time.perf_counter() - t0) * 1e3
        solved = r.info.status_val in (
            osqp.SolverStatus.OSQP_SOLVED,
            osqp.SolverStatus.OSQP_SOLVED_INACCURATE,
        )
        x = np.array(r.x, float) if solved else None
        viol = (
            _violation(self.A, x, self.l, self.u)
            if x is not None and np.all(np.isfinite(x))
            else np.inf
        )
        ok = bool(r.info.status_val == osqp.SolverStatus.OSQP_SOLVED and viol <= self.feas_tol)
        if solved and not ok:
            fb = solve_clarabel(self.P, self._q, self.A, self.l, self.u, self.feas_tol)
            return QPResult(
                ok=fb.ok,
                x=fb.x,
                status=f"osqp {r.info.status}; clarabel {fb.status}",
                iterations=int(r.info.iter) + fb.iterations,
                solve_ms=ms + fb.solve_ms,
                max_violation=fb.max_violation,
                polished=False,
            )
        return QPResult(
            ok=ok,
            x=x if ok else None,
            status=str(r.info.status),
            iterations=int(r.info.iter),
            solve_ms=ms,
            max_violation=viol,
            polished=r.info.status_polish == 1,
        )


REFINE = False


def _bound_pattern(
    lo: NDArray[np.float64], u: NDArray[np.float64]
) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.bool_]]:
    """Rows that are equalities, have a finite upper bound, have a finite lower bound (not
    equal)."""
    eq = np.isfinite(lo) & (lo == u)
    return eq, ~eq & np.isfinite(u), ~eq & np.isfinite(lo)


def _same_csc(a: CscArrays | sp.csc_matrix, b: CscArrays | sp.csc_matrix) -> bool:
    """Whether two CSC matrices (arrays or scipy's) have the same shape and stored entries."""
    return (
        tuple(a.shape) == tuple(b.shape)
        and np.array_equal(a.indptr, b.indptr)
        and np.array_equal(a.indices, b.indices)
    )


def _upper_csc(P: sp.spmatrix | NDArray[np.float64] | CscArrays) -> CscArrays | sp.csc_matrix:
    """The upper triangle of ``P`` in sorted CSC form: arrays when ``P`` is dense (or already
    arrays, copied), a scipy matrix when it is one."""
    if isinstance(P, CscArrays):
        return P.with_data(P.data.copy())
    if isinstance(P, np.ndarray):
        return CscArrays.of_dense(np.triu(P))
    import scipy.sparse as sp  # a sparse problem only

    Pu: sp.csc_matrix = sp.triu(sp.csc_matrix(P), format="csc")
    Pu.sort_indices()
    return Pu


class ClarabelQP:
    """The problem (OSQP's form) for the interior-point solver Clarabel, set up once: rows with
    ``l == u`` go to the zero cone, finite bounds to the nonnegative cone. ``solve`` may change
    the bounds (with the same pattern of finite and equal ones), ``q`` and the values of ``P``
    (same pattern): Clarabel then keeps its setup (a leg solved at several time scalings, the
    collision loop's iterations), which costs about as much as a solve. Another problem of the
    same patterns (an arm window grown) can take that set-up over (``adopt_solver``). Dense
    matrices go to Clarabel as ``CscArrays``, built without scipy.sparse.

    A result is accepted when Solved, or AlmostSolved (the reduced tolerances Clarabel falls back
    to near the edge of feasibility), and our own check of every constraint passes. Solves run
    without iterative refinement of the KKT solves, which halves their time (base and EE QPs of
    the paper scenes: same iterations, violations below 1e-12); a solve that ends neither accepted
    nor with an infeasibility certificate (InsufficientProgress on a feasible 0.6 s reach, for
    one) is repeated with it."""

    def __init__(
        self,
        P: sp.spmatrix | NDArray[np.float64] | CscArrays,
        q: ArrayLike,
        A: Matrix,
        lo: ArrayLike,
        u: ArrayLike,
        feas_tol: float = 1e-6,
        max_iter: int | None = None,
    ) -> None:
        self.l, self.u = np.asarray(lo, float), np.asarray(u, float)
        self.feas_tol = feas_tol
        self.max_iter = max_iter
        """At most this many iterations per solve, and no second try with refinement (a quick
        test that may end undecided); None: Clarabel's limit, and the second try."""
        self._pattern = eq, up, dn = _bound_pattern(self.l, self.u)
        rows = np.concatenate([np.flatnonzero(eq), np.flatnonzero(up), np.flatnonzero(dn)])
        self._rows = rows  # the row of A of each cone entry
        sign = np.concatenate([np.ones(int(eq.sum() + up.sum())), -np.ones(int(dn.sum()))])
        self._M: CscArrays | sp.csc_matrix
        if isinstance(A, np.ndarray):  # given dense: its CSC arrays built directly
            self.A: sp.csc_matrix | NDArray[np.float64] = A
            self._M = CscArrays.of_rows(A, rows, sign)
        else:
            import scipy.sparse as sp  # a sparse problem only

            self.A = sp.csc_matrix(A)
            M = sp.csr_matrix(A)[rows]
            M.data *= np.repeat(sign, np.diff(M.indptr))
            self._M = M.tocsc()
        self._cones = (int(eq.sum()), int(up.sum() + dn.sum()))
        self._P: CscArrays | sp.csc_matrix = _upper_csc(P)
        self._q = np.asarray(q, float)
        self._solver: Any = None  # a clarabel.DefaultSolver (clarabel is untyped)
        self._adopted = False  # the solver was set up for another problem (``adopt_solver``)

    def adopt_solver(self, donor: ClarabelQP) -> bool:
        """Take ``donor``'s Clarabel set-up (its symbolic factorisation, about as costly as a
        solve) when this problem has the same cones and the same patterns of ``P`` and of the
        solver's rows: every value of this problem goes to the solver as an update at the next
        solve, and the donor sets up again if it is solved again. False, nothing taken, when
        they differ. The answers are those of a set-up of this problem (no equilibration, so
        nothing of the donor's values stays in the solver)."""
        s = donor._solver
        if (
            s is None
            or self._solver is not None
            or (self.max_iter, self._cones) != (donor.max_iter, donor._cones)
            or not (_same_csc(self._P, donor._P) and _same_csc(self._M, donor._M))
            or not s.is_data_update_allowed()
        ):
            return False
        donor._solver, self._solver, self._adopted = None, s, True
        return True

    def _rhs(self) -> NDArray[np.float64]:
        eq, up, dn = self._pattern
        return np.concatenate([self.u[eq], self.u[up], -self.l[dn]])

    def _new_solver(self, refine: bool) -> Any:  # a clarabel.DefaultSolver (clarabel is untyped)
        import clarabel

        st = clarabel.DefaultSettings()
        st.verbose = False
        # Without Ruiz equilibration these Bezier QPs take 11-13 iterations instead of 19-24
        # (measured on the paper scenes' legs), at the same accuracy (violation ~1e-13).
        st.equilibrate_enable = False
        st.iterative_refinement_enable = refine
        if self.max_iter is not None:
            st.max_iter = self.max_iter
        cones = [clarabel.ZeroConeT(self._cones[0]), clarabel.NonnegativeConeT(self._cones[1])]
        return clarabel.DefaultSolver(self._P, self._q, self._M, self._rhs(), cones, st)

    def solve(
        self,
        l: ArrayLike | None = None,  # noqa: E741  OSQP's name; callers pass ``l=``
        u: ArrayLike | None = None,
        q: ArrayLike | None = None,
        P: sp.spmatrix | None = None,
        P_data: NDArray[np.float64] | None = None,
    ) -> QPResult:
        """Solve, after changing the bounds (same pattern of finite and equal ones: else set up
        again), ``q``, or the values of ``P``: as a matrix of the same pattern (``P``) or as the
        values of its upper triangle in the stored (CSC) order (``P_data``, no matrix built)."""
        t0 = time.perf_counter()
        update: dict[str, NDArray[np.float64] | sp.csc_matrix] = {}
        if l is not None or u is not None:
            lo = self.l if l is None else np.asarray(l, float)
            hi = self.u if u is None else np.asarray(u, float)
            if not all(np.array_equal(a, b) for a, b in zip(_bound_pattern(lo, hi), self._pattern)):
                fresh = ClarabelQP(self._P, self._q, self.A, lo, hi, self.feas_tol, self.max_iter)
                return fresh.solve()
            self.l, self.u = lo, hi
            update["b"] = self._rhs()
        update.update(self._cost_update(q, P, P_data))
        if self._adopted:  # a donor's set-up: every value of this problem
            update = dict(P=self._P.data.copy(), q=self._q, A=self._M.data.copy(), b=self._rhs())
            self._adopted = False
        if self._solver is None:
            self._solver = self._new_solver(refine=False)
        elif update:
            self._solver.update(**update)
        return self._run(t0)

    def _cost_update(
        self, q: ArrayLike | None, P: sp.spmatrix | None, P_data: NDArray[np.float64] | None
    ) -> dict[str, NDArray[np.float64] | sp.csc_matrix]:
        """Take the new ``q`` and ``P`` (a matrix, or its stored values): the solver's update."""
        update: dict[str, NDArray[np.float64] | sp.csc_matrix] = {}
        if q is not None:
            self._q = np.asarray(q, float)
            update["q"] = self._q
        if P is not None:
            Pu = _same_pattern(P, self._P, "ClarabelQP.solve")
            self._P = Pu
            update["P"] = Pu
        if P_data is not None:
            if len(P_data) != self._P.nnz:
                raise ValueError("ClarabelQP.solve: P_data must have one value per stored entry")
            self._P.data[:] = P_data
            update["P"] = self._P.data.copy()
        return update

    def _run(self, t0: float) -> QPResult:
        """Solve the set-up problem (again with iterative refinement when the first answer is
        neither accepted nor a certificate of infeasibility)."""
        iterations = 0
        for solver in (self._solver, None) if self.max_iter is None else (self._solver,):
            sol = (solver or self._new_solver(refine=True)).solve()
            iterations += int(sol.iterations)
            status = str(sol.status)
            x = np.array(sol.x, float) if status in ("Solved", "AlmostSolved") else None
            viol = (
                _violation(self.A, x, self.l, self.u)
                if x is not None and np.all(np.isfinite(x))
                else np.inf
            )
            ok = bool(x is not None and viol <= self.feas_tol)
            if ok or status in ("PrimalInfeasible", "DualInfeasible"):
                break
        ms = (time.perf_counter() - t0) * 1e3
        certificate = None
        if status == "PrimalInfeasible":
            certificate = np.zeros(len(self.l))
            np.add.at(certificate, self._rows, np.abs(np.asarray(sol.z, float)))
        return QPResult(
            ok=ok,
            x=x if ok else None,
            status=status,
            iterations=iterations,
            solve_ms=ms,
            max_violation=viol,
            polished=False,
            certificate=certificate,
        )


def solve_clarabel(
    P: sp.spmatrix,
    q: ArrayLike,
    A: sp.csc_matrix,
    lo: ArrayLike,
    u: ArrayLike,
    feas_tol: float = 1e-6,
) -> QPResult:
    """Set up and solve once with Clarabel (``ClarabelQP``)."""
    return ClarabelQP(P, q, A, lo, u, feas_tol).solve()


def solve_qp(
    P: sp.spmatrix,
    q: ArrayLike,
    A: sp.csc_matrix,
    lo: ArrayLike,
    u: ArrayLike,
    feas_tol: float = 1e-6,
    solver: str = "osqp",
    **settings: float,
) -> QPResult:
    """Set up and solve once, with ``solver`` "osqp" (default) or "clarabel"."""
    if solver == "clarabel":
        return solve_clarabel(P, q, A, lo, u, feas_tol)
    if solver != "osqp":
        raise ValueError(f"unknown QP solver {solver!r}")
    return QP(P, q, A, lo, u, feas_tol=feas_tol, **settings).solve()
