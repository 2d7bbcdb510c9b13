"""Flight corridor (paper Sec. IV-B): convex cells around the base path, and the manipulation
polyhedra ("designed polyhedra") around each pick and place.

Moving stage: one convex polytope per path segment by the ellipsoid decomposition of Liu et al.
(2017), with what its users found missing added: the robot radius, a correct global box, and
a checked and repaired overlap between consecutive cells. Every returned polytope is a set of
safe positions of the robot's *centre* (the robot is a ball of radius ``robot_radius``).

Conventions: z-up world, metres; a half-space row ``(a, b)`` means ``a . x <= b``; every row
of the returned polytopes is a unit normal.

How one cell is built (``_fit_segment``, ``_cut``), for the segment ``p1 p2``:

1. Local points: the obstacle points inside the box aligned with the segment, ``local_box``
   across (half size) and ``local_box`` past each end, enlarged on every side by the clearance
   ``d = robot_radius + sqrt(3)/2 voxel``. Points outside the enlarged box are more than ``d``
   from the box, which is one of the cell's faces, so they can be ignored.
2. Ellipsoid: long semi-axis ``r1 = |p2 - p1| / 2`` along the segment, fixed (its tips are the
   path points). The short axes are first shrunk together (a spheroid) against the point that
   limits them most; the ellipsoid is turned about the segment so that point lies in the plane
   of the first two axes; then the third axis alone is made as long as the remaining points
   allow, never longer than ``r1``. After this no point is strictly inside.
3. Cutting: repeatedly take the remaining point ``q`` nearest in the ellipsoid's metric, take
   the plane through ``q`` tangent to the scaled ellipsoid, shrink it by ``d`` (so every robot
   centre in the cell keeps ``d`` from ``q``), and drop every point at least ``d`` beyond the
   shrunk plane; stop when no point remains. Then the local box faces and the room's faces
   (``bounds_min``, ``bounds_max`` shrunk by ``robot_radius``) are added.

Protected set and deficit. The shrunk plane must keep a *protected set* ``K`` inside: the
segment itself, plus (after an overlap repair) a ball of radius ``overlap_radius`` about a
shared path point. ``K`` is the convex hull of two balls (radii 0 or ``overlap_radius``) at the
segment's ends. When the shrunk tangent plane would cut ``K``, it is replaced by the plane
facing ``q`` from its closest point in ``K``, shrunk by ``d``: that plane contains ``K`` whenever
``dist(q, K) >= d`` (projection onto a convex set), so no safety is lost. Only when
``dist(q, K) < d`` -- the segment (or the ball) itself passes closer than ``d`` to an obstacle
point -- no conservative plane exists; the plane is then put through the closest point of ``K``
and the shortfall ``d - dist(q, K)`` is recorded as the cell's ``deficit``. Faces of the room
are treated alike (a face moved out to ``K`` records how far). So a cell guarantees every
obstacle point (voxel centre) a distance of at least ``d - deficit`` from every point of the
cell, and the robot stays ``robot_radius - deficit`` inside the room; ``deficit == 0`` is the
full guarantee. The caller decides what a positive deficit means (the verifier still checks).

Overlap check and repair. Consecutive cells share a path point ``p``. The radius of the largest
ball in their intersection (an LP, the Chebyshev ball) must be at least ``overlap_radius``.
Where it is not, both cells are rebuilt with the ball ``B(p, overlap_radius)`` added to their
protected sets (same ellipsoid, same points, same order), so the ball lies in both and the
overlap is at least ``overlap_radius`` by construction. The repair is accepted only if neither
cell's deficit grows, i.e. the ball keeps the full clearance from every obstacle point;
otherwise ``PlanningError("corridor", ...)`` names the path point. Rebuilding a cell can thin
its other overlap; pairs are re-checked until none fails (each pair is repaired at most once).
The repair needs the shared path point to keep ``d + overlap_radius`` from the obstacle points
(roughly): a path searched on a grid inflated by just ``d`` can fail it in a tight passage.

Cost (2-core machine, shared with other jobs): 6 segments among 4,500 to 8,000 points, one
repair included, 5 to 8 ms; without ``prune`` 4.5 to 6 ms. Per segment about 0.25 ms for the
local points and the ellipsoid, 0.2 ms for the cutting, 0.3 ms for pruning (qhull); 0.15 ms per
overlap LP (the in-house active-set solver; ``linprog`` costs 1.4 ms). Solid obstacles cost in
proportion to their voxel count: ``surface_points`` keeps only their surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import PlanningError
from .polytope import Polytope

__all__ = ["CorridorCell", "decompose", "manipulation_polytope", "clearance_certificate", "surface_points"]

_R_FLOOR = 1e-6  # smallest ellipsoid semi-axis [m]


@dataclass(frozen=True, eq=False)
class CorridorCell:
    """One corridor cell: the polytope of safe robot-centre positions around one path segment.

    ``polytope``: unit-row ``A x <= b`` [m]. ``segment``: ``(2, 3)`` end points [m], both inside.
    ``deficit`` [m]: how much of the clearance ``robot_radius + sqrt(3)/2 voxel`` could not be
    guaranteed (0 when the shrink was fully applied). ``overlap_radius_next`` [m]: radius of the
    largest ball in the intersection with the next cell (``None`` for the last cell).
    ``repaired``: whether the cell was rebuilt to widen an overlap.
    """

    polytope: Polytope
    segment: np.ndarray
    deficit: float
    overlap_radius_next: float | None
    repaired: bool = False


# --------------------------------------------------------------------------- geometry helpers
def _perpendicular(u: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to unit ``u``, horizontal when ``u`` is not vertical."""
    w = np.array([-u[1], u[0], 0.0])  # e_z x u
    if w[0] * w[0] + w[1] * w[1] < 0.01:
        w = np.array([0.0, -u[2], u[1]])  # e_x x u
    return w / math.sqrt(float(w @ w))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@dataclass(frozen=True)
