"""The occupancy grid (Sec. IV-A): the scene's boxes rasterised into voxels for the path search.

Conventions of this module, stated once:

- Cell ``(i, j, k)`` is the half-open box ``origin + [i, i+1) x [j, j+1) x [k, k+1) * resolution``
  [m]; its centre is ``origin + (idx + 0.5) * resolution``. ``origin`` is the scene's
  ``bounds.min``. The grid has ``ceil((max - min) / resolution)`` cells per axis, so when the
  extent is not a multiple of the resolution the last layer pokes out past ``bounds.max``.
- Arrays are indexed ``[i, j, k]`` (x, y, z); shapes are ``(nx, ny, nz)``.
- Obstacles are boxes: ``center`` [m], ``size`` (full edge lengths) [m], ``yaw`` [rad] (rotation
  about world z). In the box frame a point ``q`` is inside when ``|R(yaw)^T (q - c)| <= size/2``.
  A scene's mesh obstacles come as the boxes that cover them (``Scene.planning_boxes``).

Rasterisation is conservative: a cell is occupied when its box overlaps the obstacle box with
positive volume (exact separating-axis test; a yawed box against an axis-aligned cell needs the
axes x, y, z, and the box's own u, v). So a 0.1 m screen between two rows of cell centres still
fills a full layer of cells, and no obstacle can slip between centres. Boxes that only touch a
cell's face do not occupy it (a box from 0 to 1 m fills exactly ten 0.1 m cells).

Inflation (``inflate(r)``) marks the cells whose centre lies within ``r`` of an occupied cell's
centre. Since the true surface lies within half a cell diagonal ``resolution * sqrt(3) / 2`` of
some occupied centre, a cell left free by ``inflate(r)`` has clearance at least
``r - resolution * sqrt(3) / 2`` from the true obstacle; pass ``r + grid.half_diagonal`` for a
guaranteed clearance of ``r``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from planner_core.errors import PlanningError, point_words

# Overlap tolerance [m]: a box must reach this far into a cell to occupy it (face contact does
# not).
_TOUCH_EPS = 1e-9


@dataclass(frozen=True, eq=False)
class OccupancyGrid:
    """A voxel grid of the scene's obstacles. Immutable: the arrays are read-only.

    ``occupied[i, j, k]`` is True when an obstacle overlaps cell ``(i, j, k)``; ``owner[i, j, k]``
    is the index (into ``obstacle_names`` and the ``box_*`` arrays) of one such obstacle, -1 when
    free. ``box_centers`` (M, 3) [m], ``box_half`` (M, 3) half edge lengths [m] and ``box_yaw`` (M,)
    [rad] keep the obstacle geometry for exact distances in error messages.
    """

    origin: np.ndarray  # (3,) world position of cell (0, 0, 0)'s lower corner [m]
    resolution: float  # cell edge length [m]
    shape: tuple[int, int, int]  # (nx, ny, nz)
    occupied: np.ndarray  # (nx, ny, nz) bool
    owner: np.ndarray  # (nx, ny, nz) int32, -1 free
    bounds_max: np.ndarray  # (3,) the requested upper bounds [m]
    obstacle_names: tuple[str, ...] = ()
    box_centers: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    box_half: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    box_yaw: np.ndarray = field(default_factory=lambda: np.zeros(0))
    _cache: dict[str | tuple[str, float], NDArray[Any]] = field(
        default_factory=dict, init=False, repr=False, compare=False
    )

    # ----------------------------------------------------------------- geometry of the grid
    @property
    def bounds_min(self) -> np.ndarray:
        """Lower corner of the planning bounds [m] (same as ``origin``)."""
        return self.origin

    @property
    def upper(self) -> np.ndarray:
        """Upper corner of the last cell, ``origin + shape * resolution`` [m] (>=
        ``bounds_max``)."""
        return self.origin + np.asarray(self.shape, dtype=float) * self.resolution

    @property
    def half_diagonal(self) -> float:
        """Half the cell's space diagonal, ``resolution * sqrt(3) / 2`` [m]."""
        return self.resolution * math.sqrt(3.0) / 2.0

    def contains(self, p: ArrayLike) -> bool:
        """True when world point ``p`` [m] lies inside the planning bounds (closed box)."""
        q = np.asarray(p, dtype=float)
        return bool(np.all(q >= self.origin - 1e-9) and np.all(q <= self.bounds_max + 1e-9))

    def index_of(self, p: ArrayLike, clip: bool = False) -> tuple[int, int, int]:
        """Cell index of world point ``p`` [m].

        A point outside the bounds raises ``PlanningError("grid", ...)`` unless ``clip`` is set, in
        which case the nearest cell is returned. Points on ``bounds_max`` map to the last cell.
        """
        q = np.asarray(p, dtype=float).reshape(3)
        if not clip and not self.contains(q):
            out = float(np.max(np.maximum(self.origin - q, q - self.bounds_max)))
            raise PlanningError(
                "grid",
                f"point {point_words(q)} is outside the room {point_words(self.origin)} .. "
                f"{point_words(self.bounds_max)} (by {out:.3f} m)",
                point=tuple(float(x) for x in q),
                details={"outside_by": out},
            )
        idx = np.floor((q - self.origin) / self.resolution).astype(np.int64)
        idx = np.clip(idx, 0, np.asarray(self.shape) - 1)
        return (int(idx[0]), int(idx[1]), int(idx[2]))

    def center_of(self, idx: Any) -> np.ndarray:
        """World centre [m] of cell ``idx``: (3,) for one index, (N, 3) for an (N, 3) array."""
        a = np.asarray(idx, dtype=float)
        return self.origin + (a + 0.5) * self.resolution

    def occupied_centers(self) -> np.ndarray:
        """(N, 3) world centres [m] of the occupied cells (computed once, read-only)."""
        c = self._cache.get("occupied_centers")
        if c is None:
            c = self.center_of(np.argwhere(self.occupied))
            c.setflags(write=False)
            self._cache["occupied_centers"] = c
        return c

    # ----------------------------------------------------------------- inflation
    def distance_field(self) -> np.ndarray:
        """(nx, ny, nz) distance [m] from each cell centre to the nearest occupied cell centre
        (0 on occupied cells, ``inf`` everywhere when nothing is occupied). Computed once."""
        d = self._cache.get("distance_field")
        if d is None:
            if not self.occupied.any():
                d = np.full(self.shape, np.inf)
            else:
                from scipy import ndimage  # 0.05 s to import: only when a field is asked for

                d = ndimage.distance_transform_edt(~self.occupied, sampling=self.resolution)
            d.setflags(write=False)
            self._cache["distance_field"] = d
        return d

    def inflate(self, radius: float) -> np.ndarray:
        """(nx, ny, nz) bool, a new array: True where a cell's centre is within ``radius`` [m] of an
        occupied cell's centre (occupied cells included). ``free = ~grid.inflate(r)``."""
        if radius <= 0.0:
            return self.occupied.copy()
        return self.distance_field() <= radius + 1e-9 * self.resolution

    def inflate_exact(self, radius: float) -> np.ndarray:
        """(nx, ny, nz) bool: True where a cell's centre lies within ``radius`` [m] of an obstacle
        box's true surface or inside it (occupied cells included). Unlike ``inflate`` this measures
        to the boxes themselves, so a free cell has clearance of at least ``radius``; it costs one
        distance per cell of each box's bounding block grown by ``radius`` (compiled: the cells
        near a box, never the whole grid per box)."""
        out = self.occupied.copy()
        if len(self.box_centers):
            _inflate_kernel(
                self.origin,
                float(self.resolution),
                np.asarray(self.shape, np.int64),
                self.box_centers,
                self.box_half,
                self.box_yaw,
                float(radius),
                out,
            )
        return out

    def surface_points(self, spacing: float) -> np.ndarray:
        """(N, 3) points [m] on the obstacle boxes' faces, on a square lattice of at most
        ``spacing`` per face (edges included). Every point of a box's surface lies within
        ``spacing / sqrt(2)`` of one of them: the margin a consumer adds when it treats the points
        as the obstacles. Box by box in order, per box the faces ``-x, +x, -y, +y, -z, +z`` of its
        own frame (``surface_point_owners`` says whose each point is)."""
        key = ("surface_points", float(spacing))
        pts = self._cache.get(key)
        if pts is not None:
            return pts
        counts = self._lattice_counts(spacing)
        per_box = 2 * (
            counts[:, 1] * counts[:, 2] + counts[:, 0] * counts[:, 2] + counts[:, 0] * counts[:, 1]
        )
        start = np.concatenate([[0], np.cumsum(per_box)])
        pts = np.empty((int(start[-1]), 3))  # edge duplicates are harmless
        if len(pts):
            _surface_kernel(self.box_centers, self.box_half, self.box_yaw, counts, start, pts)
        pts.setflags(write=False)
        self._cache[key] = pts
        owners = np.repeat(np.arange(len(per_box), dtype=np.int32), per_box)
        owners.setflags(write=False)
        self._cache[("surface_point_owners", float(spacing))] = owners
        return pts

    def surface_point_owners(self, spacing: float) -> np.ndarray:
        """(N,) int32: the obstacle (index into ``obstacle_names``) of each of
        ``surface_points(spacing)``, so that a stage that sees only the points can name the box."""
        self.surface_points(spacing)
        return self._cache[("surface_point_owners", float(spacing))]

    def _lattice_counts(self, spacing: float) -> np.ndarray:
        """(M, 3) int64: the lattice points along each edge of each box,
        ``max(2, ceil(2 h / spacing) + 1)``."""
        if not len(self.box_half):
            return np.zeros((0, 3), np.int64)
        return np.maximum(2, np.ceil(2.0 * self.box_half / spacing).astype(np.int64) + 1)

    # ----------------------------------------------------------------- obstacles
    def obstacle_distances(self, points: np.ndarray) -> np.ndarray:
        """(P, M) Euclidean distance [m] from each point (P, 3) to each obstacle box (0 inside)."""
        return box_distances(points, self.box_centers, self.box_half, self.box_yaw)

    def signed_distance(self, p: ArrayLike, i: int) -> float:
        """Signed distance [m] from world point ``p`` to obstacle box ``i``: the Euclidean
        distance outside, minus the depth inside."""
        one = slice(i, i + 1)
        return float(
            box_distances(
                np.asarray(p, float).reshape(1, 3),
                self.box_centers[one],
                self.box_half[one],
                self.box_yaw[one],
                signed=True,
            )[0, 0]
        )

    def nearest_obstacle(self, p: ArrayLike) -> tuple[int, float]:
        """(index, distance [m]) of the obstacle box nearest to world point ``p``; the distance is
        to the true box surface (0 inside). ``(-1, inf)`` when the scene has no obstacles."""
        d = self.obstacle_distances(np.asarray(p, dtype=float).reshape(1, 3))[0]
        if d.size == 0:
            return -1, math.inf
        i = int(np.argmin(d))
        return i, float(d[i])

    def stats(self) -> dict[str, Any]:
        """Summary for timings and the studio: shape, cell count, occupied count, resolution [m]."""
        return {
            "shape": tuple(int(n) for n in self.shape),
            "cells": int(np.prod(self.shape)),
            "occupied": int(np.count_nonzero(self.occupied)),
            "resolution": float(self.resolution),
            "obstacles": len(self.obstacle_names),
        }


