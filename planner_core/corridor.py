"""Flight corridor (paper Sec. IV-B): convex cells around the base path, and the manipulation
polyhedra ("designed polyhedra") around each pick and place.

Moving stage: one convex polytope per path segment by the ellipsoid decomposition of Liu et al.
(2017), with what its users found missing added: the robot radius, a correct global box, and
a checked and repaired overlap between consecutive cells. Every returned polytope is a set of
safe positions of the robot's *centre* (the robot is a ball of radius ``robot_radius``).

Conventions: z-up world, metres; a half-space row ``(a, b)`` means ``a . x <= b``; every row
of the returned polytopes is a unit normal.

How one cell is built (compiled: ``corridor_kernel.cells``), for the segment ``p1 p2``:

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

Pruning. With ``prune`` a cell keeps only the rows that support a facet (three vertices or
more on the plane; ``polytope_kernel.prune_rows``, checked, all rows kept when the check
fails): the same set, fewer constraints for the trajectory QP. Overlaps are measured on the
pruned cells (the same sets, fewer rows), and only the overlaps of rebuilt cells are measured
again.

Cost (the 2-core machine, shared with other jobs; ``docs/performance.md``): the paper scenes,
10 to 18 segments among 6,000 to 11,000 points, about 1 to 3 ms per ``decompose`` of a whole
path set (the C++ reference DecompUtil takes 1 to 4 ms on the same inputs), of which the
cutting (point blocks, ellipsoids, planes) is about 60 %, pruning 10 % and the Python around
it (checks, the ``Polytope`` records) 25 %. Solid obstacles cost in proportion to their voxel
count: ``surface_points`` keeps only their surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from .corridor_kernel import cells, overlap_radii
from .errors import PlanningError, point_words
from .polytope import Polytope

__all__ = [
    "CorridorCell",
    "decompose",
    "manipulation_polytope",
    "clearance_certificate",
    "surface_points",
    "nearest_obstacles",
]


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


def clearance_certificate(polytope: Polytope, points: np.ndarray) -> float:
    """A lower bound [m] on the distance between the polytope and the nearest of ``points``:
    ``min_q max_i (a_i . q - b_i)/||a_i||`` (each point is at least that far beyond some face).
    ``+inf`` without points; ``<= 0`` means no guarantee (a point may be inside)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    if pts.shape[0] == 0:
        return math.inf
    return float((-polytope.residuals(pts)).max(axis=1).min())


# --------------------------------------------------------------------------- decomposition
_OVERLAP_TOL = 1e-9
"""Slack [m] on the overlap radius and on deficit growth: below it a difference is LP round-off."""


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
    point_owner: np.ndarray | None = None,
    obstacle_names: Sequence[str] = (),
) -> list[CorridorCell]:
    """Safe flight corridor around ``path``: one convex cell per segment (``k - 1`` cells).

    ``path`` ``(k, 3)`` [m], ``k >= 2``; ``obstacle_points`` ``(N, 3)`` [m] (occupied voxel
    centres, ``N`` may be 0); the room is ``bounds_min <= x <= bounds_max`` [m]; the robot is a
    ball of ``robot_radius`` [m]; ``voxel`` [m] is the edge of the voxels the points stand for.
    ``local_box`` [m] is the half size of the local obstacle box across the segment and its
    extension past each end; consecutive cells must share a ball of ``overlap_radius`` [m].
    ``prune`` drops redundant rows (fewer constraints for the trajectory QP). ``point_owner``
    ``(N,)`` (optional) is the obstacle of each point, an index into ``obstacle_names``
    (``OccupancyGrid.surface_point_owners``), so that a failure names the obstacles, not only
    their points.

    Each cell's polytope holds the robot's centre at ``robot_radius + sqrt(3)/2 voxel - deficit``
    or more from every obstacle point and ``robot_radius - deficit`` inside the room (see the
    module docstring). Raises ``PlanningError("corridor", ..., point=...)`` when an overlap
    cannot be repaired without losing clearance. Raises ``ValueError`` for malformed input.

    Steps: validate the input, check the room can hold the robot, build every cell (compiled),
    measure and repair the overlaps, then wrap the packed rows as ``CorridorCell`` records.
    """
    path, obs, lo, hi = _validated_inputs(
        path,
        obstacle_points,
        bounds_min,
        bounds_max,
        robot_radius,
        voxel,
        local_box,
        overlap_radius,
        point_owner,
    )
    d = float(robot_radius) + 0.5 * math.sqrt(3.0) * float(voxel)
    # worded before the room check, so that any failure comes in the same order as ever
    clearance = _clearance_words(d, robot_radius)
    _check_room_width(lo, hi, robot_radius)
    builder = _CellBuilder.for_path(path, obs, lo, hi, robot_radius, d, local_box, prune)
    packed = builder.build(np.arange(builder.n_cells))
    narrow = _NarrowPassage(d, clearance, overlap_radius, builder.obs, point_owner, obstacle_names)
    radii, repaired = _repair_overlaps(builder, packed, path, overlap_radius, narrow)
    return _corridor_cells(path, packed, radii, repaired)