class _Protected:
    """``K = conv(B(a, ra) ∪ B(b, rb))``, ``ra, rb >= 0``: the set a cell must contain."""

    a: np.ndarray
    ra: float
    b: np.ndarray
    rb: float

    def support(self, n: np.ndarray) -> float:
        """``max_{x in K} n . x`` for a unit ``n``."""
        return max(float(n @ self.a) + self.ra, float(n @ self.b) + self.rb)

    def supports(self, N: np.ndarray) -> np.ndarray:
        """``support`` for every unit row of ``N`` ``(m, 3)``."""
        return np.maximum(N @ self.a + self.ra, N @ self.b + self.rb)

    def closest(self, q: np.ndarray) -> tuple[np.ndarray, float]:
        """Closest point of ``K`` to ``q`` and the distance (0 and ``q`` itself when inside).

        Works in the plane through the axis and ``q``: the boundary is an arc of each ball and
        the common tangent line between them, whose outward normal is ``m = (-c, sqrt(1-c^2))``
        with ``c = (rb - ra)/L`` (axial, radial coordinates).
        """
        a, b, ra, rb = self.a, self.b, self.ra, self.rb
        ab = b - a
        L = math.sqrt(float(ab @ ab))
        if L <= abs(ra - rb) + 1e-15:  # one ball holds the other
            centre, rad = (a, ra) if ra >= rb else (b, rb)
            return _closest_on_ball(q, centre, rad)
        u = ab / L
        rel = q - a
        s = float(rel @ u)
        radial = rel - s * u
        w = math.sqrt(float(radial @ radial))
        v = radial / w if w > 1e-15 else _perpendicular(u)
        c = (rb - ra) / L
        sq = math.sqrt(max(1.0 - c * c, 0.0))
        tau = s * sq + w * c  # coordinate along the tangent line, from the tangent point on ball a
        if tau < 0.0:
            return _closest_on_ball(q, a, ra)
        if tau > L * sq:
            return _closest_on_ball(q, b, rb)
        signed = -c * s + sq * w - ra
        if signed <= 0.0:
            return q.copy(), 0.0
        m3 = -c * u + sq * v
        return q - signed * m3, signed


def _closest_on_ball(q: np.ndarray, centre: np.ndarray, rad: float) -> tuple[np.ndarray, float]:
    diff = q - centre
    dist = math.sqrt(float(diff @ diff))
    if dist <= rad:
        return q.copy(), 0.0
    return centre + diff * (rad / dist), dist - rad


