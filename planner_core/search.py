"""The path search (Sec. IV-A): A* on the inflated occupancy grid, pruning, and the legs between
the mission's waypoints.

Conventions of this module, stated once:

- ``free`` is an (nx, ny, nz) bool array, True where the robot's centre may be (usually
  ``~grid.inflate(robot_radius)``). Cells are indexed as in ``planner_core.grid``.
- Moves are 26-connected with exact step costs 1, sqrt(2), sqrt(3) [cells]; the heuristic is the
  Euclidean distance (admissible and consistent), so paths have minimal cost.
- No corner cutting (default): a diagonal move is allowed only when every cell of the unit cube it
  spans is free, so the straight segment between consecutive cell centres stays inside free
  cells; a diagonal staircase of occupied cells cannot be crossed. ``corner_cutting=True`` only
  requires the target cell to be free.
- Paths are (k, 3) int64 cell indices, start first; world paths are (m, 3) float [m].

The A* kernel is compiled with numba (``cache=True``); call ``warm_up()`` once at start-up so the
first real query does not pay the compile (about 1.5 s, 0.25 s from the on-disk cache).
"""

from __future__ import annotations

import math
import threading
from typing import Literal, Sequence, overload

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from planner_core.errors import Margin, PlanningError, names_list, point_words
from planner_core.grid import OccupancyGrid


def _neighbour_table() -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    offs: list[tuple[int, int, int]] = []
    costs: list[float] = []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if dx == dy == dz == 0:
                    continue
                offs.append((dx, dy, dz))
                costs.append(math.sqrt(dx * dx + dy * dy + dz * dz))
    return np.array(offs, dtype=np.int64), np.array(costs, dtype=np.float64)


_OFFSETS, _COSTS = _neighbour_table()


# --------------------------------------------------------------------------- binary heap
# An indexed min-heap held in arrays: position t holds node hn[t] with keys hf[t] = g + h and
# hh[t] = h; pos[node] is the node's position, -1 when not in the heap. A node is pushed once and
# its key lowered in place (decrease-key), so the heap never holds more than the grid's cells.
# Ties on f go to the smaller h (the deeper node), which shortens searches in open space.
# The helpers are inlined into the kernel: a call per heap step that passes the arrays costs a
# reference-count update per array, which was half of the search's time. They move a hole rather
# than swap entries (the same layout, half the writes).


@njit(cache=True, inline="always")
def _sift_up(
    hn: NDArray[np.int64],
    hf: NDArray[np.float64],
    hh: NDArray[np.float64],
    pos: NDArray[np.int64],
    t: int,
) -> None:
    """Move the entry at ``t`` up while it goes before its parent: parents move down into the
    hole, the entry is written once where it stops (the layout swapping would leave)."""
    node, f, h = hn[t], hf[t], hh[t]
    while t > 0:
        p = (t - 1) >> 1
        if f < hf[p] or (f == hf[p] and h < hh[p]):
            hn[t], hf[t], hh[t] = hn[p], hf[p], hh[p]
            pos[hn[t]] = t
            t = p
        else:
            break
    hn[t], hf[t], hh[t] = node, f, h
    pos[node] = t


@njit(cache=True, inline="always")
def _sift_down(
    hn: NDArray[np.int64],
    hf: NDArray[np.float64],
    hh: NDArray[np.float64],
    pos: NDArray[np.int64],
    t: int,
    size: int,
) -> None:
    """Move the entry at ``t`` down while its first child (the one going before the other) goes
    before it, children moving up into the hole (see ``_sift_up``)."""
    node, f, h = hn[t], hf[t], hh[t]
    while True:
        c = 2 * t + 1
        if c >= size:
            break
        if c + 1 < size and (hf[c + 1] < hf[c] or (hf[c + 1] == hf[c] and hh[c + 1] < hh[c])):
            c += 1
        if hf[c] < f or (hf[c] == f and hh[c] < h):
            hn[t], hf[t], hh[t] = hn[c], hf[c], hh[c]
            pos[hn[t]] = t
            t = c
        else:
            break
    hn[t], hf[t], hh[t] = node, f, h
    pos[node] = t


