"""The occupancy grid (Sec. IV-A): the scene's boxes rasterised into voxels for the path search.

Conventions of this module, stated once:

- Cell ``(i, j, k)`` is the half-open box ``origin + [i, i+1) x [j, j+1) x [k, k+1) * resolution``
  [m]; its centre is ``origin + (idx + 0.5) * resolution``. ``origin`` is the scene's
  ``bounds.min``. The grid has ``ceil((max - min) / resolution)`` cells per axis, so when the
  extent is not a multiple of the resolution the last layer pokes out past ``bounds.max``.
- Arrays are indexed ``[i, j, k]`` (x, y, z); shapes are ``(nx, ny, nz)``.
- Obstacles are boxes: ``center`` [m], ``size`` (full edge lengths) [m], ``yaw`` [rad] (rotation
  about world z). In the box frame a point ``q`` is inside when ``|R(yaw)^T (q - c)| <= size/2``.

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
from scipy import ndimage

from planner_core.errors import PlanningError

# Overlap tolerance [m]: a box must reach this far into a cell to occupy it (face contact does not).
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
    _cache: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    # ----------------------------------------------------------------- geometry of the grid
    @property
    def bounds_min(self) -> np.ndarray:
        """Lower corner of the planning bounds [m] (same as ``origin``)."""
        return self.origin

    @property
    def upper(self) -> np.ndarray:
        """Upper corner of the last cell, ``origin + shape * resolution`` [m] (>= ``bounds_max``)."""
        return self.origin + np.asarray(self.shape, dtype=float) * self.resolution

    @property
    def half_diagonal(self) -> float:
        """Half the cell's space diagonal, ``resolution * sqrt(3) / 2`` [m]."""
        return self.resolution * math.sqrt(3.0) / 2.0

    def contains(self, p: Sequence[float]) -> bool:
        """True when world point ``p`` [m] lies inside the planning bounds (closed box)."""
        q = np.asarray(p, dtype=float)
        return bool(np.all(q >= self.origin - 1e-9) and np.all(q <= self.bounds_max + 1e-9))

    def index_of(self, p: Sequence[float], clip: bool = False) -> tuple[int, int, int]:
        """Cell index of world point ``p`` [m].

        A point outside the bounds raises ``PlanningError("grid", ...)`` unless ``clip`` is set, in
        which case the nearest cell is returned. Points on ``bounds_max`` map to the last cell.
        """
        q = np.asarray(p, dtype=float).reshape(3)
        if not clip and not self.contains(q):
            raise PlanningError(
                "grid",
                f"point {_fmt(q)} is outside the planning bounds {_fmt(self.origin)} .. {_fmt(self.bounds_max)}",
                point=tuple(float(x) for x in q),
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
        vectorised distance per box over the box's bounding block grown by ``radius``."""
        out = self.occupied.copy()
        lo, res = self.origin, self.resolution
        for c, h, yaw in zip(self.box_centers, self.box_half, self.box_yaw):
            cy, sy = abs(math.cos(yaw)), abs(math.sin(yaw))
            ext = np.array([h[0] * cy + h[1] * sy, h[0] * sy + h[1] * cy, h[2]]) + radius
            i0 = np.maximum(np.floor((c - ext - lo) / res).astype(np.int64), 0)
            i1 = np.minimum(np.ceil((c + ext - lo) / res).astype(np.int64) + 1, np.asarray(self.shape))
            if np.any(i1 <= i0):
                continue
            axes = [lo[a] + (np.arange(i0[a], i1[a]) + 0.5) * res - c[a] for a in range(3)]
            X, Y, Z = np.meshgrid(*axes, indexing="ij")
            ca, sa = math.cos(yaw), math.sin(yaw)
            u = np.abs(ca * X + sa * Y) - h[0]
            v = np.abs(-sa * X + ca * Y) - h[1]
            w = np.abs(Z) - h[2]
            d2 = np.maximum(u, 0) ** 2 + np.maximum(v, 0) ** 2 + np.maximum(w, 0) ** 2
            blk = (slice(i0[0], i1[0]), slice(i0[1], i1[1]), slice(i0[2], i1[2]))
            out[blk] |= d2 < radius * radius
        return out

    def surface_points(self, spacing: float) -> np.ndarray:
        """(N, 3) points [m] on the obstacle boxes' faces, on a square lattice of at most ``spacing``
        per face (edges included). Every point of a box's surface lies within ``spacing / sqrt(2)``
        of one of them: the margin a consumer adds when it treats the points as the obstacles."""
        key = ("surface_points", float(spacing))
        pts = self._cache.get(key)
        if pts is not None:
            return pts
        chunks = []
        for c, h, yaw in zip(self.box_centers, self.box_half, self.box_yaw):
            ca, sa = math.cos(yaw), math.sin(yaw)
            R = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
            lin = [np.linspace(-h[a], h[a], max(2, int(math.ceil(2 * h[a] / spacing)) + 1)) for a in range(3)]
            for a in range(3):
                b, d = [x for x in range(3) if x != a]
                B, D = np.meshgrid(lin[b], lin[d], indexing="ij")
                for sign in (-1.0, 1.0):
                    face = np.empty((B.size, 3))
                    face[:, a] = sign * h[a]
                    face[:, b], face[:, d] = B.ravel(), D.ravel()
                    chunks.append(face @ R.T + c)
        pts = np.concatenate(chunks) if chunks else np.zeros((0, 3))  # edge duplicates are harmless
        pts.setflags(write=False)
        self._cache[key] = pts
        return pts

    # ----------------------------------------------------------------- obstacles
    def obstacle_distances(self, points: np.ndarray) -> np.ndarray:
        """(P, M) Euclidean distance [m] from each point (P, 3) to each obstacle box (0 inside)."""
        return box_distances(points, self.box_centers, self.box_half, self.box_yaw)

    def nearest_obstacle(self, p: Sequence[float]) -> tuple[int, float]:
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
    if not (math.isfinite(res) and res > 0.0):
        raise PlanningError("grid", f"the grid resolution must be a positive number of metres, got {resolution!r}")
    if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
        raise PlanningError("grid", f"the bounds must satisfy min < max on every axis, got {_fmt(lo)} .. {_fmt(hi)}")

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
            details={"cells": int(cells), "max_cells": int(max_cells), "suggested_resolution": suggest},
        )
    shape = (int(shape_f[0]), int(shape_f[1]), int(shape_f[2]))

    obstacles = list(obstacles)
    m = len(obstacles)
    names = tuple(str(o.name) for o in obstacles)
    centers = np.array([np.asarray(o.center, dtype=float).reshape(3) for o in obstacles]).reshape(m, 3)
    half = np.array([np.asarray(o.size, dtype=float).reshape(3) / 2.0 for o in obstacles]).reshape(m, 3)
    yaw = np.array([float(o.yaw) for o in obstacles], dtype=float).reshape(m)

    occupied = np.zeros(shape, dtype=bool)
    owner = np.full(shape, -1, dtype=np.int32)
    for n in range(m):
        sub = _rasterise_box(lo, res, shape, centers[n], half[n], yaw[n])
        if sub is None:
            continue
        (si, sj, sk), mask = sub
        block_owner = owner[si, sj, sk]
        block_owner[mask & (block_owner < 0)] = n  # first obstacle listed keeps the cell
        occupied[si, sj, sk] |= mask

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