def clearance_certificate(polytope: Polytope, points: np.ndarray) -> float:
    """A lower bound [m] on the distance between the polytope and the nearest of ``points``:
    ``min_q max_i (a_i . q - b_i)/||a_i||`` (each point is at least that far beyond some face).
    ``+inf`` without points; ``<= 0`` means no guarantee (a point may be inside)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if pts.shape[0] == 0:
        return math.inf
    return float((-polytope.residuals(pts)).max(axis=1).min())


# --------------------------------------------------------------------------- one segment
@dataclass(frozen=True, eq=False)
class _SegmentFit:
    """Everything about one segment that does not depend on the protected set."""

    p1: np.ndarray
    p2: np.ndarray
    centre: np.ndarray
    E: np.ndarray  # ellipsoid shape matrix: x in ellipsoid iff (x-c)^T E (x-c) <= 1
    e2: np.ndarray  # second ellipsoid axis (fallback normal)
    points_T: np.ndarray  # local obstacle points, (3, n)
    metric: np.ndarray  # their squared ellipsoid metric (n,): the cutting order
    box_A: np.ndarray
    box_b: np.ndarray
    box_corners_T: np.ndarray  # (3, 8)


def _fit_segment(p1: np.ndarray, p2: np.ndarray, obstacles_T: np.ndarray, local_box: float, d: float) -> _SegmentFit:
    """Local points and ellipsoid of the segment ``p1 p2`` (steps 1 and 2 of the module doc).

    Point sets are kept as ``(3, n)`` arrays: every per-point operation is then on contiguous
    rows, several times faster than on ``(n, 3)`` columns.
    """
    centre = 0.5 * (p1 + p2)
    seg = p2 - p1
    length = math.sqrt(float(seg @ seg))
    u = seg / length if length > 1e-12 else np.array([1.0, 0.0, 0.0])
    r1 = max(0.5 * length, _R_FLOOR)
    eb = _perpendicular(u)
    ec = _cross(u, eb)
    frame_T = np.stack([u, eb, ec])  # rows: the box axes
    half = np.array([r1 + local_box, local_box, local_box])

    # 1. local points (box enlarged by the clearance d)
    rel_T = obstacles_T - centre[:, None]
    loc_T = frame_T @ rel_T
    lim = half + d
    sel = np.abs(loc_T[0]) <= lim[0]
    sel &= np.abs(loc_T[1]) <= lim[1]
    sel &= np.abs(loc_T[2]) <= lim[2]
    Q_T = obstacles_T[:, sel]
    t, yb, zb = loc_T[:, sel]

    # 2. ellipsoid with the segment as fixed long axis: first both short axes (a spheroid)
    # against the point that limits them most, then the third axis alone
    along = (t / r1) ** 2
    within = along < 1.0
    r2, r3 = r1, r1
    e2 = eb
    if within.any():
        rho = np.sqrt(yb * yb + zb * zb)
        s_req = np.full(t.shape, np.inf)
        s_req[within] = rho[within] / np.sqrt(1.0 - along[within])
        k = int(np.argmin(s_req))
        if s_req[k] < r1:
            r2 = max(float(s_req[k]), _R_FLOOR)
            if rho[k] > 1e-12:
                e2 = (yb[k] * eb + zb[k] * ec) / rho[k]
    e3 = _cross(u, e2)
    R_T = np.stack([u, e2, e3])  # rows: the ellipsoid axes
    if within.any():
        # coordinates in the turned frame, from the box frame coordinates
        c2, c3 = float(e2 @ eb), float(e2 @ ec)
        y = c2 * yb + c3 * zb
        z = -c3 * yb + c2 * zb  # e3 = u x e2 = c2 ec - c3 eb in the (eb, ec) plane
        dd = 1.0 - along - (y / r2) ** 2
        cand = within & (dd > 1e-12)
        if cand.any():
            r3 = max(float(min(r1, np.min(np.abs(z[cand]) / np.sqrt(dd[cand])))), _R_FLOOR)
    radii = np.array([r1, r2, r3])
    E = (R_T.T / radii**2) @ R_T

    # 3. squared ellipsoid metric of every local point (the cutting order)
    v = (R_T @ (Q_T - centre[:, None])) / radii[:, None]
    metric = (v * v).sum(axis=0)

    box_A = np.vstack([frame_T, -frame_T])
    box_b = np.concatenate([frame_T @ centre + half, -(frame_T @ centre) + half])
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    corners_T = centre[:, None] + frame_T.T @ (signs * half).T
    return _SegmentFit(p1=p1, p2=p2, centre=centre, E=E, e2=e2, points_T=Q_T, metric=metric,
                       box_A=box_A, box_b=box_b, box_corners_T=corners_T)


def _cut(
    fit: _SegmentFit, K: _Protected, d: float, room_A: np.ndarray, room_b: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Half-spaces of one cell for protected set ``K`` (step 3): returns ``(A, b, deficit)``."""
    rows_A: list[np.ndarray] = []
    rows_b: list[float] = []
    deficit = 0.0
    rem_T = fit.points_T
    rem_metric = fit.metric
    while rem_metric.shape[0]:
        k = int(np.argmin(rem_metric))
        q = rem_T[:, k]
        nv = fit.E @ (q - fit.centre)
        nn = math.sqrt(float(nv @ nv))
        n = nv / nn if nn > 1e-15 else fit.e2
        b = float(n @ q) - d
        clear = d
        if K.support(n) > b + 1e-12:
            x_k, delta = K.closest(q)
            if delta > 1e-12:
                n = (q - x_k) / delta
                clear = min(d, delta)
                b = float(n @ q) - clear
            else:  # the obstacle point lies in K: no plane can separate them
                b = K.support(n)
                clear = float(n @ q) - b
        rows_A.append(n)
        rows_b.append(b)
        deficit = max(deficit, d - clear)
        keep = n @ rem_T < b + clear - 1e-12
        keep[k] = False
        rem_T = rem_T[:, keep]
        rem_metric = rem_metric[keep]
    # room faces that leave the whole local box inside are redundant (the cell is in the box)
    cut_box = (room_A @ fit.box_corners_T > room_b[:, None]).any(axis=1)
    room_A, room_b = room_A[cut_box], room_b[cut_box]
    A = np.vstack([np.asarray(rows_A).reshape(-1, 3), fit.box_A, room_A])
    bb = np.concatenate([np.asarray(rows_b, dtype=float), fit.box_b, room_b])
    nb = len(rows_b)
    nbox = fit.box_b.size
    h = K.supports(A[nb:])
    # box faces hold K by construction (local_box > overlap_radius); guard round-off only
    bb[nb:nb + nbox] = np.maximum(bb[nb:nb + nbox], h[:nbox])
    # room faces: moved out to K where needed, with a recorded deficit
    over = h[nbox:] - bb[nb + nbox:]
    if over.max(initial=0.0) > 0.0:
        deficit = max(deficit, float(over.max()))
        bb[nb + nbox:] = np.maximum(bb[nb + nbox:], h[nbox:])
    return A, bb, float(deficit)