# --------------------------------------------------------------------------- building


def build_grid(
    bounds_min: Sequence[float],
    bounds_max: Sequence[float],
    resolution: float,
    obstacles: Iterable[Any],
    max_cells: int = 4_000_000,
) -> OccupancyGrid:
    """Rasterise ``obstacles`` (objects with ``.name``, ``.center`` [m], ``.size`` [m], ``.yaw``
    [rad]) into a grid over ``[bounds_min, bounds_max]`` at ``resolution`` [m].

    Raises ``PlanningError("grid", ...)`` for degenerate bounds or resolution, and when the grid
    would exceed ``max_cells`` cells. Obstacles outside the bounds are kept for distances but
    fill no cells; those partly outside are clipped.
    """
    lo = np.asarray(bounds_min, dtype=float).reshape(3)
    hi = np.asarray(bounds_max, dtype=float).reshape(3)
    res = float(resolution)
    shape = _grid_shape(lo, hi, resolution, max_cells)
    obstacles = obstacles if isinstance(obstacles, tuple) else list(obstacles)
    m = len(obstacles)
    names = tuple(str(o.name) for o in obstacles)
    boxes = box_arrays(obstacles)
    centers, half, yaw = boxes.C, boxes.H, boxes.yaw

    occupied = np.zeros(shape, dtype=bool)
    owner = np.full(shape, -1, dtype=np.int32)
    if (
        m
    ):  # compiled: the cells of each box's bounding block, the first obstacle listed keeps a cell
        _rasterise_kernel(
            lo, res, np.asarray(shape, np.int64), centers, half, yaw, _TOUCH_EPS, occupied, owner
        )

    for a in (occupied, owner, centers, half, yaw, lo, hi):
        a.setflags(write=False)
    return OccupancyGrid(
        origin=lo,
        resolution=res,
        shape=shape,
        occupied=occupied,
        owner=owner,
        bounds_max=hi,
        obstacle_names=names,
        box_centers=centers,
        box_half=half,
        box_yaw=yaw,
    )