# --------------------------------------------------------------------------- A*


@njit(cache=True)
def _move_allowed(
    free: NDArray[np.bool_], i: int, j: int, k: int, dx: int, dy: int, dz: int, corner_cutting: bool
) -> bool:
    if corner_cutting:
        return True
    # Every cell of the cube spanned by the move (the target is checked by the caller).
    for a in range(2):
        if a == 1 and dx == 0:
            continue
        for b in range(2):
            if b == 1 and dy == 0:
                continue
            for c in range(2):
                if c == 1 and dz == 0:
                    continue
                if a + b + c == 0:
                    continue
                if not free[i + a * dx, j + b * dy, k + c * dz]:
                    return False
    return True


@njit(cache=True)
def _astar_kernel(
    free: NDArray[np.bool_],
    si: int,
    sj: int,
    sk: int,
    gi: int,
    gj: int,
    gk: int,
    offsets: NDArray[np.int64],
    costs: NDArray[np.float64],
    corner_cutting: bool,
    work: NDArray[np.int64],
    g: NDArray[np.float64],
    hf: NDArray[np.float64],
    hh: NDArray[np.float64],
) -> tuple[NDArray[np.int64], int]:
    """Returns ((k, 3) int64 path, number of expanded nodes); the path is empty when none
    exists, and the count is -1 when the heap (``len(hf)`` entries) overflowed: nothing is
    returned then and the caller searches again with a larger heap.

    The work arrays (``_Work``) are the caller's, for reuse across searches: ``work`` (4, n)
    holds per cell the parent, the heap position (-1 unseen, -2 closed) and, in its third and
    fourth rows, the cells touched and the heap's nodes; ``g`` (n,) the costs. They must come in
    with ``g`` all inf and positions all -1, and are left so (only the touched cells are reset).
    """
    nx, ny, nz = free.shape
    parent = work[0]
    pos = work[1]
    touched = work[2]
    hn = work[3]
    cap = hf.shape[0]
    n_touched = 0

    start = (si * ny + sj) * nz + sk
    goal = (gi * ny + gj) * nz + gk
    h0 = math.sqrt(float((si - gi) ** 2 + (sj - gj) ** 2 + (sk - gk) ** 2))
    g[start] = 0.0
    touched[0] = start
    n_touched = 1
    hn[0] = start
    hf[0] = h0
    hh[0] = h0
    pos[start] = 0
    size = 1
    expanded = 0
    found = False
    while size > 0:
        node = hn[0]
        pos[node] = -2
        size -= 1
        if size > 0:
            hn[0] = hn[size]
            hf[0] = hf[size]
            hh[0] = hh[size]
            pos[hn[0]] = 0
            _sift_down(hn, hf, hh, pos, 0, size)
        expanded += 1
        if node == goal:
            found = True
            break
        k = node % nz
        j = (node // nz) % ny
        i = node // (ny * nz)
        gn = g[node]
        for m in range(offsets.shape[0]):
            dx = offsets[m, 0]
            dy = offsets[m, 1]
            dz = offsets[m, 2]
            a = i + dx
            b = j + dy
            c = k + dz
            if a < 0 or a >= nx or b < 0 or b >= ny or c < 0 or c >= nz:
                continue
            if not free[a, b, c]:
                continue
            nb = (a * ny + b) * nz + c
            if pos[nb] == -2:
                continue
            ng = gn + costs[m]
            if ng >= g[nb]:
                continue
            if not _move_allowed(free, i, j, k, dx, dy, dz, corner_cutting):
                continue
            t = pos[nb]
            if t == -1 and g[nb] == np.inf:
                touched[n_touched] = nb
                n_touched += 1
            g[nb] = ng
            parent[nb] = node
            h = math.sqrt(float((a - gi) ** 2 + (b - gj) ** 2 + (c - gk) ** 2))
            if t < 0:
                if size == cap:  # the heap is full: give up, the caller grows it
                    expanded = -1
                    break
                t = size
                size += 1
                hn[t] = nb
                pos[nb] = t
            hf[t] = ng + h
            hh[t] = h
            _sift_up(hn, hf, hh, pos, t)
        if expanded < 0:
            break
    path = _trace(parent, start, goal, ny, nz) if found else np.zeros((0, 3), np.int64)
    for q in range(n_touched):
        g[touched[q]] = np.inf
        pos[touched[q]] = -1
    return path, expanded


@njit(cache=True)
def _trace(parent: NDArray[np.int64], start: int, goal: int, ny: int, nz: int) -> NDArray[np.int64]:
    """The (k, 3) cells from ``start`` to ``goal`` along ``parent`` (flat indices)."""
    length = 1
    node = goal
    while node != start:
        node = parent[node]
        length += 1
    path = np.empty((length, 3), np.int64)
    node = goal
    for t in range(length - 1, -1, -1):
        path[t, 0] = node // (ny * nz)
        path[t, 1] = (node // nz) % ny
        path[t, 2] = node % nz
        node = parent[node]
    return path


class _Work:
    """The A* kernel's work arrays for grids of ``n`` cells (``_astar_kernel``), kept per thread
    between searches: allocating and filling them for a paper scene's grid (110,000 cells) cost
    about 1 ms a search, as much as 2,000 expansions. Grids above ``_KEEP_CELLS`` cells get fresh
    arrays, dropped after the search (40 bytes a cell)."""

    def __init__(self, n: int, heap: int) -> None:
        self.n = n
        self.work = np.full((4, n), -1, np.int64)
        self.g = np.full(n, np.inf)
        self.hf = np.empty(heap, np.float64)
        self.hh = np.empty(heap, np.float64)


_KEEP_CELLS = 1 << 19
_kept = threading.local()


def _work_arrays(n: int) -> _Work:
    """The thread's kept work arrays when they are for ``n`` cells, else new ones (kept in their
    place when ``n <= _KEEP_CELLS``)."""
    w: _Work | None = getattr(_kept, "work", None)
    if w is not None and w.n == n:
        return w
    w = _Work(n, min(n, 1 << 14))
    if n <= _KEEP_CELLS:
        _kept.work = w
    return w


def _search(
    free: NDArray[np.bool_],
    s: tuple[int, int, int],
    t: tuple[int, int, int],
    corner_cutting: bool,
    work: _Work | None = None,
) -> tuple[NDArray[np.int64], int]:
    """``_astar_kernel`` on ``work`` (the thread's kept arrays by default); a search that fills
    the heap is run again with a heap four times larger (never beyond the grid's cells), which
    returns the same path."""
    w = _work_arrays(free.size) if work is None else work
    while True:
        path, expanded = _astar_kernel(
            free, *s, *t, _OFFSETS, _COSTS, corner_cutting, w.work, w.g, w.hf, w.hh
        )
        if expanded >= 0:
            return path, int(expanded)
        heap = min(w.n, 4 * len(w.hf))
        assert heap > len(w.hf), "a heap of every cell cannot overflow"
        w.hf, w.hh = np.empty(heap, np.float64), np.empty(heap, np.float64)


def _check_cell(free: NDArray[np.bool_], idx: Sequence[int], what: str) -> tuple[int, int, int]:
    t = tuple(int(v) for v in idx)
    if len(t) != 3 or not all(0 <= t[d] < free.shape[d] for d in range(3)):
        raise ValueError(f"astar: {what} cell {t} is outside the grid of shape {free.shape}")
    return t[0], t[1], t[2]


@overload
def astar(
    free: NDArray[np.bool_],
    start: Sequence[int],
    goal: Sequence[int],
    corner_cutting: bool = False,
    return_expanded: Literal[False] = False,
) -> NDArray[np.int64] | None: ...
@overload
def astar(
    free: NDArray[np.bool_],
    start: Sequence[int],
    goal: Sequence[int],
    corner_cutting: bool = False,
    *,
    return_expanded: Literal[True],
) -> tuple[NDArray[np.int64] | None, int]: ...
def astar(
    free: NDArray[np.bool_],
    start: Sequence[int],
    goal: Sequence[int],
    corner_cutting: bool = False,
    return_expanded: bool = False,
) -> NDArray[np.int64] | None | tuple[NDArray[np.int64] | None, int]:
    """Minimal-cost 26-connected path on ``free`` from cell ``start`` to cell ``goal``.

    Returns a (k, 3) int64 array of cell indices, ``start`` first and ``goal`` last, or None when
    no path exists (also when ``start`` or ``goal`` is not free). With ``return_expanded`` returns
    ``(path, expanded_nodes)``. Raises ``ValueError`` for indices outside the array.
    """
    if free.ndim != 3:
        raise ValueError(f"astar: free must be a 3D array, got shape {free.shape}")
    f = np.ascontiguousarray(free, dtype=np.bool_)
    s = _check_cell(f, start, "start")
    t = _check_cell(f, goal, "goal")
    if not (f[s] and f[t]):
        return (None, 0) if return_expanded else None
    path, expanded = _search(f, s, t, bool(corner_cutting))
    out = path if path.shape[0] > 0 else None
    return (out, int(expanded)) if return_expanded else out


def path_cost(path_idx: ArrayLike) -> float:
    """Length of a cell path in cells (sum of the step lengths); multiply by the resolution for
    metres."""
    p = np.asarray(path_idx, dtype=float)
    if len(p) < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())


# --------------------------------------------------------------------------- pruning


def prune_path(points: ArrayLike, tol: float = 1e-9) -> NDArray[np.float64]:
    """Keep only the corner points of a polyline (k, 3): start, end and every point where the
    direction changes. Repeated consecutive points are dropped. ``tol`` bounds the sine of the
    turn angle treated as straight."""
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(p) <= 2:
        return p.copy()
    keep = [0]
    for i in range(1, len(p)):
        if np.linalg.norm(p[i] - p[keep[-1]]) > 0.0:
            keep.append(i)
    if keep[-1] != len(p) - 1:  # the end coincides with an earlier point; keep the end itself
        keep[-1] = len(p) - 1
    q = p[keep]
    if len(q) <= 2:
        return q
    out = [q[0]]
    for i in range(1, len(q) - 1):
        a = q[i] - out[-1]
        b = q[i + 1] - q[i]
        cross = np.linalg.norm(np.cross(a, b))
        straight = (
            cross <= tol * np.linalg.norm(a) * np.linalg.norm(b) and float(np.dot(a, b)) > 0.0
        )
        if not straight:
            out.append(q[i])
    out.append(q[-1])
    return np.array(out)


@njit(cache=True)
def _segment_free(
    free: NDArray[np.bool_], ax: float, ay: float, az: float, bx: float, by: float, bz: float
) -> bool:
    """True when every cell touched by the segment a-b (continuous cell coordinates, cell (i,j,k)
    spanning [i, i+1) etc.) is free. Conservative: samples every 1/4 cell and checks all cells
    meeting a cube of half edge 1/8 around each sample, whose union covers the segment."""
    nx, ny, nz = free.shape
    length = math.sqrt((bx - ax) ** 2 + (by - ay) ** 2 + (bz - az) ** 2)
    steps = int(math.ceil(length / 0.25))
    if steps < 1:
        steps = 1
    w = 0.125 + 1e-9
    for s in range(steps + 1):
        t = s / steps
        px = ax + t * (bx - ax)
        py = ay + t * (by - ay)
        pz = az + t * (bz - az)
        i0 = int(math.floor(px - w))
        i1 = int(math.floor(px + w))
        j0 = int(math.floor(py - w))
        j1 = int(math.floor(py + w))
        k0 = int(math.floor(pz - w))
        k1 = int(math.floor(pz + w))
        for i in range(i0, i1 + 1):
            if i < 0 or i >= nx:
                return False
            for j in range(j0, j1 + 1):
                if j < 0 or j >= ny:
                    return False
                for k in range(k0, k1 + 1):
                    if k < 0 or k >= nz:
                        return False
                    if not free[i, j, k]:
                        return False
    return True


@njit(cache=True)
def _shortcut_kernel(free: NDArray[np.bool_], path: NDArray[np.int64]) -> NDArray[np.int64]:
    n = path.shape[0]
    keep = np.empty(n, np.int64)
    m = 0
    keep[m] = 0
    m += 1
    anchor = 0
    while anchor < n - 1:
        j = anchor + 1
        # Extend while the straight segment from the anchor stays in free cells.
        while j + 1 < n and _segment_free(
            free,
            path[anchor, 0] + 0.5,
            path[anchor, 1] + 0.5,
            path[anchor, 2] + 0.5,
            path[j + 1, 0] + 0.5,
            path[j + 1, 1] + 0.5,
            path[j + 1, 2] + 0.5,
        ):
            j += 1
        keep[m] = j
        m += 1
        anchor = j
    out = np.empty((m, 3), np.int64)
    for t in range(m):
        out[t] = path[keep[t]]
    return out


def shortcut(free: NDArray[np.bool_], path_idx: ArrayLike) -> NDArray[np.int64]:
    """Line-of-sight shortcut of a cell path (k, 3): greedily joins each kept cell to the farthest
    later cell whose straight centre-to-centre segment touches only free cells. Returns the kept
    cells (m, 3), first and last included. Consecutive A* cells (without corner cutting) always
    pass the check, so the result is never longer than the input."""
    p = np.ascontiguousarray(path_idx, dtype=np.int64).reshape(-1, 3)
    if len(p) <= 2:
        return p.copy()
    kept: NDArray[np.int64] = _shortcut_kernel(np.ascontiguousarray(free, dtype=np.bool_), p)
    return kept


# --------------------------------------------------------------------------- legs


def plan_legs(
    grid: OccupancyGrid,
    free_inflated: NDArray[np.bool_],
    waypoints: Sequence[Sequence[float]],
    labels: Sequence[str],
    robot_radius: float | Margin | None = None,
    use_shortcut: bool = True,
    corner_cutting: bool = False,
) -> list[NDArray[np.float64]]:
    """A path for each consecutive pair of ``waypoints`` (world points [m]).

    ``free_inflated`` is the (nx, ny, nz) free-space mask the search runs on (True = free), e.g.
    ``~grid.inflate(robot_radius)``; ``labels[i]`` names waypoint i in messages ("start", "the pick
    at [0.00, 2.00, 1.72]"); ``robot_radius`` [m] is the clearance the free mask keeps, quoted in
    messages: a ``Margin`` says what it is made of (the robot's sphere and the margins on top of
    it), a plain number is called "the robot radius".
    Returns one (m, 3) world path per leg, pruned to its corners (and line-of-sight shortcut when
    ``use_shortcut``), whose first and last points are exactly the leg's waypoints; interior points
    are cell centres. Raises ``PlanningError("path", ...)`` naming the leg and, where it can, the
    cause, with the waypoint's coordinates and the numbers: a waypoint outside the room (by how
    much), inside an obstacle (how deep), closer to one than the clearance (how close, how short,
    what the clearance is made of), or in free space not connected to the other end (the
    obstacles around it, where its region lies).
    """
    pts = [np.asarray(w, dtype=float).reshape(3) for w in waypoints]
    if len(labels) != len(pts):
        raise ValueError(f"plan_legs: {len(pts)} waypoints but {len(labels)} labels")
    if free_inflated.shape != tuple(grid.shape):
        raise ValueError(
            f"plan_legs: free mask of shape {free_inflated.shape} for a grid of shape {grid.shape}"
        )
    free = np.ascontiguousarray(free_inflated, dtype=np.bool_)
    cells: list[tuple[int, int, int] | None] = [None] * len(pts)
    legs: list[NDArray[np.float64]] = []
    for leg in range(len(pts) - 1):
        a, b = leg, leg + 1
        for w in (a, b):
            if cells[w] is None:
                cells[w] = _waypoint_cell(
                    grid, free, pts[w], labels[a], labels[b], labels[w], leg, robot_radius
                )
        ca, cb = cells[a], cells[b]
        assert ca is not None and cb is not None  # both ends' cells were set just above
        path = astar(free, ca, cb, corner_cutting=corner_cutting)
        if path is None:
            raise _disconnected_error(grid, free, pts, cells, labels, a, b, leg, robot_radius)
        if use_shortcut:
            path = shortcut(free, path)
        world = prune_path(grid.center_of(path))
        if len(world) < 2:
            world = np.vstack([world, world])
        world[0] = pts[a]
        world[-1] = pts[b]
        legs.append(world)
    return legs


def _where(label: str, p: NDArray[np.float64]) -> str:
    """A waypoint in a message: its label and, unless the label holds them, its coordinates
    [m]."""
    return label if "[" in label else f"{label} {point_words(p)}"


def _margin_words(robot_radius: float | Margin | None) -> str:
    return "the inflation radius" if robot_radius is None else Margin.of(robot_radius).describe()


def _waypoint_cell(
    grid: OccupancyGrid,
    free: NDArray[np.bool_],
    p: NDArray[np.float64],
    la: str,
    lb: str,
    lw: str,
    leg: int,
    robot_radius: float | Margin | None,
) -> tuple[int, int, int]:
    head = f"no path from {la} to {lb}"
    point = tuple(float(x) for x in p)
    details = {"leg": leg}
    where = _where(lw, p)
    if not grid.contains(p):
        lo, hi = grid.bounds_min, grid.bounds_max
        out = float(np.max(np.maximum(lo - p, p - hi)))
        raise PlanningError(
            "path",
            f"{head}: {where} is outside the room {point_words(lo)} .. {point_words(hi)} "
            f"(by {out:.3f} m)",
            point=point,
            details={**details, "outside_by": out},
        )
    idx = grid.index_of(p)
    if grid.occupied[idx]:
        owner = int(grid.owner[idx])
        name = grid.obstacle_names[owner]
        dist = grid.signed_distance(p, owner)
        if dist <= 0.0:
            why = f'{where} is inside obstacle "{name}" ({-dist:.3f} m deep)'
        else:
            why = (
                f'{where} is {dist:.3f} m from obstacle "{name}", in a {grid.resolution:g} m grid '
                "cell the "
                "obstacle overlaps (the search runs on whole cells)"
            )
        raise PlanningError(
            "path",
            f"{head}: {why}",
            obstacle=name,
            point=point,
            details={**details, "clearance": dist},
        )
    if not free[idx]:
        near, dist = grid.nearest_obstacle(p)
        if near >= 0:
            name = grid.obstacle_names[near]
            need = None if robot_radius is None else float(robot_radius)
            if need is None or dist < need:
                short = "" if need is None else f", {need - dist:.3f} m short"
                why = (
                    f'{where} is {dist:.3f} m from obstacle "{name}", closer than '
                    f"{_margin_words(robot_radius)}{short}"
                )
            else:  # blocked by the cell-centre inflation, which can reach up to half a cell
                # further
                why = (
                    f'{where} is {dist:.3f} m from obstacle "{name}", clear of '
                    f"{_margin_words(robot_radius)}, but "
                    f"the centre of its {grid.resolution:g} m grid cell is not (the search runs on "
                    f"cell centres): "
                    f"move it up to {grid.half_diagonal:.3f} m further away"
                )
            raise PlanningError(
                "path",
                f"{head}: {why}",
                obstacle=name,
                point=point,
                details={
                    **details,
                    "clearance": dist,
                    **({} if need is None else {"required": need}),
                },
            )
        raise PlanningError(
            "path",
            f"{head}: {where} lies in a grid cell that is not free",
            point=point,
            details=details,
        )
    return idx


def _disconnected_error(
    grid: OccupancyGrid,
    free: NDArray[np.bool_],
    pts: Sequence[NDArray[np.float64]],
    cells: Sequence[tuple[int, int, int] | None],
    labels: Sequence[str],
    a: int,
    b: int,
    leg: int,
    robot_radius: float | Margin | None,
) -> PlanningError:
    """Explain a failed search: which end is walled in, where, and by which obstacles."""
    head = f"no path from {labels[a]} to {labels[b]}"
    radius = "" if robot_radius is None else f" keeping {_margin_words(robot_radius)}"
    from scipy import ndimage  # only when a search fails

    comp, _ = ndimage.label(free, structure=np.ones((3, 3, 3), dtype=bool))
    ca, cb = comp[cells[a]], comp[cells[b]]
    if (
        ca == cb
    ):  # joined only through diagonal gaps a move may not squeeze through (no corner cutting)
        return PlanningError(
            "path",
            f"{head}: the free space{radius} joins {_where(labels[a], pts[a])} and "
            f"{_where(labels[b], pts[b])} "
            f"only through diagonal gaps narrower than a {grid.resolution:g} m cell",
            point=tuple(float(x) for x in pts[b]),
            details={"leg": leg},
        )
    size_a = int(np.count_nonzero(comp == ca))
    size_b = int(np.count_nonzero(comp == cb))
    enclosed = b if size_b <= size_a else a
    other = a if enclosed == b else b
    region = comp == comp[cells[enclosed]]
    names = _enclosing_obstacles(grid, free, region)
    by = ""
    if names:
        by = (
            f" by obstacle {names_list(names)}"
            if len(names) == 1
            else f" by obstacles {names_list(names)}"
        )
    lo, hi = (
        grid.center_of(np.argwhere(region)[[0, -1]])
        if region.any()
        else (pts[enclosed], pts[enclosed])
    )
    why = (
        f"{_where(labels[enclosed], pts[enclosed])} is enclosed{by}{radius}: its free region "
        f"({int(region.sum())} "
        f"cells, from {point_words(lo)} to {point_words(hi)}) is not connected to "
        f"{_where(labels[other], pts[other])}"
    )
    return PlanningError(
        "path",
        f"{head}: {why}",
        obstacle=names[0] if names else None,
        point=tuple(float(x) for x in pts[enclosed]),
        details={
            "leg": leg,
            "enclosing_obstacles": names,
            **({} if robot_radius is None else {"required": float(robot_radius)}),
        },
    )


def _enclosing_obstacles(
    grid: OccupancyGrid, free: NDArray[np.bool_], region: NDArray[np.bool_], limit: int = 50
) -> list[str]:
    """Names of the obstacles nearest to the blocked cells around ``region``, most frequent
    first."""
    if len(grid.obstacle_names) == 0:
        return []
    from scipy import ndimage

    rim = ndimage.binary_dilation(region, structure=np.ones((3, 3, 3), dtype=bool)) & ~free
    idx = np.argwhere(rim)
    if len(idx) == 0:
        return []
    if len(idx) > 4000:
        idx = idx[np.linspace(0, len(idx) - 1, 4000).astype(int)]
    d = grid.obstacle_distances(grid.center_of(idx))
    nearest = np.argmin(d, axis=1)
    counts = np.bincount(nearest, minlength=len(grid.obstacle_names))
    order = [int(i) for i in np.argsort(-counts, kind="stable") if counts[i] > 0]
    return [grid.obstacle_names[i] for i in order[:limit]]


# --------------------------------------------------------------------------- start-up


def warm_up() -> int:
    """Compile (or load from the numba cache) every kernel of this module on a tiny grid; returns
    the cells of the shortcut path around the blocked centre (2: its two ends)."""
    free = np.ones((3, 3, 3), dtype=bool)
    free[1, 1, 1] = False
    for cc in (False, True):
        p = astar(free, (0, 0, 0), (2, 2, 2), corner_cutting=cc)
    assert p is not None  # the corners of the grid are joined around its blocked centre
    return len(shortcut(free, p))
