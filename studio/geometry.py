"""Pure geometry for drawing (numpy only, world frame z-up, metres): polylines to segments, box
edges, points in yawed boxes, disk and cylinder meshes, arrows, merged meshes. No viser here."""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from planner_core.frames import yaw_matrix


def segments_of(polyline: np.ndarray) -> np.ndarray:
    """Consecutive points (m, 3) -> segments (m-1, 2, 3)."""
    p = np.asarray(polyline, float)
    return np.stack([p[:-1], p[1:]], axis=1)


def box_edges(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The 12 edges (12, 2, 3) of the axis-aligned box ``lo .. hi``."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)], float)
    corners = lo + c * (hi - lo)
    edges = [(i, j) for i in range(8) for j in range(i + 1, 8) if np.sum(np.abs(c[i] - c[j])) == 1]
    return np.array([[corners[i], corners[j]] for i, j in edges])


def floor_grid(
    lo: np.ndarray, hi: np.ndarray, cell: float = 0.5, section: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """The floor's grid lines (k, 2, 3) at height ``lo[2]``: every ``cell`` [m] from the room's
    corner, and apart those on a multiple of ``section`` [m] (drawn stronger), each line across the
    whole room."""
    cells: list[tuple[np.ndarray, np.ndarray]] = []
    sections: list[tuple[np.ndarray, np.ndarray]] = []
    for axis in (0, 1):
        other = 1 - axis
        n = int(math.floor((hi[axis] - lo[axis]) / cell + 1e-9))
        for k in range(n + 1):
            v = lo[axis] + k * cell
            a, b = np.array(lo, float), np.array(lo, float)
            a[axis] = b[axis] = v
            b[other] = hi[other]
            on_section = abs((k * cell / section) - round(k * cell / section)) < 1e-9
            (sections if on_section else cells).append((a, b))
    return (
        np.array(cells, float).reshape(-1, 2, 3),
        np.array(sections, float).reshape(-1, 2, 3),
    )


def obstacle_box_edges(o) -> np.ndarray:
    """Edges (12, 2, 3) of a yawed box obstacle, in the world frame."""
    h = 0.5 * np.asarray(o.size, float)
    return box_edges(-h, h) @ yaw_matrix(o.yaw).T + np.asarray(o.center, float)


def mesh_feature_edges(
    vertices: np.ndarray, faces: np.ndarray, angle_deg: float = 20.0
) -> np.ndarray:
    """The edges (k, 2, 3) of a triangle mesh worth drawing: those on its border (in one face) and
    those whose two faces meet at more than ``angle_deg`` [deg] (a flat face's diagonals are
    not drawn), in the vertices' frame."""
    V, F = np.asarray(vertices, float), np.asarray(faces, np.int64)
    if len(F) == 0:
        return np.zeros((0, 2, 3))
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
    face = np.tile(np.arange(len(F)), 3)
    order = np.lexsort((e[:, 1], e[:, 0]))
    e, face = e[order], face[order]
    first = np.ones(len(e), bool)
    first[1:] = np.any(e[1:] != e[:-1], axis=1)
    start = np.flatnonzero(first)
    count = np.diff(np.append(start, len(e)))
    # an edge in two faces: its dihedral from their normals; in one (or more than two): drawn
    pair = count == 2
    cos_limit = math.cos(math.radians(angle_deg))
    a, b = face[start[pair]], face[start[pair] + 1]
    sharp = np.ones(len(start), bool)
    sharp[pair] = np.einsum("ij,ij->i", n[a], n[b]) < cos_limit
    keep = e[start[sharp]]
    return np.stack([V[keep[:, 0]], V[keep[:, 1]]], axis=1)


def points_in_obstacles(points: np.ndarray, obstacles: Iterable, margin: float = 0.0) -> np.ndarray:
    """For points (n, 3): the index of an obstacle box (inflated by ``margin``) each lies in, or
    -1."""
    pts = np.atleast_2d(np.asarray(points, float))
    out = np.full(len(pts), -1)
    for k, o in enumerate(obstacles):
        c, s = math.cos(o.yaw), math.sin(o.yaw)
        d = pts - np.asarray(o.center, float)
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
        inside = np.all(np.abs(local) <= 0.5 * np.asarray(o.size) + margin, axis=1)
        out[(out < 0) & inside] = k
    return out


def disk_mesh(radius: float, z: float, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """A flat disk of ``radius`` [m] at height ``z`` [m]: vertices (n+1, 3), faces (n, 3)."""
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    v = np.vstack(
        [[0.0, 0.0, z], np.stack([radius * np.cos(a), radius * np.sin(a), np.full(n, z)], axis=1)]
    )
    f = np.array([[0, 1 + k, 1 + (k + 1) % n] for k in range(n)])
    return v, f


def cylinder_mesh(radius: float, height: float, n: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """A closed cylinder of ``radius`` and ``height`` [m] centred on the origin, its axis z:
    vertices (2n+2, 3), faces (4n, 3) wound outward."""
    a = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a), np.zeros(n)], axis=1)
    h = 0.5 * height
    v = np.vstack([ring + [0.0, 0.0, h], ring - [0.0, 0.0, h], [[0.0, 0.0, h], [0.0, 0.0, -h]]])
    k = np.arange(n)
    k1 = (k + 1) % n
    top, bottom = 2 * n, 2 * n + 1
    f = np.vstack(
        [
            np.stack([np.full(n, top), k, k1], axis=1),
            np.stack([np.full(n, bottom), n + k1, n + k], axis=1),
            np.stack([k, n + k, n + k1], axis=1),
            np.stack([k, n + k1, k1], axis=1),
        ]
    )
    return v, f


def arrow_segments(a: np.ndarray, b: np.ndarray, head: float = 0.08) -> np.ndarray:
    """Segments (3, 2, 3) of an arrow from ``a`` to ``b`` [m]: the shaft and two strokes of the head
    at ``b``, in a vertical plane (a horizontal one for a vertical arrow)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    n = float(np.linalg.norm(d))
    if n < 1e-9:
        return np.stack([a, b])[None].repeat(3, axis=0)
    d /= n
    side = np.cross(d, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.array([1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    h = min(head, 0.5 * n)
    return np.array([[a, b], [b, b - h * d + 0.5 * h * side], [b, b - h * d - 0.5 * h * side]])


def merge_meshes(
    meshes: Iterable[tuple[np.ndarray, np.ndarray]],
) -> tuple[np.ndarray, np.ndarray] | None:
    vs, fs, off = [], [], 0
    for v, f in meshes:
        vs.append(v)
        fs.append(f + off)
        off += len(v)
    if not vs:
        return None
    return np.vstack(vs), np.vstack(fs)