def _grid_shape(
    lo: NDArray[np.float64], hi: NDArray[np.float64], resolution: float, max_cells: int
) -> tuple[int, int, int]:
    """Cells per axis of a grid over ``[lo, hi]`` [m] at ``resolution`` [m]: ``ceil((hi - lo) /
    resolution)``, at least 1. ``PlanningError("grid", ...)`` for a resolution that is not a
    positive number, bounds not ``lo < hi`` on every axis, or more than ``max_cells`` cells (its
    ``details`` suggest a resolution, rounded up to the centimetre, that fits)."""
    res = float(resolution)
    if not (math.isfinite(res) and res > 0.0):
        raise PlanningError(
            "grid", f"the grid resolution must be a positive number of metres, got {resolution!r}"
        )
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise PlanningError(
            "grid",
            "the bounds must satisfy min < max on every axis, got "
            f"{point_words(lo)} .. {point_words(hi)}",
        )
    shape_f = np.maximum(np.ceil((hi - lo) / res - 1e-9), 1.0)
    cells = float(np.prod(shape_f))
    if cells > max_cells:
        suggest = res * (cells / max_cells) ** (1.0 / 3.0)
        suggest = math.ceil(suggest * 100.0) / 100.0  # round up to the centimetre
        raise PlanningError(
            "grid",
            f"the occupancy grid would have {int(cells):,} cells "
            f"({int(shape_f[0])} x {int(shape_f[1])} x {int(shape_f[2])} at {res:g} m), "
            f"more than the cap of {max_cells:,}; use a coarser resolution (about {suggest:.2f} m "
            f"or more) or smaller bounds",
            details={
                "cells": int(cells),
                "max_cells": int(max_cells),
                "suggested_resolution": suggest,
            },
        )
    return (int(shape_f[0]), int(shape_f[1]), int(shape_f[2]))


