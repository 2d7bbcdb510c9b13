"""The verifier's distances to box obstacles: the boxes as arrays, the sphere's and the shape
polyhedron's signed distances to them.

Part of the independent verifier (``verify.py``), and like it sharing no code with the planner's
stages (corridor, trajectories, collision loop): the boxes, the shape polyhedron and the distances
are derived here again from the scene and the plan's samples, in numpy and python-fcl. The rotor
disk's distances are ``verify_disk``'s, the pairs measured come from ``verify_broad_phase``, the
mesh obstacles are ``verify_mesh``'s.

Conventions: world frame z-up, SI units, yaw in radians about z. A box obstacle has a centre, half
edges ``H`` and a yaw; a signed distance is the Euclidean distance outside and minus the depth
inside (negative = penetration).

The sphere's signed distance is exact, in numpy (signed point-to-box distance of the base minus
``r_S``). The shape polyhedron's (``shape_polyhedron_vertices``) is found in stages, each pruning
with bounds ``L <= signed distance <= U``; ``best`` is the smallest ``U`` known so far over the
near-task samples:

1. every (sample, obstacle) pair the broad phase keeps, numpy: ``U`` = signed distance of the
   vertices' centroid (a point of the polyhedron); ``L`` = the larger of that minus the vertices'
   radius about the centroid and the gap between the world bounding boxes (signed: minus the
   smallest overlap when they overlap; a translation by it separates the boxes, hence the
   shapes);
2. the pairs with ``L < max(best, -tol)``, numpy: ``U`` = smallest signed distance of a vertex,
   ``L`` = the gap of the polyhedron's bounding box in the obstacle's frame; then, for the pairs
   still in play, ``L`` = the largest gap over every axis of the separating-axis theorem (face
   normals of both, cross products of their edges). For an overlapping pair that is minus the
   exact penetration depth, so contacts are decided and measured here;
3. python-fcl's signed distance (``fcl.Convex`` vs ``fcl.Box``, GJK / EPA, clamped into
   ``[L, U]``), in increasing ``L`` while ``L < best`` (branch and bound), which settles the
   minimum where the closest features are not on a separating axis (a corner against an edge).

A grip repeats one shape: fcl results are cached per (obstacle, vertices).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import fcl
import numpy as np

PHI = 2.0 * np.pi * np.arange(3) / 3.0
"""Angles ``phi_i = 2 (i-1) pi / 3`` [rad] of the shape polyhedron's vertices about its axis."""
# Faces of the shape polyhedron, outward, as fcl wants them: [3, i, j, k, ...]. Vertices 0..2 are
# the upper triangle, 3..5 the lower one, both in counter-clockwise order seen from above.
PRISM_TRIANGLES = [(0, 1, 2), (3, 5, 4)] + [
    tri
    for i in range(3)
    for tri in ((i, 3 + i, (i + 1) % 3), ((i + 1) % 3, 3 + i, 3 + (i + 1) % 3))
]
PRISM_FACES = [x for tri in PRISM_TRIANGLES for x in (3, *tri)]