def grid_from_scene(scene: Any, max_cells: int = 4_000_000) -> OccupancyGrid:
    """``build_grid`` on ``scene.bounds.min``, ``scene.bounds.max``, ``scene.resolution`` and
    ``scene.obstacles``."""
    return build_grid(scene.bounds.min, scene.bounds.max, scene.resolution, scene.obstacles, max_cells=max_cells)


def _rasterise_box(lo: np.ndarray, res: float, shape: tuple[int, int, int], c: np.ndarray, h: np.ndarray,
                   yaw: float) -> tuple[tuple[slice, slice, slice], np.ndarray] | None:
    """Cells of the box's bounding-box block that overlap the yawed box (separating axes).

    Returns the block's slices and its (ni, nj, nk) bool mask, or None when the box misses the grid.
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
    # Separating axes in the xy plane: world x and y (the cell's faces), box u and v (the box's faces).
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


def _fmt(p: Iterable[float]) -> str:
    return "[" + ", ".join(f"{float(x):.2f}" for x in p) + "]"


def box_distances(points: np.ndarray, centers: np.ndarray, half: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(P, M) Euclidean distance [m] from each point (P, 3) to each box (0 inside): centres (M, 3),
    half edge lengths (M, 3) [m], yaws (M,) [rad] about z."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    centers = np.asarray(centers, float).reshape(-1, 3)
    if len(centers) == 0:
        return np.zeros((len(pts), 0))
    rel = pts[:, None, :] - centers[None, :, :]
    c, s = np.cos(yaw)[None, :], np.sin(yaw)[None, :]
    u = c * rel[..., 0] + s * rel[..., 1]  # box frame: R^T (q - c)
    v = -s * rel[..., 0] + c * rel[..., 1]
    local = np.stack([u, v, rel[..., 2]], axis=-1)
    out = np.maximum(np.abs(local) - np.asarray(half, float).reshape(-1, 3)[None, :, :], 0.0)
    return np.linalg.norm(out, axis=-1)