def grid_from_scene(scene: Any, max_cells: int = 4_000_000) -> OccupancyGrid:
    """``build_grid`` on ``scene.bounds.min``, ``scene.bounds.max``, ``scene.resolution`` and
    ``scene.planning_boxes()`` (the box obstacles and the boxes covering the meshes)."""
    return build_grid(
        scene.bounds.min,
        scene.bounds.max,
        scene.resolution,
        scene.planning_boxes(),
        max_cells=max_cells,
    )


def _rasterise_box(
    lo: np.ndarray,
    res: float,
    shape: tuple[int, int, int],
    c: np.ndarray,
    h: np.ndarray,
    yaw: float,
) -> tuple[tuple[slice, slice, slice], np.ndarray] | None:
    """Cells of the box's bounding-box block that overlap the yawed box (separating axes).

    Returns the block's slices and its (ni, nj, nk) bool mask, or None when the box misses the
    grid.
    """
    cy, sy = math.cos(yaw), math.sin(yaw)
    acy, asy = abs(cy), abs(sy)
    # Half extents of the box's world-axis-aligned bounding box.
    ext = np.array([h[0] * acy + h[1] * asy, h[0] * asy + h[1] * acy, h[2]])
    i0 = np.maximum(np.floor((c - ext - lo) / res).astype(np.int64), 0)
    i1 = np.minimum(np.ceil((c + ext - lo) / res).astype(np.int64), np.asarray(shape))  # exclusive
    if np.any(i1 <= i0):
        return None
    hc = 0.5 * res  # half edge of a cell
    xs = lo[0] + (np.arange(i0[0], i1[0]) + 0.5) * res - c[0]
    ys = lo[1] + (np.arange(i0[1], i1[1]) + 0.5) * res - c[1]
    zs = lo[2] + (np.arange(i0[2], i1[2]) + 0.5) * res - c[2]
    dx, dy = xs[:, None], ys[None, :]
    # Separating axes in the xy plane: world x and y (the cell's faces), box u and v (the box's
    # faces).
    cell_on_uv = hc * (acy + asy)  # half extent of a cell projected on u or v
    xy = (
        (np.abs(dx) < ext[0] + hc - _TOUCH_EPS)
        & (np.abs(dy) < ext[1] + hc - _TOUCH_EPS)
        & (np.abs(cy * dx + sy * dy) < h[0] + cell_on_uv - _TOUCH_EPS)
        & (np.abs(-sy * dx + cy * dy) < h[1] + cell_on_uv - _TOUCH_EPS)
    )
    z = np.abs(zs) < h[2] + hc - _TOUCH_EPS
    mask = xy[:, :, None] & z[None, None, :]
    if not mask.any():
        return None
    return (slice(i0[0], i1[0]), slice(i0[1], i1[1]), slice(i0[2], i1[2])), mask