def _validated_inputs(
    path: np.ndarray,
    obstacle_points: np.ndarray,
    bounds_min: np.ndarray,
    bounds_max: np.ndarray,
    robot_radius: float,
    voxel: float,
    local_box: float,
    overlap_radius: float,
    point_owner: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(path (k, 3), obstacle points (N, 3), bounds_min (3,), bounds_max (3,))`` as float
    arrays [m], or ``ValueError`` for malformed input (checked in this order, so the first
    problem is the one named). An empty obstacle set of any shape becomes ``(0, 3)``."""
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
    if point_owner is not None and len(point_owner) != len(obs):
        raise ValueError(
            f"point_owner has {len(point_owner)} entries for {len(obs)} obstacle points"
        )
    if robot_radius < 0 or voxel < 0 or overlap_radius < 0:
        raise ValueError("robot_radius, voxel and overlap_radius must be non-negative")
    # the protected ball about a shared path point must fit inside the local box
    if local_box <= overlap_radius:
        raise ValueError("local_box must exceed overlap_radius")
    return path, obs, lo, hi


def _clearance_words(d: float, robot_radius: float) -> str:
    """The clearance ``d = robot_radius + sqrt(3)/2 voxel`` [m] and what it is made of, for the
    narrow-overlap message: the voxel term is the spacing of the obstacle points."""
    return (
        f"{d:.3f} m (robot radius {robot_radius:.3f} m + {d - robot_radius:.3f} m for the spacing "
        "of the "
        "obstacle points)"
    )


def _check_room_width(lo: np.ndarray, hi: np.ndarray, robot_radius: float) -> None:
    """``PlanningError("corridor", ...)`` unless the room ``lo .. hi`` [m] is wider than the
    robot's diameter ``2 robot_radius`` along every axis: the room's faces are shrunk by the
    radius, so otherwise no robot-centre position is left. Names the narrowest axis."""
    if not np.all(hi - lo > 2 * robot_radius):
        a = int(np.argmin(hi - lo))
        raise PlanningError(
            "corridor",
            f"the room {point_words(lo)} .. {point_words(hi)} is {hi[a] - lo[a]:.3f} m wide along "
            f"{'xyz'[a]}, no wider than the robot's {2 * robot_radius:.3f} m (twice its radius "
            f"{robot_radius:.3f} m)",
            details={"bounds_min": lo.tolist(), "bounds_max": hi.tolist()},
        )


@dataclass(eq=False)
class _PackedCells:
    """Cells packed as ``corridor_kernel.cells`` returns them: cell ``i`` is the rows
    ``A[off[i]:off[i + 1]] x <= b[off[i]:off[i + 1]]`` [m]; ``deficit`` [m] per cell, and
    ``worst`` [m], the least margin of the cell's segment (``< 0``: the segment is not inside)."""

    A: np.ndarray
    b: np.ndarray
    off: np.ndarray
    deficit: np.ndarray
    worst: np.ndarray

    def overlaps(self, pairs: list[int], starts: np.ndarray) -> list[float]:
        """Chebyshev radius [m] of cell ``i`` ∩ cell ``i + 1`` for each ``i`` of ``pairs``, the
        LP started at ``starts[i]`` (the shared path point, inside both)."""
        A, b, off = self.A, self.b, self.off
        rad, ok = overlap_radii(A, b, off, np.asarray(pairs, np.int64), starts)
        for t in np.flatnonzero(~ok):  # the active-set method gave up: HiGHS decides
            i = pairs[t]
            rad[t] = Polytope(A[off[i] : off[i + 2]], b[off[i] : off[i + 2]]).chebyshev_ball(
                method="highs"
            )[1]
        return [float(r) for r in rad]

    def splice(self, i: int, new: _PackedCells) -> None:
        """Replace cells ``i`` and ``i + 1`` by the two cells of ``new``; the offsets of the
        later cells move by the change in the pair's row count."""
        A, b, off = self.A, self.b, self.off
        self.A = np.concatenate([A[: off[i]], new.A, A[off[i + 2] :]])
        self.b = np.concatenate([b[: off[i]], new.b, b[off[i + 2] :]])
        self.off = np.concatenate(
            [
                off[: i + 1],
                off[i] + new.off[1:],
                off[i + 3 :] + (new.off[2] - (off[i + 2] - off[i])),
            ]
        )
        self.deficit[i : i + 2], self.worst[i : i + 2] = new.deficit, new.worst


@dataclass(frozen=True, eq=False)
class _CellBuilder:
    """Everything ``corridor_kernel.cells`` needs but the choice of cells. ``ends``: the
    segments' start and end points [m]; ``r_start`` / ``r_end`` [m]: the radius of the ball
    protected at each cell's start / end (0: the bare segment; raised by the overlap repair);
    ``room_lo`` / ``room_hi`` [m]: the room shrunk by the robot radius; ``d`` [m]: the
    clearance."""

    obs: np.ndarray
    ends: tuple[np.ndarray, np.ndarray]
    r_start: np.ndarray
    r_end: np.ndarray
    local_box: float
    d: float
    room_lo: np.ndarray
    room_hi: np.ndarray
    prune: bool

    @classmethod
    def for_path(
        cls,
        path: np.ndarray,
        obs: np.ndarray,
        lo: np.ndarray,
        hi: np.ndarray,
        robot_radius: float,
        d: float,
        local_box: float,
        prune: bool,
    ) -> _CellBuilder:
        """The builder for the ``k - 1`` segments of ``path`` (validated), no ball protected."""
        n_cells = path.shape[0] - 1
        # the kernels take writable C arrays (numba compiles, and caches, one version per array
        # kind)
        ends = (np.array(path[:-1], order="C"), np.array(path[1:], order="C"))
        if not (obs.flags.c_contiguous and obs.flags.writeable):
            obs = np.array(obs, order="C")
        return cls(
            obs=obs,
            ends=ends,
            r_start=np.zeros(n_cells),
            r_end=np.zeros(n_cells),
            local_box=float(local_box),
            d=d,
            room_lo=lo + robot_radius,
            room_hi=hi - robot_radius,
            prune=bool(prune),
        )

    @property
    def n_cells(self) -> int:
        """Number of cells (path segments)."""
        return len(self.ends[0])

    def build(self, idx: np.ndarray) -> _PackedCells:
        """The cells ``idx``, packed (``corridor_kernel.cells``), with the current protected
        balls."""
        A, b, off, deficit, worst = cells(
            self.obs,
            self.ends[0][idx],
            self.ends[1][idx],
            self.r_start[idx],
            self.r_end[idx],
            self.local_box,
            self.d,
            self.room_lo,
            self.room_hi,
            self.prune,
        )
        return _PackedCells(A, b, off, deficit, worst)


def _repair_overlaps(
    builder: _CellBuilder,
    packed: _PackedCells,
    path: np.ndarray,
    overlap_radius: float,
    narrow: _NarrowPassage,
) -> tuple[list[float], list[bool]]:
    """Measure every overlap and repair the thin ones in place; returns the final overlap radii
    [m] (``k - 2``) and which cells were rebuilt.

    A pair ``(i, i + 1)`` whose Chebyshev radius is below ``overlap_radius`` is rebuilt with the
    ball ``B(path[i + 1], overlap_radius)`` protected in both cells; the repair is refused
    (``narrow.overlap_error``) if either cell's deficit grows. Pairs are handled first in, first
    out; a rebuild changes the overlaps of pairs ``i - 1 .. i + 1`` only, which are re-measured
    and queued again if thin (each pair's balls are raised once, so the loop ends)."""
    n_cells = builder.n_cells
    r_start, r_end = builder.r_start, builder.r_end
    tol = _OVERLAP_TOL
    repaired = [False] * n_cells
    radii = packed.overlaps(list(range(n_cells - 1)), builder.ends[1])
    pending = [i for i in range(n_cells - 1) if radii[i] < overlap_radius - tol]
    while pending:
        i = pending.pop(0)
        if radii[i] >= overlap_radius - tol:  # widened meanwhile by a neighbour's repair
            continue
        p = path[i + 1]
        if r_end[i] >= overlap_radius and r_start[i + 1] >= overlap_radius:  # pragma: no cover
            raise PlanningError(
                "corridor", "overlap repair did not widen the overlap", point=tuple(map(float, p))
            )
        r_end[i] = overlap_radius
        r_start[i + 1] = overlap_radius
        new = builder.build(np.array([i, i + 1]))
        ndef, deficit = new.deficit, packed.deficit
        if ndef[0] > deficit[i] + tol or ndef[1] > deficit[i + 1] + tol:
            short = max(ndef[0] - deficit[i], ndef[1] - deficit[i + 1])
            raise narrow.overlap_error(i, p, radii[i], short)
        packed.splice(i, new)
        repaired[i] = repaired[i + 1] = True
        # only the overlaps of the two new cells change
        changed = [j for j in (i - 1, i, i + 1) if 0 <= j < n_cells - 1]
        for j, r in zip(changed, packed.overlaps(changed, builder.ends[1])):
            radii[j] = r
            if r < overlap_radius - tol and j not in pending:
                pending.append(j)
    return radii, repaired


@dataclass(frozen=True, eq=False)
class _NarrowPassage:
    """What the unrepairable-overlap failure reports: the clearance ``d`` [m] and its wording,
    the required ``overlap_radius`` [m], and the obstacle points (with their owners and names)
    to name those nearest the narrow place."""

    d: float
    clearance: str
    overlap_radius: float
    obs: np.ndarray
    point_owner: np.ndarray | None
    obstacle_names: Sequence[str]

    def overlap_error(self, i: int, p: np.ndarray, radius: float, short: float) -> PlanningError:
        """The failure for path point ``p`` = ``path[i + 1]``, where cells ``i`` and ``i + 1``
        share a ball of only ``radius`` [m] and widening it to ``overlap_radius`` would lose
        ``short`` [m] of clearance. Names the nearest obstacles (or obstacle points); the point
        needs about ``d + overlap_radius`` [m] of free space around it."""
        d, overlap_radius = self.d, self.overlap_radius
        near = nearest_obstacles(p, self.obs, self.point_owner, self.obstacle_names)
        names = [n for n, _, _ in near if n is not None]
        bound = ", ".join(
            (
                f'"{n}" {dist:.3f} m away (at {point_words(q)})'
                if n is not None
                else f"an obstacle point {dist:.3f} m away (at {point_words(q)})"
            )
            for n, dist, q in near
        )
        return PlanningError(
            "corridor",
            f"the corridor is too narrow at {point_words(p)} (path point {i + 1}, "
            f"where cells {i} and {i + 1} meet): "
            f"they share a ball of radius {max(radius, 0.0):.3f} m, not the "
            f"{overlap_radius:.3f} m "
            f"(corridor_overlap_radius) the trajectory needs, and widening it there would come "
            f"{short:.3f} m "
            f"closer than the clearance {self.clearance} to {bound or 'the room'}; the point needs "
            f"about "
            f"{d + overlap_radius:.3f} m",
            point=tuple(float(x) for x in p),
            obstacle=names[0] if names else None,
            details={
                "cells": [i, i + 1],
                "overlap_radius": float(radius),
                "required": float(overlap_radius),
                "clearance_shortfall": float(short),
                "clearance": d,
                "obstacles": names,
                "nearest_points": [[float(x) for x in q] for _, _, q in near],
            },
        )


def _corridor_cells(
    path: np.ndarray, packed: _PackedCells, radii: list[float], repaired: list[bool]
) -> list[CorridorCell]:
    """The ``CorridorCell`` records, in path order: each cell's rows, its read-only segment, its
    deficit, the overlap radius with the next cell and whether it was rebuilt. Fails if a cell
    lost its segment (``worst < 0``: a kernel bug, never expected)."""
    n_cells = len(repaired)
    A, b, off, deficit, worst = packed.A, packed.b, packed.off, packed.deficit, packed.worst
    out: list[CorridorCell] = []
    for i in range(n_cells):
        if worst[i] < -1e-9:  # pragma: no cover - guaranteed by construction; guard against bugs
            raise PlanningError(
                "corridor",
                f"cell {i} does not contain its segment (by {-worst[i]:.2e} m)",
                point=tuple(float(x) for x in path[i]),
            )
        seg = np.array([path[i], path[i + 1]])
        seg.setflags(write=False)
        out.append(
            CorridorCell(
                polytope=Polytope(A[off[i] : off[i + 1]], b[off[i] : off[i + 1]]),
                segment=seg,
                deficit=float(deficit[i]),
                overlap_radius_next=radii[i] if i < n_cells - 1 else None,
                repaired=repaired[i],
            )
        )
    return out


def nearest_obstacles(
    where: np.ndarray,
    obs: np.ndarray,
    owner: np.ndarray | None = None,
    names: Sequence[str] = (),
    count: int = 3,
) -> list[tuple[str | None, float, np.ndarray]]:
    """The ``count`` obstacles nearest to ``where`` (a point (3,) or a segment (2, 3) [m]) by
    their points ``obs`` (N, 3) [m]: ``(name, distance [m], nearest point)``, nearest first, one
    per obstacle (``owner`` (N,): each point's index into ``names``); without owners the nearest
    points (name ``None``). For messages: which obstacles bound a narrow place, and where."""
    if not len(obs):
        return []
    where = np.asarray(where, float).reshape(-1, 3)
    a, b = where[0], where[-1]
    ab = b - a
    t = np.clip(
        (obs - a) @ ab / max(float(ab @ ab), 1e-300), 0.0, 1.0
    )  # closest point of the segment
    dist = np.sqrt(((obs - (a + t[:, None] * ab)) ** 2).sum(axis=1))
    first = min(len(dist), 512)  # enough points for a few distinct obstacles, else all of them
    order = np.argpartition(dist, first - 1)[:first]
    order = order[np.argsort(dist[order], kind="stable")]
    if owner is not None and len(np.unique(owner[order])) < min(count, len(np.unique(owner))):
        order = np.argsort(dist, kind="stable")
    out: list[tuple[str | None, float, np.ndarray]] = []
    seen: set[int] = set()
    for k in order:  # distinct obstacles, nearest point of each
        who = -1 if owner is None else int(owner[k])
        if who >= 0 and who in seen:
            continue
        seen.add(who)
        name = names[who] if 0 <= who < len(names) else None
        out.append((name, float(dist[k]), obs[k].copy()))
        if len(out) == count:
            break
    return out


# --------------------------------------------------------------------------- manipulation stage
def manipulation_polytope(
    p_O: np.ndarray, yaw: float, w_min: np.ndarray, w_max: np.ndarray
) -> Polytope:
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
    surface: np.ndarray = pts[~inner]
    return surface