def yaw_rotation(psi: float) -> np.ndarray:
    """``R_psi`` (3, 3): rotation by ``psi`` [rad] about z. The verifier's own copy of
    ``frames.yaw_matrix``, on purpose: it shares no code with the planner it checks."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


_Values = np.ndarray | float
"""An array or a number (the arguments of ``box_sdf`` broadcast together)."""


def point_box_signed_distance(
    points: np.ndarray, center: np.ndarray, half: np.ndarray, yaw: float
) -> np.ndarray:
    """Signed distance [m] of points (..., 3) to the box ``center`` (3,), half edges ``half`` (3,),
    rotated by ``yaw`` [rad] about z: the Euclidean distance outside, minus the depth inside."""
    d = np.asarray(points, float) - np.asarray(center, float)
    h = np.asarray(half, float)
    return box_sdf(d[..., 0], d[..., 1], d[..., 2], math.cos(yaw), math.sin(yaw), h[0], h[1], h[2])


def box_sdf(
    dx: _Values,
    dy: _Values,
    dz: _Values,
    cos: _Values,
    sin: _Values,
    hx: _Values,
    hy: _Values,
    hz: _Values,
) -> np.ndarray:
    """Signed distance of the offsets ``(dx, dy, dz) = p - c`` [m] to boxes of half edges
    ``(hx, hy, hz)`` turned by ``(cos, sin)`` of their yaw; every argument broadcasts."""
    qx = np.abs(cos * dx + sin * dy) - hx  # |R^T (p - c)| - h, per axis
    qy = np.abs(cos * dy - sin * dx) - hy
    qz = np.abs(dz) - hz
    ox, oy, oz = np.maximum(qx, 0.0), np.maximum(qy, 0.0), np.maximum(qz, 0.0)
    sdf: np.ndarray = np.sqrt(ox * ox + oy * oy + oz * oz) + np.minimum(
        np.maximum(np.maximum(qx, qy), qz), 0.0
    )
    return sdf


class Boxes:
    """The obstacles as arrays: centres ``C`` (n, 3), half edges ``H`` (n, 3), yaws and their
    cosines and sines (n,), world bounding boxes ``lo``, ``hi`` (n, 3), the same four axis-major
    (``CT``, ``HT``, ``loT``, ``hiT``, (3, n)), and fcl objects made when first asked for."""

    def __init__(self, obstacles: Sequence[Any]):
        self.names = [o.name for o in obstacles]
        self.C = np.array([o.center for o in obstacles], float).reshape(-1, 3)
        self.H = 0.5 * np.array([o.size for o in obstacles], float).reshape(-1, 3)
        self.yaw = np.array([o.yaw for o in obstacles], float)
        self.cos, self.sin = np.cos(self.yaw), np.sin(self.yaw)
        ac, as_ = np.abs(self.cos), np.abs(self.sin)
        ext = np.stack(
            [
                ac * self.H[:, 0] + as_ * self.H[:, 1],
                as_ * self.H[:, 0] + ac * self.H[:, 1],
                self.H[:, 2],
            ],
            axis=1,
        )  # half extents of the world bounding boxes
        self.lo, self.hi = self.C - ext, self.C + ext
        # Axis-major copies (3, n): a gather of one axis's values is a 1-D take.
        self.CT, self.HT = np.ascontiguousarray(self.C.T), np.ascontiguousarray(self.H.T)
        self.loT, self.hiT = np.ascontiguousarray(self.lo.T), np.ascontiguousarray(self.hi.T)
        self._fcl: dict[int, fcl.CollisionObject] = {}

    def __len__(self) -> int:
        return len(self.names)

    def fcl(self, j: int) -> fcl.CollisionObject:
        obj = self._fcl.get(j)
        if obj is None:
            obj = fcl.CollisionObject(
                fcl.Box(*(2.0 * self.H[j])), fcl.Transform(yaw_rotation(self.yaw[j]), self.C[j])
            )
            self._fcl[j] = obj
        return obj


def sdf_pairs(P: np.ndarray, boxes: Boxes, j: np.ndarray) -> np.ndarray:
    """Signed distances [m] of the points ``P`` (..., 3) to the boxes ``j`` (...) (broadcasting)."""
    C, H = boxes.CT, boxes.HT  # per axis: 1-D gathers, the same differences as ``P - C[j]``
    return box_sdf(
        P[..., 0] - C[0][j],
        P[..., 1] - C[1][j],
        P[..., 2] - C[2][j],
        boxes.cos[j],
        boxes.sin[j],
        H[0][j],
        H[1][j],
        H[2][j],
    )


def shape_polyhedron_vertices(
    p_B: np.ndarray, p_E: np.ndarray, yaw: np.ndarray, r_S: float, l_C: float
) -> np.ndarray:
    """Vertices (N, 6, 3) [m] of the shape polyhedron: the upper triangle (rotor disk of radius
    ``r_S`` about the base ``p_B``) then the lower one (``l_C`` about and ``l_C`` below the
    end-effector ``p_E``), both turned by ``yaw`` (N,) [rad]."""
    p_B = np.atleast_2d(p_B)
    p_E = np.atleast_2d(p_E)
    ang = np.asarray(yaw, float)[:, None] + PHI[None, :]  # (N, 3)
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], axis=2)  # (N, 3, 3)
    upper = p_B[:, None, :] + r_S * ring
    lower = p_E[:, None, :] + l_C * ring + np.array([0.0, 0.0, -l_C])
    return np.concatenate([upper, lower], axis=1)


def _least(x: np.ndarray) -> np.ndarray:
    """The minimum of ``x`` (..., n) over its last axis, a column at a time: numpy's reduction
    over a short last axis runs a loop per row (a third of the collision check's time at 2,000
    pairs of 6 vertices); a minimum is exact, so the order does not change it."""
    out = x[..., 0].copy()
    for i in range(1, x.shape[-1]):
        np.minimum(out, x[..., i], out=out)
    return out


def _most(x: np.ndarray) -> np.ndarray:
    """The maximum of ``x`` (..., n) over its last axis, a column at a time (see ``_least``)."""
    out = x[..., 0].copy()
    for i in range(1, x.shape[-1]):
        np.maximum(out, x[..., i], out=out)
    return out


def _least_rows(x: np.ndarray) -> np.ndarray:
    """The minimum of an axis-major ``x`` (n, ...) over its first axis (exact in any order)."""
    out: np.ndarray = np.minimum.reduce(x, axis=0)
    return out


def _most_rows(x: np.ndarray) -> np.ndarray:
    """The maximum of an axis-major ``x`` (n, ...) over its first axis (exact in any order)."""
    out: np.ndarray = np.maximum.reduce(x, axis=0)
    return out


def _box_frame_bounds(
    W: np.ndarray,
    C: np.ndarray,
    H: np.ndarray,
    cos: np.ndarray,
    sin: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``lower <= signed distance <= upper`` [m] of c (polyhedron, box) pairs: vertices
    ``W`` (3, 6, c) (axis-major: axis, vertex, pair), and per pair a box: centre ``C`` (3, c),
    half edges ``H`` (3, c), yaw ``cos``, ``sin`` (c,).

    ``upper``: the smallest signed point-to-box distance of a vertex (a vertex at depth ``d`` needs
    a translation of at least ``d`` to leave the box). ``lower``: the gaps along the box's three
    axes between the projection intervals (negative: their overlap; a translation by the overlap
    along an axis separates the shapes), combined into the Euclidean gap of the polyhedron's
    bounding box in the box frame when one is positive, their largest otherwise.

    Axis-major so that every operation is one pass over the pairs (per-pair values against
    (c, 6) rows loop over rows of 6); the same operations as pair-major, so the same bits.
    """
    Vx, Vy, Vz = W[0], W[1], W[2]  # (6, c) each
    c, s = cos, sin
    dx, dy, dz = Vx - C[0], Vy - C[1], Vz - C[2]
    lx, ly, lz = c * dx + s * dy, c * dy - s * dx, dz  # vertices in the box frame
    hx, hy, hz = H[0], H[1], H[2]
    qx, qy, qz = np.abs(lx) - hx, np.abs(ly) - hy, np.abs(lz) - hz
    ox, oy, oz = np.maximum(qx, 0.0), np.maximum(qy, 0.0), np.maximum(qz, 0.0)
    upper = _least_rows(
        np.sqrt(ox * ox + oy * oy + oz * oz) + np.minimum(np.maximum(np.maximum(qx, qy), qz), 0.0)
    )
    gx = np.maximum(_least_rows(lx) - hx, -hx - _most_rows(lx))
    gy = np.maximum(_least_rows(ly) - hy, -hy - _most_rows(ly))
    gz = np.maximum(_least_rows(lz) - hz, -hz - _most_rows(lz))
    sep = (gx > 0.0) | (gy > 0.0) | (gz > 0.0)
    px, py, pz = np.maximum(gx, 0.0), np.maximum(gy, 0.0), np.maximum(gz, 0.0)
    lower = np.where(sep, np.sqrt(px * px + py * py + pz * pz), np.maximum(np.maximum(gx, gy), gz))
    return lower, upper