# --------------------------------------------------------------------------- compiled
# The loops over the boxes (numba, ``cache=True``): per box only the cells of its bounding block,
# with the same arithmetic as ``_rasterise_box`` (kept as the readable reference, and for tests).
@njit(cache=True, error_model="numpy")
def _rasterise_kernel(
    lo: NDArray[np.float64],
    res: float,
    shape: NDArray[np.int64],
    C: NDArray[np.float64],
    H: NDArray[np.float64],
    yaw: NDArray[np.float64],
    eps: float,
    occupied: NDArray[np.bool_],
    owner: NDArray[np.int32],
) -> None:
    """Mark in ``occupied`` every cell that overlaps a box with positive volume (separating axes
    x, y, z, u, v; a reach of less than ``eps`` [m] into a cell does not count), and set
    ``owner`` of a cell to the first box that does."""
    hc = 0.5 * res
    for n in range(C.shape[0]):
        cy, sy = math.cos(yaw[n]), math.sin(yaw[n])
        acy, asy = abs(cy), abs(sy)
        h0, h1, h2 = H[n, 0], H[n, 1], H[n, 2]
        ext = (h0 * acy + h1 * asy, h0 * asy + h1 * acy, h2)
        i0 = np.empty(3, np.int64)
        i1 = np.empty(3, np.int64)
        for a in range(3):
            i0[a] = max(int(math.floor((C[n, a] - ext[a] - lo[a]) / res)), 0)
            i1[a] = min(int(math.ceil((C[n, a] + ext[a] - lo[a]) / res)), shape[a])
        cell_on_uv = hc * (acy + asy)
        for i in range(i0[0], i1[0]):
            dx = lo[0] + (i + 0.5) * res - C[n, 0]
            if not abs(dx) < ext[0] + hc - eps:
                continue
            for j in range(i0[1], i1[1]):
                dy = lo[1] + (j + 0.5) * res - C[n, 1]
                if not (
                    abs(dy) < ext[1] + hc - eps
                    and abs(cy * dx + sy * dy) < h0 + cell_on_uv - eps
                    and abs(-sy * dx + cy * dy) < h1 + cell_on_uv - eps
                ):
                    continue
                for k in range(i0[2], i1[2]):
                    dz = lo[2] + (k + 0.5) * res - C[n, 2]
                    if abs(dz) < h2 + hc - eps:
                        occupied[i, j, k] = True
                        if owner[i, j, k] < 0:
                            owner[i, j, k] = n


@njit(cache=True, error_model="numpy")
def _inflate_kernel(
    lo: NDArray[np.float64],
    res: float,
    shape: NDArray[np.int64],
    C: NDArray[np.float64],
    H: NDArray[np.float64],
    yaw: NDArray[np.float64],
    radius: float,
    out: NDArray[np.bool_],
) -> None:
    """Set ``out`` where a cell's centre lies within ``radius`` [m] of a box (inside included)."""
    r2 = radius * radius
    for n in range(C.shape[0]):
        ca, sa = math.cos(yaw[n]), math.sin(yaw[n])
        cy, sy = abs(ca), abs(sa)
        h0, h1, h2 = H[n, 0], H[n, 1], H[n, 2]
        ext = (h0 * cy + h1 * sy + radius, h0 * sy + h1 * cy + radius, h2 + radius)
        i0 = np.empty(3, np.int64)
        i1 = np.empty(3, np.int64)
        for a in range(3):
            i0[a] = max(int(math.floor((C[n, a] - ext[a] - lo[a]) / res)), 0)
            i1[a] = min(int(math.ceil((C[n, a] + ext[a] - lo[a]) / res)) + 1, shape[a])
        for i in range(i0[0], i1[0]):
            X = lo[0] + (i + 0.5) * res - C[n, 0]
            for j in range(i0[1], i1[1]):
                Y = lo[1] + (j + 0.5) * res - C[n, 1]
                u = max(abs(ca * X + sa * Y) - h0, 0.0)
                v = max(abs(-sa * X + ca * Y) - h1, 0.0)
                uv = u * u + v * v
                if uv >= r2:
                    continue
                for k in range(i0[2], i1[2]):
                    w = max(abs(lo[2] + (k + 0.5) * res - C[n, 2]) - h2, 0.0)
                    if uv + w * w < r2:
                        out[i, j, k] = True


