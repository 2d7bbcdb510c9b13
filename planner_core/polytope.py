"""Convex polytopes in half-space form, ``P = {x : A x <= b}``, with the few operations the
corridor, the trajectory QP and the studio need.

Conventions: a row ``(a, b)`` of ``(A, b)`` means ``a . x <= b``; points and lengths in [m].
Every distance-like quantity (``margin``, ``shrink``, tolerances) is measured in metres
along each row's unit normal, whatever the scale of the rows.

Two Chebyshev-ball solvers are provided: ``method="highs"`` (``scipy.optimize.linprog``, the
reference) and ``method="active_set"``, a small exact primal active-set (simplex) method for
this four-variable LP, compiled (``polytope_kernel``), a few microseconds against about 1.7 ms
for a ``linprog`` call (mostly its Python set-up). The corridor uses the second; the tests
check that both agree. ``pruned()`` is compiled too; the kernels are imported on first use,
so importing this module does not load numba.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Polytope"]

_ZERO_ROW = 1e-12  # rows with ||a|| below this are treated as 0 . x <= b


def _as_points(p: np.ndarray) -> tuple[np.ndarray, bool]:
    """``(n, 3)`` float view of ``p`` and whether ``p`` was a single point ``(3,)``."""
    p = np.asarray(p, dtype=float)
    if p.shape == (3,):
        return p[None, :], True
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (3,) or (n, 3), got {p.shape}")
    return p, False


@dataclass(frozen=True, eq=False)
class Polytope:
    """The convex set ``{x in R^3 : A x <= b}``.

    ``A`` has shape ``(m, 3)``, ``b`` shape ``(m,)``; both are stored as read-only float copies.
    Rows need not be normalised (``normalized()`` makes them unit normals; the corridor and
    ``box`` always return unit rows). ``m = 0`` is the whole space.
    """

    A: np.ndarray
    b: np.ndarray
    _norms: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        A = np.array(self.A, dtype=float, copy=True)
        if A.size == 0:
            A = np.zeros((0, 3))
        if A.ndim != 2 or A.shape[1] != 3:
            raise ValueError(f"A must have shape (m, 3), got {A.shape}")
        b = np.array(self.b, dtype=float, copy=True).reshape(-1)
        if A.shape[0] != b.shape[0]:
            raise ValueError(f"A has {A.shape[0]} rows but b has {b.shape[0]} entries")
        if not (np.isfinite(A).all() and np.isfinite(b).all()):
            raise ValueError("A and b must be finite")
        norms = np.linalg.norm(A, axis=1)
        for arr in (A, b, norms):
            arr.setflags(write=False)
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "b", b)
        object.__setattr__(self, "_norms", norms)

    # ----------------------------------------------------------------- constructors
    @classmethod
    def box(cls, lo: np.ndarray, hi: np.ndarray) -> "Polytope":
        """Axis-aligned box ``lo <= x <= hi`` [m]; rows ``+e_x, +e_y, +e_z, -e_x, -e_y, -e_z``."""
        lo = np.asarray(lo, dtype=float).reshape(3)
        hi = np.asarray(hi, dtype=float).reshape(3)
        if np.any(lo > hi):
            raise ValueError(f"box needs lo <= hi, got lo={lo}, hi={hi}")
        eye = np.eye(3)
        return cls(np.vstack([eye, -eye]), np.concatenate([hi, -lo]))

    # ----------------------------------------------------------------- basic queries
    @property
    def n_rows(self) -> int:
        """Number of half-spaces ``m``."""
        return int(self.A.shape[0])

    @property
    def row_norms(self) -> np.ndarray:
        """``||a_i||`` for every row, shape ``(m,)``."""
        return self._norms

    def _safe_norms(self) -> np.ndarray:
        return np.where(self._norms > _ZERO_ROW, self._norms, 1.0)

    def residuals(self, p: np.ndarray) -> np.ndarray:
        """Signed distances ``(b_i - a_i . p) / ||a_i||`` [m], shape ``(m,)`` or ``(n, m)``.

        Positive inside a half-space. Zero rows give ``b_i`` (their truth value's sign).
        """
        pts, single = _as_points(p)
        r: np.ndarray = (self.b[None, :] - pts @ self.A.T) / self._safe_norms()[None, :]
        return r[0] if single else r

    def contains(self, p: np.ndarray, tol: float = 1e-9) -> bool | np.ndarray:
        """Whether ``A p <= b`` within ``tol`` [m] (along each unit normal).

        ``p`` of shape ``(3,)`` gives a bool, ``(n, 3)`` a bool array of shape ``(n,)``.
        """
        pts, single = _as_points(p)
        if self.n_rows == 0:
            out = np.ones(pts.shape[0], dtype=bool)
        else:
            out = np.all(self.residuals(pts) >= -tol, axis=1)
        return bool(out[0]) if single else out

    def margin(self, p: np.ndarray) -> float | np.ndarray:
        """``min_i (b_i - a_i . p) / ||a_i||`` [m]: for a point inside, its distance to the boundary
        (the radius of the largest ball about ``p`` inside ``P``); negative outside. ``+inf`` for
        ``m = 0``. Vectorised like ``contains``.
        """
        pts, single = _as_points(p)
        if self.n_rows == 0:
            out = np.full(pts.shape[0], np.inf)
        else:
            out = self.residuals(pts).min(axis=1)
        return float(out[0]) if single else out

    # ----------------------------------------------------------------- derived polytopes
    def normalized(self) -> "Polytope":
        """The same set with unit row normals. Rows ``0 . x <= b`` with ``b >= 0`` (always true)
        are dropped; with ``b < 0`` (the empty set) they are kept as they are."""
        n = self._norms
        zero = n <= _ZERO_ROW
        keep = ~zero | (self.b < 0)
        scale = np.where(zero, 1.0, n)
        return Polytope(self.A[keep] / scale[keep, None], self.b[keep] / scale[keep])

    def intersect(self, other: "Polytope") -> "Polytope":
        """``P ∩ Q``: the rows of both, stacked (no redundancy removal)."""
        return Polytope(np.vstack([self.A, other.A]), np.concatenate([self.b, other.b]))

    def shrink(self, d: float | np.ndarray) -> "Polytope":
        """Move every face inward by ``d`` [m] (scalar or one value per row): ``b - d ||a||``.

        For a scalar ``d >= 0`` this is the set of centres of balls of radius ``d`` inside ``P``
        (the Minkowski erosion), exactly, for any polytope in half-space form.
        """
        d = np.broadcast_to(np.asarray(d, dtype=float), self.b.shape)
        return Polytope(self.A, self.b - d * self._norms)

    def translated(self, t: np.ndarray) -> "Polytope":
        """``P + t``."""
        t = np.asarray(t, dtype=float).reshape(3)
        return Polytope(self.A, self.b + self.A @ t)

    # ----------------------------------------------------------------- Chebyshev ball
    def chebyshev_ball(
        self, method: str = "highs", start: np.ndarray | None = None
    ) -> tuple[np.ndarray, float]:
        """Centre and radius [m] of the largest ball inside ``P``: ``max r`` s.t.
        ``a_i . c + ||a_i|| r <= b_i``, with ``r`` free.

        A negative radius means ``P`` is empty; ``-r`` is then the smallest amount by which every
        face must be pushed out for ``P`` to become non-empty. Raises ``ValueError`` when ``P``
        contains arbitrarily large balls (unbounded in every direction of some cone).

        ``method="highs"`` uses ``scipy.optimize.linprog``; ``method="active_set"`` uses the exact
        in-house active-set method, started at ``start`` (any point; default the origin). When
        the maximiser is not unique the two may return different centres of the same radius.
        """
        if self.n_rows == 0:
            raise ValueError("the whole space has no Chebyshev ball")
        if method == "highs":
            return self._chebyshev_highs()
        if method == "active_set":
            return _chebyshev_active_set(self.A, self.b, self._norms, start)
        raise ValueError(f"unknown method {method!r}")

    def _chebyshev_highs(self) -> tuple[np.ndarray, float]:
        from scipy.optimize import (
            linprog,
        )  # the corridor's path needs no HiGHS: kept off the import

        G = np.hstack([self.A, self._norms[:, None]])
        res = linprog(
            c=np.array([0.0, 0.0, 0.0, -1.0]),
            A_ub=G,
            b_ub=self.b,
            bounds=[(None, None)] * 4,
            method="highs",
        )
        if res.status == 3:
            raise ValueError("polytope contains arbitrarily large balls (unbounded)")
        if res.status != 0:
            raise ValueError(f"Chebyshev LP failed: {res.message}")
        x = res.x
        assert x is not None  # status 0: HiGHS found the optimum
        return np.asarray(x[:3], dtype=float), float(x[3])

    # ----------------------------------------------------------------- vertices, mesh
    def vertices(self, interior_point: np.ndarray | None = None, tol: float = 1e-9) -> np.ndarray:
        """The vertices ``(k, 3)`` [m] of a bounded, full-dimensional ``P``.

        Uses ``scipy.spatial.HalfspaceIntersection``, which needs a point strictly inside: the
        given ``interior_point`` when it is at least ``1e-4`` [m] inside (a point nearer the
        boundary makes qhull's dual points huge and its precision poor), else the Chebyshev
        centre. Vertices that agree within ``tol`` [m] in every coordinate (several planes
        through one point) are merged. Raises ``ValueError`` when ``P`` is empty, flat (no
        interior) or unbounded.
        """
        return self.normalized()._vertices_and_point(interior_point, tol)[0]

    def _vertices_and_point(
        self, interior_point: np.ndarray | None, tol: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """``vertices()`` for unit rows, and the interior point qhull was given."""
        from scipy.spatial import QhullError  # scipy.spatial costs 0.2 s to import: only here

        if self.n_rows < 4:
            raise ValueError("a bounded polytope in R^3 needs at least 4 half-spaces")
        hint = (
            None if interior_point is None else np.asarray(interior_point, dtype=float).reshape(3)
        )
        if hint is not None and self.margin(hint) >= 1e-4:
            try:
                return self._vertices_from(hint, tol), hint
            except (QhullError, ValueError):
                pass
        c, r = self.chebyshev_ball(method="active_set", start=hint)
        if r <= 1e-9:
            raise ValueError(f"polytope has no interior (Chebyshev radius {r:.3g} m)")
        try:
            return self._vertices_from(c, tol), c
        except QhullError as exc:  # pragma: no cover - qhull failures are rare and opaque
            raise ValueError(f"half-space intersection failed: {str(exc).splitlines()[0]}") from exc

    def _vertices_from(self, x0: np.ndarray, tol: float) -> np.ndarray:
        from scipy.spatial import HalfspaceIntersection

        halfspaces = np.hstack([self.A, -self.b[:, None]])
        pts = HalfspaceIntersection(halfspaces, x0).intersections
        if not np.all(np.isfinite(pts)) or np.abs(pts).max(initial=0.0) > 1e9:
            raise ValueError("polytope is unbounded")
        return _dedupe(pts, tol)

    def bounding_box(
        self, interior_point: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding box ``(lo, hi)`` [m] of the vertices."""
        v = self.vertices(interior_point)
        return v.min(axis=0), v.max(axis=0)

    def mesh(self, interior_point: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """A triangle mesh of the boundary for drawing: ``(vertices (k, 3), faces (f, 3) int)``,
        every triangle ordered counter-clockwise seen from outside (normal pointing outward)."""
        from scipy.spatial import ConvexHull

        v = self.vertices(interior_point)
        hull = ConvexHull(v)
        v = v[hull.vertices]
        remap = np.full(len(hull.points), -1, dtype=int)
        remap[hull.vertices] = np.arange(len(hull.vertices))
        faces = remap[hull.simplices]
        centre = v.mean(axis=0)
        p0, p1, p2 = v[faces[:, 0]], v[faces[:, 1]], v[faces[:, 2]]
        normal = np.cross(p1 - p0, p2 - p0)
        inward = np.einsum("ij,ij->i", normal, (p0 + p1 + p2) / 3.0 - centre) < 0
        faces[inward] = faces[inward][:, [0, 2, 1]]
        return v, faces

    def pruned(self, interior_point: np.ndarray | None = None) -> "Polytope":
        """The same set without redundant rows (unit rows): a row is kept when at least three
        distinct vertices lie on its plane (within 1e-7 m), i.e. when it supports a facet; of
        identical rows only the first. The vertices are those of every triple of planes
        (compiled: ``polytope_kernel.prune_rows``).

        Safe by check: the kept rows must bound a set whose vertices satisfy every dropped row
        (within 1e-9 m), else nothing is dropped. Returns ``self.normalized()`` unchanged when
        the set is empty, flat or unbounded. ``interior_point`` is accepted for compatibility
        and not needed.
        """
        from .polytope_kernel import prune_rows

        P = self.normalized()
        keep = np.ones(P.n_rows, dtype=bool)
        # writable copies: numba compiles (and caches) one version per array kind
        if (
            P.n_rows < 4
            or not prune_rows(np.array(P.A), np.array(P.b), 0, P.n_rows, keep)
            or keep.all()
        ):
            return P
        return Polytope(P.A[keep], P.b[keep])


def _dedupe(pts: np.ndarray, tol: float) -> np.ndarray:
    """Drop every point within ``tol`` (in every coordinate) of an earlier one (tens of points)."""
    if pts.shape[0] < 2:
        return np.asarray(pts, dtype=float).reshape(-1, 3)
    close = np.abs(pts[:, None, :] - pts[None, :, :]).max(axis=2) <= tol
    dup = np.triu(close, k=1).any(axis=0)
    return np.ascontiguousarray(pts[~dup], dtype=float)


def _chebyshev_active_set(
    A: np.ndarray,
    b: np.ndarray,
    norms: np.ndarray,
    start: np.ndarray | None,
) -> tuple[np.ndarray, float]:
    """Exact Chebyshev ball by the compiled primal active-set method (``polytope_kernel.chebyshev``)
    on the unit rows, started at ``start`` (default the origin); HiGHS when it gives up."""
    from .polytope_kernel import chebyshev

    ok = norms > _ZERO_ROW
    if not np.all(ok):
        if np.any(b[~ok] < 0):
            # 0 . x <= b < 0: empty whatever x; the LP with r free is unbounded below only
            # through those rows, and they do not involve r, so it is infeasible.
            raise ValueError("polytope has a row 0 . x <= b with b < 0 (empty)")
        A, b, norms = A[ok], b[ok], norms[ok]
    x0 = np.zeros(3) if start is None else np.array(start, dtype=float).reshape(3)
    c, r, done = chebyshev(
        np.ascontiguousarray(A / norms[:, None]), np.ascontiguousarray(b / norms), x0
    )
    if not done:  # unbounded, a singular working set or the iteration cap: HiGHS decides
        return Polytope(A, b)._chebyshev_highs()
    return c, float(r)
