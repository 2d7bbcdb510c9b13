"""Compiled polytope kernels (numba, ``cache=True``) for small polytopes in R^3 with unit rows
``A x <= b`` [m]: which rows support a facet, and the Chebyshev ball.

``polytope.Polytope`` (its ``pruned()`` and ``chebyshev_ball(method="active_set")``) and the
corridor kernel call them; neither needs Python per row, vertex or pivot.

- ``prune_rows``: a row is kept when at least three distinct vertices lie on its plane (the
  vertices by every triple of planes), checked: the kept rows must bound a set whose vertices
  satisfy every dropped row, else every row is kept.
- ``chebyshev``: ``max r`` s.t. ``a_i . x + r <= b_i`` by a primal active-set (simplex) method,
  started feasible at a given point, Bland's smallest-index rule for entering and leaving rows
  (no cycling); it reports when it gives up (unbounded, singular working set, iteration cap),
  and the caller then asks HiGHS.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

__all__ = ["prune_rows", "chebyshev"]

_DET_MIN = 1e-12  # triples of unit normals with |det| below this meet in no single point
_FEAS_TOL = 1e-9  # a vertex may violate a row by this much [m]
_ON_TOL = 1e-7  # a vertex is on a plane within this [m] (facet test)
_SAME_TOL = 1e-9  # vertices closer than this in every coordinate are one [m]


# --------------------------------------------------------------------------- facets
# Scalar code only (no array expressions, fancy indexing or BLAS): it compiles in a fraction of
# the time and runs as fast on these tens of rows.
@njit(cache=True, error_model="numpy")
def _vertices(A: NDArray[np.float64], b: NDArray[np.float64], m: int) -> NDArray[np.float64]:
    """Vertices ``(v, 3)`` of ``{x : A[:m] x <= b[:m]}`` by every triple of planes (distinct
    within ``_SAME_TOL``): ``x = (b_i a_j x a_k + b_j a_k x a_i + b_k a_i x a_j) / det``."""
    C = np.zeros((m, m, 3))  # C[i, j] = a_i x a_j
    for i in range(m):
        for j in range(i + 1, m):
            C[i, j, 0] = A[i, 1] * A[j, 2] - A[i, 2] * A[j, 1]
            C[i, j, 1] = A[i, 2] * A[j, 0] - A[i, 0] * A[j, 2]
            C[i, j, 2] = A[i, 0] * A[j, 1] - A[i, 1] * A[j, 0]
            for c in range(3):
                C[j, i, c] = -C[i, j, c]
    V = np.empty((32, 3))
    nv = 0
    last = 0  # the row that rejected the last candidate: tried first (it usually rejects again)
    for i in range(m - 2):
        for j in range(i + 1, m - 1):
            for k in range(j + 1, m):
                det = C[i, j, 0] * A[k, 0] + C[i, j, 1] * A[k, 1] + C[i, j, 2] * A[k, 2]
                if abs(det) < _DET_MIN:
                    continue
                x0 = (b[i] * C[j, k, 0] + b[j] * C[k, i, 0] + b[k] * C[i, j, 0]) / det
                x1 = (b[i] * C[j, k, 1] + b[j] * C[k, i, 1] + b[k] * C[i, j, 1]) / det
                x2 = (b[i] * C[j, k, 2] + b[j] * C[k, i, 2] + b[k] * C[i, j, 2]) / det
                if A[last, 0] * x0 + A[last, 1] * x1 + A[last, 2] * x2 > b[last] + _FEAS_TOL:
                    continue
                ok = True
                for r in range(m):
                    if A[r, 0] * x0 + A[r, 1] * x1 + A[r, 2] * x2 > b[r] + _FEAS_TOL:
                        ok = False
                        last = r
                        break
                if not ok:
                    continue
                dup = False
                for t in range(nv):
                    if (
                        abs(V[t, 0] - x0) <= _SAME_TOL
                        and abs(V[t, 1] - x1) <= _SAME_TOL
                        and abs(V[t, 2] - x2) <= _SAME_TOL
                    ):
                        dup = True
                        break
                if dup:
                    continue
                if nv == V.shape[0]:
                    V2 = np.empty((2 * nv, 3))
                    for t in range(nv):
                        V2[t, 0], V2[t, 1], V2[t, 2] = V[t, 0], V[t, 1], V[t, 2]
                    V = V2
                V[nv, 0], V[nv, 1], V[nv, 2] = x0, x1, x2
                nv += 1
    return V[:nv]


@njit(cache=True, error_model="numpy")
def _bounded(A: NDArray[np.float64], m: int) -> bool:
    """Whether the normals ``A[:m]`` leave no direction ``y != 0`` with ``A y <= 0`` (a recession
    direction would be an edge ``a_i x a_j`` of the cone, so every such cross is tried)."""
    if m < 4:
        return False
    for i in range(m - 1):
        for j in range(i + 1, m):
            c0 = A[i, 1] * A[j, 2] - A[i, 2] * A[j, 1]
            c1 = A[i, 2] * A[j, 0] - A[i, 0] * A[j, 2]
            c2 = A[i, 0] * A[j, 1] - A[i, 1] * A[j, 0]
            cn = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
            if cn < 1e-9:
                continue
            up, down = True, True  # every row with a . c <= 0 (resp. >= 0): c (resp. -c) recedes
            for r in range(m):
                g = (A[r, 0] * c0 + A[r, 1] * c1 + A[r, 2] * c2) / cn
                up = up and g <= 1e-12
                down = down and g >= -1e-12
                if not (up or down):
                    break
            if up or down:
                return False
    return True


@njit(cache=True, error_model="numpy")
def prune_rows(
    A: NDArray[np.float64], b: NDArray[np.float64], lo: int, hi: int, keep: NDArray[np.bool_]
) -> bool:
    """Clear ``keep[r]`` for the rows ``lo <= r < hi`` of ``A x <= b`` that support no facet
    (and all but the first of identical rows); returns whether it pruned. A set that is empty,
    flat or degenerate (fewer than four vertices, or a row tight at every vertex), or whose
    check fails, keeps every row."""
    m = hi - lo
    An = np.empty((m, 3))
    bn = np.empty(m)
    for r in range(m):
        An[r, 0], An[r, 1], An[r, 2], bn[r] = A[lo + r, 0], A[lo + r, 1], A[lo + r, 2], b[lo + r]
    V = _vertices(An, bn, m)
    nv = V.shape[0]
    if nv < 4:  # empty, flat or degenerate: keep every row
        return False
    sel = np.zeros(m, np.bool_)
    for r in range(m):
        count = 0
        for t in range(nv):
            if abs(An[r, 0] * V[t, 0] + An[r, 1] * V[t, 1] + An[r, 2] * V[t, 2] - bn[r]) <= _ON_TOL:
                count += 1
        if count == nv:  # a row tight at every vertex: the set is flat
            return False
        if count < 3:
            continue
        same = False
        for s in range(r):  # keep only the first of identical rows
            if (
                sel[s]
                and abs(An[s, 0] - An[r, 0]) <= 1e-12
                and abs(An[s, 1] - An[r, 1]) <= 1e-12
                and abs(An[s, 2] - An[r, 2]) <= 1e-12
                and abs(bn[s] - bn[r]) <= 1e-12
            ):
                same = True
                break
        sel[r] = not same
    # check: the kept rows bound a set whose vertices satisfy every dropped row
    Ak = np.empty((m, 3))
    bk = np.empty(m)
    mk = 0
    for r in range(m):
        if sel[r]:
            Ak[mk, 0], Ak[mk, 1], Ak[mk, 2], bk[mk] = An[r, 0], An[r, 1], An[r, 2], bn[r]
            mk += 1
    if mk == m:
        return True
    if not _bounded(Ak, mk):
        return False
    Vq = _vertices(Ak, bk, mk)
    if Vq.shape[0] < 4:
        return False
    for r in range(m):
        if not sel[r]:
            for t in range(Vq.shape[0]):
                if (
                    An[r, 0] * Vq[t, 0] + An[r, 1] * Vq[t, 1] + An[r, 2] * Vq[t, 2]
                    > bn[r] + _FEAS_TOL
                ):
                    return False
    for r in range(m):
        keep[lo + r] = sel[r]
    return True


# --------------------------------------------------------------------------- Chebyshev ball
@njit(cache=True, error_model="numpy")
def _solve(M: NDArray[np.float64], x: NDArray[np.float64], n: int) -> bool:
    """``M[:n, :n] y = x[:n]`` in place (``x`` becomes ``y``; ``M`` is overwritten) by Gaussian
    elimination with partial pivoting; False when a pivot is below 1e-14 (singular)."""
    for c in range(n):
        p = c
        for i in range(c + 1, n):
            if abs(M[i, c]) > abs(M[p, c]):
                p = i
        if abs(M[p, c]) < 1e-14:
            return False
        if p != c:
            for j in range(n):
                M[c, j], M[p, j] = M[p, j], M[c, j]
            x[c], x[p] = x[p], x[c]
        for i in range(c + 1, n):
            f = M[i, c] / M[c, c]
            for j in range(c, n):
                M[i, j] -= f * M[c, j]
            x[i] -= f * x[c]
    for c in range(n - 1, -1, -1):
        s = x[c]
        for j in range(c + 1, n):
            s -= M[c, j] * x[j]
        x[c] = s / M[c, c]
    return True


@njit(cache=True, error_model="numpy")
def _step(
    A: NDArray[np.float64],
    b: NDArray[np.float64],
    z: NDArray[np.float64],
    dv: NDArray[np.float64],
    W: NDArray[np.int64],
    nw: int,
    i: int,
) -> float:
    """How far ``z`` may move along ``dv`` before row ``i`` blocks (inf: never, or in ``W``)."""
    gd = A[i, 0] * dv[0] + A[i, 1] * dv[1] + A[i, 2] * dv[2] + dv[3]
    if gd <= 1e-12:
        return np.inf
    for t in range(nw):
        if W[t] == i:
            return np.inf
    return float(max(b[i] - (A[i, 0] * z[0] + A[i, 1] * z[1] + A[i, 2] * z[2] + z[3]), 0.0) / gd)


@njit(cache=True, error_model="numpy")
def chebyshev(
    A: NDArray[np.float64], b: NDArray[np.float64], start: NDArray[np.float64], max_iter: int = 200
) -> tuple[NDArray[np.float64], float, bool]:
    """Largest ball in ``{x : A x <= b}`` (unit rows): ``(centre, radius, ok)``; ``ok`` False when
    the method gives up (unbounded or lost to round-off, a singular working set, the cap).

    The LP ``max r`` s.t. ``g_i . z <= b_i``, ``z = (x, r)``, ``g_i = (a_i, 1)``, from the
    feasible ``(start, margin(start))``. A working set ``W`` of active rows (at most four,
    linearly independent): move along the projection ``d`` of ``e_r`` onto the null space of
    ``G_W`` until a row blocks (it joins ``W``); where ``d`` vanishes, the multipliers decide:
    all non-negative is optimal, else a row with a negative one leaves. Bland's rule: the
    smallest index enters and leaves.
    """
    m = A.shape[0]
    z = np.empty(4)
    z[0], z[1], z[2] = start[0], start[1], start[2]
    j0 = 0
    for i in range(m):
        sl = b[i] - (A[i, 0] * start[0] + A[i, 1] * start[1] + A[i, 2] * start[2])
        if i == 0 or sl < z[3]:
            j0, z[3] = i, sl
    W = np.empty(4, np.int64)
    W[0] = j0
    nw = 1
    M = np.empty((4, 4))
    mu = np.empty(4)
    dv = np.empty(4)
    for _ in range(max_iter):
        if nw < 4:  # mu = (G_W G_W^T)^-1 G_W e_r, d = e_r - G_W^T mu
            for p in range(nw):
                for q in range(nw):
                    ip, iq = W[p], W[q]
                    M[p, q] = A[ip, 0] * A[iq, 0] + A[ip, 1] * A[iq, 1] + A[ip, 2] * A[iq, 2] + 1.0
                mu[p] = 1.0
            ok = _solve(M, mu, nw)
            for c in range(4):
                dv[c] = 1.0 if c == 3 else 0.0
            for p in range(nw):
                for c in range(3):
                    dv[c] -= A[W[p], c] * mu[p]
                dv[3] -= mu[p]
        else:  # G_W^T mu = e_r
            for p in range(4):
                for c in range(3):
                    M[c, p] = A[W[p], c]
                M[3, p] = 1.0
                mu[p] = 1.0 if p == 3 else 0.0
                dv[p] = 0.0
            ok = _solve(M, mu, 4)
        if not ok:
            return z[:3], z[3], False
        dn = math.sqrt(dv[0] ** 2 + dv[1] ** 2 + dv[2] ** 2 + dv[3] ** 2)
        if dn > 1e-8:  # e_r is a unit vector: dn is the sine of its angle to the rows of W
            for c in range(4):
                dv[c] /= dn
            amin = np.inf
            for i in range(m):
                amin = min(amin, _step(A, b, z, dv, W, nw, i))
            enter = -1
            for i in range(m):  # Bland: the first row within 1e-14 of the smallest step
                if _step(A, b, z, dv, W, nw, i) <= amin + 1e-14:
                    enter = i
                    break
            if enter < 0 or amin == np.inf:  # unbounded, or lost to round-off
                return z[:3], z[3], False
            for c in range(4):
                z[c] += amin * dv[c]
            W[nw] = enter
            nw += 1
            continue
        leave = -1
        for t in range(nw):
            if mu[t] < -1e-11 and (leave < 0 or W[t] < W[leave]):
                leave = t
        if leave < 0:
            return z[:3], z[3], True
        for t in range(leave, nw - 1):
            W[t] = W[t + 1]
        nw -= 1
    return z[:3], z[3], False