# --------------------------------------------------------------------------- decomposition
def decompose(
    path: np.ndarray,
    obstacle_points: np.ndarray,
    bounds_min: np.ndarray,
    bounds_max: np.ndarray,
    robot_radius: float,
    voxel: float,
    local_box: float = 1.5,
    overlap_radius: float = 0.05,
    prune: bool = True,
) -> list[CorridorCell]:
    """Safe flight corridor around ``path``: one convex cell per segment (``k - 1`` cells).

    ``path`` ``(k, 3)`` [m], ``k >= 2``; ``obstacle_points`` ``(N, 3)`` [m] (occupied voxel
    centres, ``N`` may be 0); the room is ``bounds_min <= x <= bounds_max`` [m]; the robot is a
    ball of ``robot_radius`` [m]; ``voxel`` [m] is the edge of the voxels the points stand for.
    ``local_box`` [m] is the half size of the local obstacle box across the segment and its
    extension past each end; consecutive cells must share a ball of ``overlap_radius`` [m].
    ``prune`` drops redundant rows (fewer constraints for the trajectory QP).

    Each cell's polytope holds the robot's centre at ``robot_radius + sqrt(3)/2 voxel - deficit``
    or more from every obstacle point and ``robot_radius - deficit`` inside the room (see the
    module docstring). Raises ``PlanningError("corridor", ..., point=...)`` when an overlap
    cannot be repaired without losing clearance. Raises ``ValueError`` for malformed input.
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 3 or path.shape[0] < 2:
        raise ValueError(f"path must have shape (k, 3) with k >= 2, got {path.shape}")
    obs = np.asarray(obstacle_points, dtype=float)
    if obs.size == 0:
        obs = np.zeros((0, 3))
    if obs.ndim != 2 or obs.shape[1] != 3:
        raise ValueError(f"obstacle_points must have shape (N, 3), got {obs.shape}")
    lo = np.asarray(bounds_min, dtype=float).reshape(3)
    hi = np.asarray(bounds_max, dtype=float).reshape(3)
    if not all(np.isfinite(x).all() for x in (path, obs, lo, hi)):
        raise ValueError("path, obstacle points and bounds must be finite")
    if np.any(lo >= hi):
        raise ValueError(f"bounds_min must be below bounds_max, got {lo}, {hi}")
    if robot_radius < 0 or voxel < 0 or overlap_radius < 0:
        raise ValueError("robot_radius, voxel and overlap_radius must be non-negative")
    if local_box <= overlap_radius:
        raise ValueError("local_box must exceed overlap_radius")

    d = float(robot_radius) + 0.5 * math.sqrt(3.0) * float(voxel)
    room = Polytope.box(lo + robot_radius, hi - robot_radius) if np.all(hi - lo > 2 * robot_radius) else None
    if room is None:
        raise PlanningError("corridor", f"the room is narrower than the robot (radius {robot_radius:.3f} m)",
                            details={"bounds_min": lo.tolist(), "bounds_max": hi.tolist()})
    room_A, room_b = np.array(room.A), np.array(room.b)

    n_cells = path.shape[0] - 1
    obs_T = np.ascontiguousarray(obs.T)  # (3, N)
    fits = [_fit_segment(path[i], path[i + 1], obs_T, local_box, d) for i in range(n_cells)]
    # ball radius protected at the start / end of each cell (0: the bare segment)
    r_start = [0.0] * n_cells
    r_end = [0.0] * n_cells

    def build(i: int) -> tuple[Polytope, float]:
        K = _Protected(path[i], r_start[i], path[i + 1], r_end[i])
        A, b, deficit = _cut(fits[i], K, d, room_A, room_b)
        return Polytope(A, b), deficit

    cells = [build(i) for i in range(n_cells)]
    repaired = [False] * n_cells

    def overlap(i: int) -> float:
        inter = cells[i][0].intersect(cells[i + 1][0])
        return inter.chebyshev_ball(method="active_set", start=path[i + 1])[1]

    radii = [overlap(i) for i in range(n_cells - 1)]
    tol = 1e-9
    pending = [i for i in range(n_cells - 1) if radii[i] < overlap_radius - tol]
    while pending:
        i = pending.pop(0)
        if radii[i] >= overlap_radius - tol:
            continue
        p = path[i + 1]
        if r_end[i] >= overlap_radius and r_start[i + 1] >= overlap_radius:  # pragma: no cover
            raise PlanningError("corridor", "overlap repair did not widen the overlap", point=tuple(map(float, p)))
        before = (cells[i][1], cells[i + 1][1])
        r_end[i] = overlap_radius
        r_start[i + 1] = overlap_radius
        new_i, new_j = build(i), build(i + 1)
        if new_i[1] > before[0] + tol or new_j[1] > before[1] + tol:
            short = max(new_i[1] - before[0], new_j[1] - before[1])
            raise PlanningError(
                "corridor",
                f"cells {i} and {i + 1} overlap only by a ball of radius {max(radii[i], 0.0):.3f} m "
                f"(need {overlap_radius:.3f} m) at path point {i + 1}, and a ball of that radius "
                f"there is {short:.3f} m short of the clearance {d:.3f} m from the obstacles",
                point=tuple(float(x) for x in p),
                details={"cells": [i, i + 1], "overlap_radius": float(radii[i]),
                         "required": float(overlap_radius), "clearance_shortfall": float(short)},
            )
        cells[i], cells[i + 1] = new_i, new_j
        repaired[i] = repaired[i + 1] = True
        for j in (i - 1, i, i + 1):
            if 0 <= j < n_cells - 1:
                radii[j] = overlap(j)
                if radii[j] < overlap_radius - tol and j not in pending:
                    pending.append(j)

    out: list[CorridorCell] = []
    for i, (P, deficit) in enumerate(cells):
        if prune:
            P = P.pruned(interior_point=0.5 * (path[i] + path[i + 1]))
        seg = np.array([path[i], path[i + 1]])
        seg.setflags(write=False)
        worst = float(np.min(P.margin(seg)))
        if worst < -1e-9:  # pragma: no cover - guaranteed by construction; guard against bugs
            raise PlanningError("corridor", f"cell {i} does not contain its segment (by {-worst:.2e} m)",
                                point=tuple(float(x) for x in path[i]))
        out.append(CorridorCell(
            polytope=P, segment=seg, deficit=float(deficit),
            overlap_radius_next=float(radii[i]) if i < n_cells - 1 else None,
            repaired=repaired[i],
        ))
    return out


# --------------------------------------------------------------------------- manipulation stage
def manipulation_polytope(p_O: np.ndarray, yaw: float, w_min: np.ndarray, w_max: np.ndarray) -> Polytope:
    """Base positions ``p`` from which the object at ``p_O`` [m] lies in the revised workspace:
    ``w_min <= R_psi^T (p_O - p) <= w_max`` [m], ``R_psi`` the rotation about z by ``yaw`` [rad].

    Exact for every yaw (the paper's world-frame bounds ``R_psi w_min``, ``R_psi w_max`` are only
    right at multiples of 90 degrees). Six unit rows: first ``-R^T p <= w_max - R^T p_O``, then
    ``R^T p <= R^T p_O - w_min``.
    """
    p_O = np.asarray(p_O, dtype=float).reshape(3)
    w_min = np.asarray(w_min, dtype=float).reshape(3)
    w_max = np.asarray(w_max, dtype=float).reshape(3)
    if np.any(w_min > w_max):
        raise ValueError(f"w_min must not exceed w_max, got {w_min}, {w_max}")
    c, s = math.cos(yaw), math.sin(yaw)
    Rt = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # R_psi^T
    A = np.vstack([-Rt, Rt])
    b = np.concatenate([w_max - Rt @ p_O, Rt @ p_O - w_min])
    return Polytope(A, b)


def surface_points(points: np.ndarray, voxel: float) -> np.ndarray:
    """The voxel centres among ``points`` that have at least one of their six face neighbours
    free (the surface of the occupied set), in their original order.

    ``points`` must be centres of a regular grid of edge ``voxel`` [m] (else they are returned
    unchanged). Passing only the surface to ``decompose`` gives the same corridor far faster
    for solid obstacles, and loses no safety for a robot outside the obstacles: a robot ball
    that keeps ``robot_radius + sqrt(3)/2 voxel`` from every surface centre does not touch any
    surface voxel, and it cannot reach an inner voxel without crossing the surface.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if pts.shape[0] == 0 or voxel <= 0:
        return pts
    f = (pts - pts[0]) / voxel
    ijk = np.rint(f)
    if np.abs(f - ijk).max() > 1e-3:
        return pts
    ijk = ijk.astype(np.int64)
    ijk -= ijk.min(axis=0) - 1  # one cell of padding on every side
    shape = tuple(int(s) for s in ijk.max(axis=0) + 2)
    if shape[0] * shape[1] * shape[2] > 50_000_000:  # pragma: no cover - absurdly large grids
        return pts
    occ = np.zeros(shape, dtype=bool)
    i, j, k = ijk.T
    occ[i, j, k] = True
    inner = occ[i - 1, j, k] & occ[i + 1, j, k]
    inner &= occ[i, j - 1, k] & occ[i, j + 1, k]
    inner &= occ[i, j, k - 1] & occ[i, j, k + 1]
    return pts[~inner]