@njit(cache=True, error_model="numpy")
def _surface_kernel(
    C: NDArray[np.float64],
    H: NDArray[np.float64],
    yaw: NDArray[np.float64],
    counts: NDArray[np.int64],
    start: NDArray[np.int64],
    out: NDArray[np.float64],
) -> None:
    """Fill ``out[start[n]:start[n + 1]]`` with box ``n``'s face lattice: per face (axis ``a``,
    sign), the points ``lin_b[p] , lin_d[q]`` row-major, ``lin`` spaced as ``np.linspace(-h, h,
    count)``, turned by the box's yaw and moved to its centre."""
    for n in range(C.shape[0]):
        ca, sa = math.cos(yaw[n]), math.sin(yaw[n])
        t = start[n]
        for a in range(3):
            b, d = (1, 2) if a == 0 else ((0, 2) if a == 1 else (0, 1))
            nb, nd = counts[n, b], counts[n, d]
            step_b = (H[n, b] + H[n, b]) / (nb - 1)
            step_d = (H[n, d] + H[n, d]) / (nd - 1)
            for sign in (-1.0, 1.0):
                fa = sign * H[n, a]
                for p in range(nb):
                    vb = H[n, b] if p == nb - 1 else p * step_b - H[n, b]
                    for q in range(nd):
                        vd = H[n, d] if q == nd - 1 else q * step_d - H[n, d]
                        if a == 0:
                            f0, f1, f2 = fa, vb, vd
                        elif a == 1:
                            f0, f1, f2 = vb, fa, vd
                        else:
                            f0, f1, f2 = vb, vd, fa
                        out[t, 0] = f0 * ca - f1 * sa + C[n, 0]
                        out[t, 1] = f0 * sa + f1 * ca + C[n, 1]
                        out[t, 2] = f2 + C[n, 2]
                        t += 1


def warm_up() -> None:
    """Load this module's kernels from numba's cache (or compile them once) on a one-box grid."""
    g = build_grid([0.0, 0.0, 0.0], [0.3, 0.3, 0.3], 0.1, [_WarmBox()])
    g.inflate_exact(0.1)
    g.surface_points(0.1)


@dataclass(frozen=True)
class _WarmBox:
    name: str = "warm-up"
    center: tuple[float, float, float] = (0.15, 0.15, 0.15)
    size: tuple[float, float, float] = (0.1, 0.1, 0.1)
    yaw: float = 0.3