def _separating_axes(
    W: np.ndarray, cos: np.ndarray, sin: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The unit axes ``(nx, ny, nz)`` (15, c) of ``_separating_axes_lower`` for polyhedra ``W``
    (3, 6, c) (axis-major) and boxes of yaw ``cos``, ``sin`` (c,), and which of them are axes at
    all (``ok``: the cross product of parallel edges is none)."""
    Vx, Vy, Vz = W[0], W[1], W[2]
    nxt = [1, 2, 0]
    ax, ay, az = (Vx[3:6] - Vx[0:3], Vy[3:6] - Vy[0:3], Vz[3:6] - Vz[0:3])  # lateral edges
    bx, by, bz = (Vx[nxt] - Vx[0:3], Vy[nxt] - Vy[0:3], Vz[nxt] - Vz[0:3])  # top edges
    zero = np.zeros_like(ax)
    cc, ss = np.broadcast_to(cos, ax.shape), np.broadcast_to(sin, ax.shape)
    parts = [
        (ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx),
        (by, -bx, zero),
        (-az * ss, az * cc, ax * ss - ay * cc),  # lateral x box x axis [c, s, 0]
        (-az * cc, -az * ss, ax * cc + ay * ss),  # lateral x box y axis [-s, c, 0]
        (ay, -ax, zero),
    ]  # lateral x e_z
    nx, ny, nz = (np.concatenate([q[i] for q in parts], axis=0) for i in range(3))  # (15, c)
    norm = np.sqrt(nx * nx + ny * ny + nz * nz)
    ok = norm > 1e-9
    inv = 1.0 / np.where(ok, norm, 1.0)
    return nx * inv, ny * inv, nz * inv, ok


def _separating_axes_lower(
    V: np.ndarray,
    W: np.ndarray,
    C: np.ndarray,
    H: np.ndarray,
    cos: np.ndarray,
    sin: np.ndarray,
) -> np.ndarray:
    """A lower bound (c,) [m] on the signed distance of the pairs of ``_box_frame_bounds``
    (vertices ``V`` (c, 6, 3) and the same axis-major, ``W`` (3, 6, c); boxes ``C``, ``H`` (3, c),
    ``cos``, ``sin`` (c,)): the largest projection gap over the remaining axes of the
    separating-axis theorem for the polyhedron and the box (the box's axes, including the
    polyhedron's top/bottom normal e_z, are ``_box_frame_bounds``' part): the three side normals
    ``(L_i - U_i) x (U_j - U_i)``, ``j = i + 1``; the horizontal normals of the triangle edges,
    ``(U_j - U_i) x e_z``; and the lateral edges ``L_i - U_i`` crossed with each box axis. Over all
    these axes the largest (negative) gap of overlapping shapes is minus their penetration depth,
    exactly."""
    nx, ny, nz, ok = _separating_axes(W, cos, sin)
    c, s = cos, sin
    # The projections by the same matrix product as ever (BLAS: its rounding is its own).
    proj = np.matmul(np.stack([nx.T, ny.T, nz.T], axis=2), V.transpose(0, 2, 1))  # (c, 15, 6)
    p_lo, p_hi = np.ascontiguousarray(_least(proj).T), np.ascontiguousarray(_most(proj).T)
    centre = nx * C[0] + ny * C[1] + nz * C[2]
    radius = np.abs(nx * c + ny * s) * H[0] + np.abs(ny * c - nx * s) * H[1] + np.abs(nz) * H[2]
    gap = np.maximum(centre - radius - p_hi, p_lo - centre - radius)
    lower: np.ndarray = _most_rows(np.where(ok, gap, -np.inf))
    return lower


def _coarse_bounds(
    W: np.ndarray, boxes: Boxes, pk: np.ndarray, pj: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Stage 1: bounds ``(lower, upper)`` [m] of every pair ``(pk, pj)`` of polyhedra ``W``
    (3, 6, k) (axis-major) and boxes, from the centroid (a point of the polyhedron: ``upper``; the
    polyhedron lies within ``rad`` of it) and the gap of the world bounding boxes (signed: minus
    the smallest overlap when they overlap)."""
    centroid = W.mean(axis=1)  # (3, k)
    sq = (W - centroid[:, None, :]) ** 2
    rad = _most_rows(np.sqrt(sq[0] + sq[1] + sq[2]))
    cp = np.take(centroid, pk, axis=1)
    upper = box_sdf(
        cp[0] - boxes.CT[0][pj],
        cp[1] - boxes.CT[1][pj],
        cp[2] - boxes.CT[2][pj],
        boxes.cos[pj],
        boxes.sin[pj],
        boxes.HT[0][pj],
        boxes.HT[1][pj],
        boxes.HT[2][pj],
    )
    v_lo = np.take(_least_rows(W.transpose(1, 0, 2)), pk, axis=1)  # (3, c)
    v_hi = np.take(_most_rows(W.transpose(1, 0, 2)), pk, axis=1)
    g = [np.maximum(v_lo[a] - boxes.hiT[a][pj], boxes.loT[a][pj] - v_hi[a]) for a in range(3)]
    sep = (g[0] > 0.0) | (g[1] > 0.0) | (g[2] > 0.0)
    gap = np.where(
        sep,
        np.sqrt(sum(np.maximum(x, 0.0) ** 2 for x in g)),
        np.maximum(np.maximum(g[0], g[1]), g[2]),
    )
    return np.maximum(upper - rad[pk], gap), upper


def _fine_bounds(
    V: np.ndarray,
    W: np.ndarray,
    boxes: Boxes,
    ks: np.ndarray,
    js: np.ndarray,
    lower0: np.ndarray,
    upper0: np.ndarray,
    best: float,
    tol: float,
    stats: dict[str, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Stage 2 for the pairs ``(ks, js)`` (polyhedra ``V`` (k, 6, 3), axis-major ``W``
    (3, 6, k)) whose stage-1 bounds ``lower0``, ``upper0`` leave them in play: ``(lower, upper,
    decided, best)``, the bounds in the box frame, then every separating axis for the pairs still
    below ``max(best, -tol)`` (``decided``: their negative ``lower`` is minus the exact
    penetration depth)."""
    CT, HT, cos, sin = boxes.CT, boxes.HT, boxes.cos, boxes.sin
    lower, upper = _box_frame_bounds(
        np.take(W, ks, axis=2), np.take(CT, js, axis=1), np.take(HT, js, axis=1), cos[js], sin[js]
    )
    lower = np.maximum(lower, lower0)
    upper = np.minimum(upper, upper0)
    best = min(best, float(upper.min()))
    sat = np.flatnonzero(lower < max(best, -tol))  # still in play: every separating axis
    if len(sat):
        k, j = ks[sat], js[sat]
        lower[sat] = np.maximum(
            lower[sat],
            _separating_axes_lower(
                V[k],
                np.take(W, k, axis=2),
                np.take(CT, j, axis=1),
                np.take(HT, j, axis=1),
                cos[j],
                sin[j],
            ),
        )
    stats["separating_axes"] += int(len(sat))
    decided = np.zeros(len(ks), dtype=bool)
    decided[sat] = True
    return lower, upper, decided, best


class _ConvexQueries:
    """fcl's signed distance (GJK / EPA) of shape polyhedra ``V`` (k, 6, 3) to boxes, each
    (obstacle, vertices) asked once (the grip repeats one shape many times)."""

    def __init__(self, V: np.ndarray, boxes: Boxes, stats: dict[str, int]) -> None:
        self.V, self.boxes, self.stats = V, boxes, stats
        self.request = fcl.DistanceRequest(enable_signed_distance=True)
        self.convex: dict[int, fcl.CollisionObject] = {}
        self.cache: dict[tuple[int, bytes], float] = {}

    def distance(self, k: int, j: int) -> float:
        key = (j, np.round(self.V[k], 12).tobytes())
        dist = self.cache.get(key)
        if dist is None:
            obj = self.convex.get(k)
            if obj is None:
                obj = fcl.CollisionObject(
                    fcl.Convex(self.V[k], len(PRISM_TRIANGLES), PRISM_FACES), fcl.Transform()
                )
                self.convex[k] = obj
            dist = float(fcl.distance(obj, self.boxes.fcl(j), self.request, fcl.DistanceResult()))
            self.stats["fcl_queries"] += 1
            self.cache[key] = dist
        return dist


def _fcl_distances(
    queries: _ConvexQueries,
    ks: np.ndarray,
    js: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    best: float,
) -> tuple[dict[int, float], float]:
    """Stage 3: fcl's distances of the pairs ``(ks, js)``, clamped to their bounds, where they may
    lower ``best`` (branch and bound, in increasing ``lower``); returns
    ``({pair: distance}, best)``."""
    done: dict[int, float] = {}

    def compute(i: int) -> float:
        dist = queries.distance(int(ks[i]), int(js[i]))
        done[i] = min(max(dist, float(lower[i])), float(upper[i]))
        return done[i]

    # Branch and bound for the minimum: a pair whose lower bound reaches the best known distance
    # cannot lower it.
    for i in np.argsort(lower, kind="stable"):
        if lower[i] >= best:
            break
        best = min(best, compute(int(i)))
    # No pair may touch undecided: one with ``lower < -tol`` had it below ``max(best, -tol)`` before
    # stage 2's separating axes (which only raise it), so it went through them and is ``decided``.
    return done, best


def polyhedron_distances(
    V: np.ndarray,
    boxes: Boxes,
    pk: np.ndarray,
    pj: np.ndarray,
    best: float,
    tol: float,
    stats: dict[str, int],
    W: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Signed distances (c,) [m] of the pairs ``(pk, pj)`` of shape polyhedra (vertices ``V``
    (k, 6, 3); ``W`` the same axis-major, (3, 6, k), when the caller has it) and boxes, exact
    wherever they may be below ``best`` (a distance known to be reached) or below ``-tol`` (upper
    bounds elsewhere), and the new ``best``: stages 1 to 3 of the module docstring."""
    if W is None:  # axis-major (3, 6, k): see _box_frame_bounds
        W = np.ascontiguousarray(V.transpose(2, 1, 0))
    lower0, upper0 = _coarse_bounds(W, boxes, pk, pj)
    best = min(best, float(upper0.min(initial=math.inf)))
    dm = upper0.copy()
    stats["pairs"] += int(upper0.size)
    # Stage 2, pairs that may matter for the minimum or may touch: tighter numpy bounds.
    sel = np.flatnonzero(lower0 < max(best, -tol))
    stats["refined"] += int(len(sel))
    if not len(sel):
        return dm, best
    ks, js = pk[sel], pj[sel]
    lower, upper, decided, best = _fine_bounds(
        V, W, boxes, ks, js, lower0[sel], upper0[sel], best, tol, stats
    )
    dm[sel] = upper
    # With every axis, a negative bound is minus the exact penetration depth: those pairs are
    # decided (and their depth known) without fcl.
    overlap = decided & (lower < 0.0)
    dm[sel[overlap]] = lower[overlap]
    queries = _ConvexQueries(V, boxes, stats)
    done, best = _fcl_distances(queries, ks, js, lower, upper, best)
    for i, dist in done.items():
        dm[sel[i]] = dist
    return dm, best