def box_distances(
    points: np.ndarray, centers: np.ndarray, half: np.ndarray, yaw: np.ndarray, signed: bool = False
) -> np.ndarray:
    """(P, M) Euclidean distance [m] from each point (P, 3) to each box (0 inside; minus the depth
    when ``signed``): centres (M, 3), half edge lengths (M, 3) [m], yaws (M,) [rad] about z."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    centers = np.asarray(centers, float).reshape(-1, 3)
    if len(centers) == 0:
        return np.zeros((len(pts), 0))
    rel = pts[:, None, :] - centers[None, :, :]
    c, s = np.cos(yaw)[None, :], np.sin(yaw)[None, :]
    u = c * rel[..., 0] + s * rel[..., 1]  # box frame: R^T (q - c)
    v = -s * rel[..., 0] + c * rel[..., 1]
    local = np.stack([u, v, rel[..., 2]], axis=-1)
    q = np.abs(local) - np.asarray(half, float).reshape(-1, 3)[None, :, :]
    out: NDArray[np.float64] = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
    return out + np.minimum(q.max(axis=-1), 0.0) if signed else out


@dataclass(frozen=True, eq=False)
class BoxArrays:
    """Boxes as arrays: centres ``C`` (M, 3) [m], half edges ``H`` (M, 3) [m], yaws (M,) [rad],
    world bounding boxes ``lo``, ``hi`` (M, 3) [m]. Read-only."""

    C: np.ndarray
    H: np.ndarray
    yaw: np.ndarray
    lo: np.ndarray
    hi: np.ndarray


_BOX_ARRAYS: list[tuple[Any, BoxArrays]] = []


def box_arrays(obstacles: Sequence[Any]) -> BoxArrays:
    """``obstacles`` (objects with ``.center``, ``.size`` [m], ``.yaw`` [rad]) as ``BoxArrays``.
    A scene's obstacles tuple is immutable and read by several stages: the arrays of the last
    few tuples are kept (by identity, the tuple held so that its id is not reused)."""
    for key, arrays in _BOX_ARRAYS:
        if key is obstacles:
            return arrays
    m = len(obstacles)
    C = np.array([o.center for o in obstacles], float).reshape(m, 3)
    H = 0.5 * np.array([o.size for o in obstacles], float).reshape(m, 3)
    yaw = np.array([o.yaw for o in obstacles], float).reshape(m)
    ca, sa = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
    ext = np.stack([ca * H[:, 0] + sa * H[:, 1], sa * H[:, 0] + ca * H[:, 1], H[:, 2]], axis=1)
    arrays = BoxArrays(C, H, yaw, C - ext, C + ext)
    for a in (arrays.C, arrays.H, arrays.yaw, arrays.lo, arrays.hi):
        a.setflags(write=False)
    if isinstance(obstacles, tuple):  # (a list may change under us: not kept)
        _BOX_ARRAYS.insert(0, (obstacles, arrays))
        del _BOX_ARRAYS[4:]
    return arrays


NEAREST_GROUP = 64
"""Consecutive points whose joint bounding box ``nearest_box_distances`` tests first."""
NEAREST_FIRST = 4
"""Boxes per group (the nearest by bounding box) whose exact distances start the upper bounds."""


def nearest_box_distances(
    points: np.ndarray,
    centers: np.ndarray,
    half: np.ndarray,
    yaw: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """For each point (P, 3) [m] the signed distance [m] to the nearest box (negative inside) and
    that box's index (the first of equals); ``(inf, -1)`` without boxes. Exact, at a cost that
    grows with the boxes near each point rather than with all of them (a plot of the clearance
    along a plan's samples: consecutive points close together make it cheap, any order is right).

    Per group of ``NEAREST_GROUP`` consecutive points, the exact distances to the
    ``NEAREST_FIRST`` boxes nearest the group's bounding box give each point an upper bound
    ``U``; a box whose bounding box lies farther than ``max(U, 0)`` from the point is farther than
    ``U`` from it, so only the others are measured (groups first, by their joint box)."""
    pts = np.atleast_2d(np.asarray(points, float)).reshape(-1, 3)
    centers = np.asarray(centers, float).reshape(-1, 3)
    half = np.asarray(half, float).reshape(-1, 3)
    yaw = np.asarray(yaw, float).reshape(-1)
    m, n = len(pts), len(centers)
    if n == 0 or m == 0:
        return np.full(m, np.inf), np.full(m, -1, np.int64)
    search = _NearestSearch(pts, centers, half, yaw)
    groups = len(search.starts)
    step = max(1, 4_000_000 // n)  # groups per chunk: at most 4e6 group-box gaps at a time
    for g0 in range(0, groups, step):
        search.chunk(g0, min(g0 + step, groups))
    return search.best, search.which


def _aabb_gaps(
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    blo: NDArray[np.float64],
    bhi: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Euclidean gaps [m] between axis-aligned boxes ``[lo, hi]`` and ``[blo, bhi]`` (broadcast
    over the leading axes), 0 where they overlap."""
    g = np.maximum(np.maximum(blo - hi, lo - bhi), 0.0)
    gap: NDArray[np.float64] = np.sqrt((g * g).sum(axis=-1))
    return gap


class _NearestSearch:
    """The state of ``nearest_box_distances``: the points (m, 3), the boxes and their axis-aligned
    bounds, the groups of ``NEAREST_GROUP`` consecutive points and their bounding boxes, and per
    point the best distance [m] and box index found so far."""

    def __init__(
        self, pts: np.ndarray, centers: np.ndarray, half: np.ndarray, yaw: np.ndarray
    ) -> None:
        self.pts, self.centers, self.half, self.yaw = pts, centers, half, yaw
        self.best = np.full(len(pts), np.inf)
        self.which = np.full(len(pts), -1, np.int64)
        ca, sa = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
        ext = np.stack(
            [ca * half[:, 0] + sa * half[:, 1], sa * half[:, 0] + ca * half[:, 1], half[:, 2]],
            axis=1,
        )
        self.box_lo, self.box_hi = centers - ext, centers + ext
        m = len(pts)
        self.starts = np.arange(0, m, NEAREST_GROUP)  # the groups' first points
        self.sizes = np.diff(np.append(self.starts, m))
        self.member = np.repeat(np.arange(len(self.starts)), self.sizes)  # each point's group
        self.glo = np.minimum.reduceat(pts, self.starts, axis=0)  # each group's bounding box
        self.ghi = np.maximum.reduceat(pts, self.starts, axis=0)

    def measure(self, rows: np.ndarray, cols: np.ndarray) -> None:
        """Exact distances of the pairs (point ``rows[i]``, box ``cols[i]``), kept where better
        (smaller, or equal from a box listed earlier)."""
        if not len(rows):
            return
        best, which = self.best, self.which
        d = box_distances_pairs(self.pts[rows], self.centers[cols], self.half[cols], self.yaw[cols])
        order = np.lexsort((cols, d, rows))  # per point: the smallest distance, then the first box
        rows, cols, d = rows[order], cols[order], d[order]
        first = np.concatenate([[True], rows[1:] != rows[:-1]])
        r, c, v = rows[first], cols[first], d[first]
        better = (v < best[r]) | ((v == best[r]) & (c < which[r]))
        best[r[better]], which[r[better]] = v[better], c[better]

    def chunk(self, g0: int, g1: int) -> None:
        """The groups ``g0:g1`` (of ``NEAREST_GROUP`` consecutive points each): the
        ``NEAREST_FIRST`` boxes nearest each group's bounding box first, then every box whose
        bounding box lies within the group's, then the point's, upper bound ``max(U, 0)``."""
        pts, m, n = self.pts, len(self.pts), len(self.centers)
        starts, sizes, member, glo, ghi = self.starts, self.sizes, self.member, self.glo, self.ghi
        G = _aabb_gaps(glo[g0:g1, None], ghi[g0:g1, None], self.box_lo[None], self.box_hi[None])
        k = min(NEAREST_FIRST, n)
        first = (
            np.argpartition(G, k - 1, axis=1)[:, :k]
            if k < n
            else np.broadcast_to(np.arange(n), (g1 - g0, n))
        )
        rows = np.arange(starts[g0], starts[g1] if g1 < len(starts) else m)
        self.measure(np.repeat(rows, k), first[member[rows] - g0].ravel())
        limit = np.maximum(self.best[rows], 0.0)
        group_limit = np.maximum.reduceat(limit, starts[g0:g1] - starts[g0])
        gi, gj = np.nonzero(G <= group_limit[:, None] + 1e-9)
        cnt = sizes[g0 + gi]
        rr = (
            np.repeat(starts[g0 + gi], cnt)
            + np.arange(int(cnt.sum()))
            - np.repeat(np.cumsum(cnt) - cnt, cnt)
        )
        jj = np.repeat(gj, cnt)
        gap = _aabb_gaps(pts[rr], pts[rr], self.box_lo[jj], self.box_hi[jj])
        keep = gap <= np.maximum(self.best[rr], 0.0) + 1e-9
        self.measure(rr[keep], jj[keep])


def box_distances_pairs(
    points: np.ndarray, centers: np.ndarray, half: np.ndarray, yaw: np.ndarray
) -> np.ndarray:
    """(P,) signed distance [m] of each point (P, 3) to its own box (``centers``, ``half`` (P, 3),
    ``yaw`` (P,)): the Euclidean distance outside, minus the depth inside."""
    rel = np.asarray(points, float) - centers
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.stack(
        [c * rel[:, 0] + s * rel[:, 1], -s * rel[:, 0] + c * rel[:, 1], rel[:, 2]], axis=1
    )
    q = np.abs(local) - half
    sd: NDArray[np.float64] = np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(
        q.max(axis=1), 0.0
    )
    return sd
