"""Mesh obstacles: a mesh file read with trimesh, and the conservative cover of boxes the
planner's stages see in its place (docs/scene-format.md, "Mesh obstacles").

Frames. A mesh file's coordinates ``v`` [m] are the obstacle's own frame, z up (a GLB file is y up
by the glTF standard and is turned to z up as it is read: ``(x, y, z) -> (x, -z, y)``). The
obstacle places them in the world at ``p = position + R_z(yaw) (s * v)``, ``s`` the per-axis scale
of the file's frame (before the yaw).

The cover. At the scene's grid resolution ``h`` [m] the scaled mesh ``s * v`` is voxelised on a
lattice of its own frame, ``n_a = max(1, ceil(e_a / h - TOUCH))`` cells along each axis over its
extent ``e`` and centred on its bounding box, so a mesh box whose edges are multiples of ``h`` is
covered by itself (a mesh at most ``TOUCH h`` wider than its lattice is clipped to it, and the
boxes on the lattice's faces reach out to the mesh's bounding box again). A cell is in the cover
when

- a triangle meets it (the separating-axis test of Akenine-Moeller, 13 axes): a solid mesh's
  triangles against the cell shrunk by ``TOUCH * h``, so that a face lying in a cell's face selects
  only the cell behind it; a surface's against the cell grown by as much, selecting both;
- or, for a solid mesh, its centre is inside: the winding number, the signed crossings of a
  vertical ray (upward faces +1, downward -1) above the centre, is not zero (the non-zero rule: a
  union of overlapping closed parts, like a rack's shelves through its uprights, is inside
  wherever one part is).

Runs of cover cells are merged greedily (along x, then y, then z) into boxes of the mesh frame.

Why it contains the mesh. A surface's every point lies in a closed cell that its triangle meets
(grown cells: contact counts). A solid's surface point ``q`` has the solid on one side: some cell
``A`` whose closed box holds ``q`` holds solid of positive volume. Either a triangle passes through
``A`` deeper than ``TOUCH * h`` (``A`` is selected by it), or the surface leaves ``A``'s interior
alone but for slivers thinner than ``TOUCH * h``, so ``A`` is inside but for those, its centre
included (``A`` is selected by its winding number). So the cover holds the mesh to within
``TOUCH * h`` (1e-6 m at 0.1 m), and every cell of it meets the mesh's solid or surface: the cover
lies within a cell's diagonal ``sqrt(3) h`` of the mesh.

Everything here is pure: results are kept per file (by its path, size, modification time and
inode) and per cover (the geometry's digest, the scale, ``h``, solid or not), so that the studio's
drags, which validate the scene again many times a second, read and voxelise a mesh once.
"""

from __future__ import annotations

import hashlib
import io
import math
import os
import stat
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from . import limits

SUFFIXES = {".stl": "stl", ".obj": "obj", ".ply": "ply", ".glb": "glb"}
"""The mesh file formats read, by (lower-case) suffix, and trimesh's name of each."""
TOUCH = 1e-5
"""How far [in cells] a triangle must reach into a cell to select it (solid meshes), or may stay
outside it and still select it (surfaces): above the rounding of a binary STL's float32
coordinates (1e-7 m at 2 m), so that a face on a cell boundary selects one cell, not two."""
_FILE_CACHE = 16
_COVER_CACHE = 64
_lock = threading.Lock()  # the studio validates scenes from several threads
_files: OrderedDict[tuple[str, int, int, int], MeshGeometry] = OrderedDict()
"""Meshes read, by (path, size [bytes], modification time [ns], inode)."""
_covers: OrderedDict[tuple[str, tuple[float, ...], float, bool, int], Cover] = OrderedDict()
"""Covers made, by (digest, scale, h [m], solid, max_boxes)."""


class MeshError(ValueError):
    """A mesh file that cannot be an obstacle: ``problem`` says why, in words (the scene loader
    names the file and the field)."""

    def __init__(self, problem: str):
        self.problem = problem
        super().__init__(problem)


@dataclass(frozen=True, eq=False)
class MeshGeometry:
    """A mesh as read: ``vertices`` (n, 3) [m, file frame, z up] float64, ``faces`` (m, 3) int64
    (counter-clockwise seen from outside where ``closed``), both read-only. ``closed``: every edge
    lies in exactly two faces, consistently oriented (the mesh has an inside); ``digest``: SHA-256
    of the arrays, which names the geometry in scene digests and plan files. Equal when their
    digests are (pickles keep the arrays: the studio's planning process gets them whole)."""

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    closed: bool
    digest: str

    def __post_init__(self) -> None:
        for a in (self.vertices, self.faces):
            a.setflags(write=False)

    def __setstate__(self, state: dict[str, Any]) -> None:
        # unpickled arrays are writable: freeze them again
        self.__dict__.update(state)
        self.__post_init__()

    def __eq__(self, other: object) -> bool:
        return isinstance(other, MeshGeometry) and other.digest == self.digest

    def __hash__(self) -> int:
        return hash(self.digest)

    def __repr__(self) -> str:
        return (
            f"MeshGeometry({len(self.vertices)} vertices, {len(self.faces)} faces, "
            f"{self.digest[:12]})"
        )


def geometry_digest(vertices: ArrayLike, faces: ArrayLike) -> str:
    """SHA-256 (hex) of float64 ``vertices`` and int64 ``faces``, little-endian, with their
    shapes."""
    h = hashlib.sha256(b"aerial-pnp mesh 1;")
    for a, dt in ((vertices, "<f8"), (faces, "<i8")):
        a = np.ascontiguousarray(a, dtype=dt)
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def make_geometry(vertices: ArrayLike, faces: ArrayLike) -> MeshGeometry:
    """A ``MeshGeometry`` of arrays already in memory (a plan's embedded mesh, tests): the same
    checks as a file's but the file's own (``MeshError``)."""
    V = np.array(vertices, dtype=np.float64)
    F = np.array(faces, dtype=np.int64)
    if V.ndim != 2 or V.shape[1] != 3 or F.ndim != 2 or F.shape[1] != 3:
        raise MeshError(f"vertices must be (n, 3) and faces (m, 3), got {V.shape} and {F.shape}")
    if len(F) == 0:
        raise MeshError("holds no triangles")
    if len(V) > limits.MAX_MESH_VERTICES:
        raise MeshError(f"{len(V):,} vertices, beyond the limit of {limits.MAX_MESH_VERTICES:,}")
    if len(F) > limits.MAX_MESH_FACES:
        raise MeshError(f"{len(F):,} triangles, beyond the limit of {limits.MAX_MESH_FACES:,}")
    if not np.isfinite(V).all():
        raise MeshError("a vertex coordinate is not a finite number")
    if F.min() < 0 or F.max() >= len(V):
        raise MeshError(
            f"a face refers to a vertex that does not exist (vertices 0 .. {len(V) - 1})"
        )
    if np.abs(V).max() > limits.MAX_SIZE:
        raise MeshError(
            f"a vertex lies {np.abs(V).max():,.0f} m from the file's origin, beyond the limit of "
            f"{limits.MAX_SIZE:,.0f} m"
        )
    closed, problem = _closed(F)
    if closed and _signed_volume(V, F) < 0.0:
        F = F[:, ::-1].copy()  # closed but inside out: turned outward (the inside is the same)
    return MeshGeometry(V, F, closed and problem is None, geometry_digest(V, F))


def _edge_keys(F: NDArray[np.int64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Each face's three edges as one integer each: (directed ``a n + b``, undirected
    ``min n + max``), ``n`` above every vertex index (a 1-d sort, not one of rows)."""
    n = int(F.max()) + 1
    a, b = F.reshape(-1), F[:, [1, 2, 0]].reshape(-1)
    return a * n + b, np.minimum(a, b) * n + np.maximum(a, b)


def _closed(F: NDArray[np.int64]) -> tuple[bool, str | None]:
    """(every edge in exactly two faces, None or why the orientation is inconsistent)."""
    directed, undirected = _edge_keys(F)
    _, counts = np.unique(undirected, return_counts=True)
    if np.any(counts != 2):
        return False, None
    if len(np.unique(directed)) != len(directed):  # an edge run the same way by both its faces
        return (
            True,
            "its faces are not consistently oriented "
            "(an edge runs the same way in both of its faces)",
        )
    return True, None


def open_edges(F: NDArray[np.int64]) -> tuple[int, int]:
    """(edges in one face only, edges in more than two) of the faces ``F`` (m, 3)."""
    _, counts = np.unique(_edge_keys(F)[1], return_counts=True)
    return int((counts == 1).sum()), int((counts > 2).sum())


def closed_problem(geometry: MeshGeometry) -> str:
    """Why ``geometry`` has no inside, in words (for a solid obstacle's refusal)."""
    one, many = open_edges(geometry.faces)
    if one or many:
        parts = ([f"{one:,} edges lie in one face only (a hole)"] if one else []) + (
            [f"{many:,} edges in more than two faces"] if many else []
        )
        return "not watertight: " + " and ".join(parts)
    return _closed(geometry.faces)[1] or "not watertight"


def _signed_volume(V: NDArray[np.float64], F: NDArray[np.int64]) -> float:
    """Signed volume [m^3] of a closed mesh, ``sum det(v0, v1, v2) / 6`` (positive when outward)."""
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def read_mesh(path: str) -> MeshGeometry:
    """The mesh of the file ``path`` (STL, OBJ, PLY or GLB, by suffix), kept while the file keeps
    its size, modification time and inode. Raises ``MeshError`` for a file that is missing,
    unreadable, not a regular file, of another format, beyond ``limits.MAX_MESH_BYTES``, not a mesh
    of that format, empty, beyond the vertex or face limits or with coordinates beyond
    ``limits.MAX_SIZE``."""
    suffix = os.path.splitext(path)[1].lower()
    if suffix not in SUFFIXES:
        raise MeshError(
            f"unsupported mesh format {suffix or '(no suffix)'!r}: STL, OBJ, PLY or GLB "
            "(.stl, .obj, .ply, .glb)"
        )
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise MeshError("file not found") from None
    except OSError as e:
        raise MeshError(f"cannot read the file: {e.strerror or e}") from None
    if not stat.S_ISREG(info.st_mode):
        raise MeshError("not a regular file")
    if info.st_size == 0:
        raise MeshError("empty file")
    if info.st_size > limits.MAX_MESH_BYTES:
        raise MeshError(
            f"{info.st_size:,} bytes, beyond the limit of {limits.MAX_MESH_BYTES:,} for a mesh file"
        )
    key = (path, info.st_size, info.st_mtime_ns, info.st_ino)
    with _lock:
        if key in _files:
            _files.move_to_end(key)
            return _files[key]
    try:
        with open(path, "rb") as f:
            data = f.read(limits.MAX_MESH_BYTES + 1)
    except OSError as e:
        raise MeshError(f"cannot read the file: {e.strerror or e}") from None
    geometry = parse_mesh(data, SUFFIXES[suffix])
    with _lock:
        _files[key] = geometry
        while len(_files) > _FILE_CACHE:
            _files.popitem(last=False)
    return geometry


def parse_mesh(data: bytes, file_type: str) -> MeshGeometry:
    """The mesh of a file's bytes (``file_type`` one of ``SUFFIXES``' values); ``MeshError``
    otherwise. trimesh merges the vertices an STL file repeats per triangle; a GLB's scene is
    flattened with its transforms and turned from y up to z up."""
    import trimesh  # 0.3 s to import: only scenes with meshes pay it

    name = file_type.upper()
    try:
        mesh = trimesh.load(io.BytesIO(data), file_type=file_type, force="mesh", process=True)
    except Exception as e:  # noqa: BLE001 - trimesh's loaders raise anything on a damaged file
        raise MeshError(
            f"not a readable {name} file ({type(e).__name__}: {_one_line(e)})"
        ) from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise MeshError(f"holds no triangles (not a mesh in {name} format, or an empty one)")
    V = np.asarray(mesh.vertices, dtype=np.float64)
    if file_type == "glb":
        V = np.stack([V[:, 0], -V[:, 2], V[:, 1]], axis=1)
    return make_geometry(V, np.asarray(mesh.faces, dtype=np.int64))


def _one_line(e: Exception) -> str:
    s = " ".join(str(e).split())
    return s if len(s) <= 120 else s[:117] + "..."


# ----------------------------------------------------------------------------- the cover
@dataclass(frozen=True, eq=False)
class Cover:
    """Boxes of the mesh frame whose union holds the scaled mesh: centres (k, 3) and full edge
    lengths (k, 3) [m]; ``cells`` the lattice's cell count, ``occupied`` how many it covers."""

    centers: NDArray[np.float64]
    sizes: NDArray[np.float64]
    cells: int
    occupied: int


def lattice(
    geometry: MeshGeometry, scale: NDArray[np.float64], h: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The cover lattice of the mesh scaled by ``scale`` (3,) at ``h`` [m]: its lower corner (3,)
    [m] and cells per axis (3,) int64, centred on the scaled mesh's bounding box."""
    V = geometry.vertices * scale
    lo, hi = V.min(axis=0), V.max(axis=0)
    n = np.maximum(1, np.ceil((hi - lo) / h - TOUCH)).astype(np.int64)
    return 0.5 * (lo + hi) - 0.5 * n * h, n


def cover_tests(geometry: MeshGeometry, scale: NDArray[np.float64], h: float) -> int:
    """Triangle-cell tests the cover costs: the cells of each triangle's bounding block (the
    limit ``limits.MAX_COVER_TESTS`` bounds the voxelisation's time)."""
    origin, n = lattice(geometry, scale, h)
    T = (geometry.vertices * scale)[geometry.faces]
    i0 = np.clip(np.floor((T.min(axis=1) - origin) / h), 0, n - 1)
    i1 = np.clip(np.floor((T.max(axis=1) - origin) / h), 0, n - 1)
    return int(np.prod(i1 - i0 + 1, axis=1).sum())


def cover(
    geometry: MeshGeometry,
    scale: ArrayLike,
    h: float,
    solid: bool,
    max_boxes: int = limits.MAX_COVER_BOXES,
) -> Cover:
    """The cover of the mesh scaled by ``scale`` (3,) at resolution ``h`` [m] (module docstring),
    at most ``max_boxes + 1`` boxes (more means: beyond the limit). Solid meshes must be closed."""
    scale = np.asarray(scale, float).reshape(3)
    key = (geometry.digest, tuple(float(s) for s in scale), float(h), bool(solid), int(max_boxes))
    with _lock:
        if key in _covers:
            _covers.move_to_end(key)
            return _covers[key]
    V = geometry.vertices * scale
    origin, n = lattice(geometry, scale, h)
    top = origin + n * h
    V = np.clip(
        V, origin, top
    )  # at most TOUCH h: the boxes on the lattice's faces reach out again below
    occ = np.zeros(tuple(int(k) for k in n), dtype=np.bool_)
    half = 0.5 * h * (1.0 - 2.0 * TOUCH if solid else 1.0 + 2.0 * TOUCH)
    _surface_cells(V, geometry.faces, origin, float(h), half, occ)
    if solid:
        _fill_inside(V, geometry.faces, origin, float(h), occ)
    boxes, count = _merge(occ, int(max_boxes) + 1)
    boxes = boxes[:count]
    lo = origin + boxes[:, :3] * h
    hi = origin + boxes[:, 3:] * h
    mesh_lo, mesh_hi = (
        (geometry.vertices * scale).min(axis=0),
        (geometry.vertices * scale).max(axis=0),
    )
    lo = np.where(boxes[:, :3] == 0, np.minimum(lo, mesh_lo), lo)
    hi = np.where(boxes[:, 3:] == n, np.maximum(hi, mesh_hi), hi)
    c = Cover(0.5 * (lo + hi), hi - lo, int(occ.size), int(occ.sum()))
    for a in (c.centers, c.sizes):
        a.setflags(write=False)
    with _lock:
        _covers[key] = c
        while len(_covers) > _COVER_CACHE:
            _covers.popitem(last=False)
    return c


def world_vertices(
    geometry: MeshGeometry, position: ArrayLike, yaw: float, scale: ArrayLike
) -> NDArray[np.float64]:
    """(n, 3) [m]: ``position + R_z(yaw) (scale * v)`` for the mesh's vertices."""
    V = geometry.vertices * np.asarray(scale, np.float64).reshape(3)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack(
        [c * V[:, 0] - s * V[:, 1], s * V[:, 0] + c * V[:, 1], V[:, 2]], axis=1
    ) + np.asarray(position, np.float64)


@njit(cache=True)
def _tri_box(
    c0: float,
    c1: float,
    c2: float,
    hb: float,
    a0: float,
    a1: float,
    a2: float,
    b0: float,
    b1: float,
    b2: float,
    d0: float,
    d1: float,
    d2: float,
) -> bool:
    """Whether the triangle (a, b, d) meets the cube of centre c and half edge ``hb`` (closed:
    touching counts), by the 13 separating axes of Akenine-Moeller."""
    a0, a1, a2 = a0 - c0, a1 - c1, a2 - c2
    b0, b1, b2 = b0 - c0, b1 - c1, b2 - c2
    d0, d1, d2 = d0 - c0, d1 - c1, d2 - c2
    # the box's axes: the triangle's bounding box against the cube
    if min(a0, b0, d0) > hb or max(a0, b0, d0) < -hb:
        return False
    if min(a1, b1, d1) > hb or max(a1, b1, d1) < -hb:
        return False
    if min(a2, b2, d2) > hb or max(a2, b2, d2) < -hb:
        return False
    # the nine cross products of the box's axes and the triangle's edges
    for e in range(3):
        if e == 0:
            e0, e1, e2 = b0 - a0, b1 - a1, b2 - a2
        elif e == 1:
            e0, e1, e2 = d0 - b0, d1 - b1, d2 - b2
        else:
            e0, e1, e2 = a0 - d0, a1 - d1, a2 - d2
        # x cross e = (0, -e2, e1)
        p, q, w = -e2 * a1 + e1 * a2, -e2 * b1 + e1 * b2, -e2 * d1 + e1 * d2
        r = hb * (abs(e2) + abs(e1))
        if min(p, q, w) > r or max(p, q, w) < -r:
            return False
        # y cross e = (e2, 0, -e0)
        p, q, w = e2 * a0 - e0 * a2, e2 * b0 - e0 * b2, e2 * d0 - e0 * d2
        r = hb * (abs(e2) + abs(e0))
        if min(p, q, w) > r or max(p, q, w) < -r:
            return False
        # z cross e = (-e1, e0, 0)
        p, q, w = -e1 * a0 + e0 * a1, -e1 * b0 + e0 * b1, -e1 * d0 + e0 * d1
        r = hb * (abs(e1) + abs(e0))
        if min(p, q, w) > r or max(p, q, w) < -r:
            return False
    # the triangle's normal: its plane against the cube
    u0, u1, u2 = b0 - a0, b1 - a1, b2 - a2
    v0, v1, v2 = d0 - a0, d1 - a1, d2 - a2
    n0, n1, n2 = u1 * v2 - u2 * v1, u2 * v0 - u0 * v2, u0 * v1 - u1 * v0
    return abs(n0 * a0 + n1 * a1 + n2 * a2) <= hb * (abs(n0) + abs(n1) + abs(n2))


@njit(cache=True)
def _surface_cells(
    V: NDArray[np.float64],
    F: NDArray[np.int64],
    origin: NDArray[np.float64],
    h: float,
    hb: float,
    occ: NDArray[np.bool_],
) -> None:
    """Set ``occ`` at every cell (centre ``origin + (i + 1/2) h``) the cube of half edge ``hb``
    about whose centre meets a triangle; only the cells of each triangle's bounding block are
    tried."""
    n = occ.shape
    g = abs(hb - 0.5 * h)
    for t in range(F.shape[0]):
        a, b, d = F[t, 0], F[t, 1], F[t, 2]
        i0 = np.empty(3, np.int64)
        i1 = np.empty(3, np.int64)
        for k in range(3):
            lo = min(V[a, k], V[b, k], V[d, k])
            hi = max(V[a, k], V[b, k], V[d, k])
            i0[k] = max(int(math.floor((lo - g - origin[k]) / h)), 0)
            i1[k] = min(int(math.floor((hi + g - origin[k]) / h)), n[k] - 1)
        for i in range(i0[0], i1[0] + 1):
            cx = origin[0] + (i + 0.5) * h
            for j in range(i0[1], i1[1] + 1):
                cy = origin[1] + (j + 0.5) * h
                for k in range(i0[2], i1[2] + 1):
                    if occ[i, j, k]:
                        continue
                    cz = origin[2] + (k + 0.5) * h
                    if _tri_box(
                        cx,
                        cy,
                        cz,
                        hb,
                        V[a, 0],
                        V[a, 1],
                        V[a, 2],
                        V[b, 0],
                        V[b, 1],
                        V[b, 2],
                        V[d, 0],
                        V[d, 1],
                        V[d, 2],
                    ):
                        occ[i, j, k] = True


# The columns' rays pass this far [cells] from the cell centres, off any grid-aligned edge: a ray
# through a projected edge or vertex would count a crossing twice or not at all. A centre that
# close to the surface is in a cell the surface meets, which the surface test selects anyway.
_RAY_OFFSET = (0.41421356e-6, 0.73205081e-6)


@njit(cache=True)
def _column_hits(
    V: NDArray[np.float64],
    F: NDArray[np.int64],
    origin: NDArray[np.float64],
    h: float,
    n0: int,
    n1: int,
    count: NDArray[np.int64],
    zs: NDArray[np.float64],
    signs: NDArray[np.int64],
    start: NDArray[np.int64],
) -> None:
    """One pass over the triangles: for each column ``(i, j)`` whose ray (x, y) lies in a
    triangle's projection, the crossing's height and sign (+1 for a face whose normal points up).
    ``count`` only counts them when ``zs`` is empty; otherwise fills from ``start``."""
    fill = zs.shape[0] > 0
    ox = origin[0] + _RAY_OFFSET[0] * h
    oy = origin[1] + _RAY_OFFSET[1] * h
    for t in range(F.shape[0]):
        a, b, d = F[t, 0], F[t, 1], F[t, 2]
        ax, ay, bx, by, dx, dy = V[a, 0], V[a, 1], V[b, 0], V[b, 1], V[d, 0], V[d, 1]
        area = (bx - ax) * (dy - ay) - (by - ay) * (dx - ax)  # twice the signed projected area
        if area == 0.0:
            continue  # a vertical face: the rays run along it
        sgn = 1 if area > 0.0 else -1
        i0 = max(int(math.ceil((min(ax, bx, dx) - ox) / h - 0.5)), 0)
        i1 = min(int(math.floor((max(ax, bx, dx) - ox) / h - 0.5)), n0 - 1)
        j0 = max(int(math.ceil((min(ay, by, dy) - oy) / h - 0.5)), 0)
        j1 = min(int(math.floor((max(ay, by, dy) - oy) / h - 0.5)), n1 - 1)
        for i in range(i0, i1 + 1):
            x = ox + (i + 0.5) * h
            for j in range(j0, j1 + 1):
                y = oy + (j + 0.5) * h
                w0 = ((bx - x) * (dy - y) - (by - y) * (dx - x)) * sgn
                w1 = ((dx - x) * (ay - y) - (dy - y) * (ax - x)) * sgn
                w2 = ((ax - x) * (by - y) - (ay - y) * (bx - x)) * sgn
                if w0 < 0.0 or w1 < 0.0 or w2 < 0.0:
                    continue
                c = i * n1 + j
                if fill:
                    s = w0 + w1 + w2
                    z = (w0 * V[a, 2] + w1 * V[b, 2] + w2 * V[d, 2]) / s
                    zs[start[c] + count[c]] = z
                    signs[start[c] + count[c]] = sgn
                count[c] += 1


@njit(cache=True)
def _fill_inside(
    V: NDArray[np.float64],
    F: NDArray[np.int64],
    origin: NDArray[np.float64],
    h: float,
    occ: NDArray[np.bool_],
) -> None:
    """Set ``occ`` at every cell whose centre has a non-zero winding number: the signed crossings
    of the column's vertical ray above it (the faces' outward normals up +1, down -1)."""
    n0, n1, n2 = occ.shape
    count = np.zeros(n0 * n1, np.int64)
    _column_hits(V, F, origin, h, n0, n1, count, np.empty(0), np.empty(0, np.int64), count)
    start = np.zeros(n0 * n1 + 1, np.int64)
    for c in range(n0 * n1):
        start[c + 1] = start[c] + count[c]
    zs = np.empty(start[-1])
    signs = np.empty(start[-1], np.int64)
    count[:] = 0
    if start[-1] == 0:
        return
    _column_hits(V, F, origin, h, n0, n1, count, zs, signs, start)
    for c in range(n0 * n1):
        m = count[c]
        if m == 0:
            continue
        z = zs[start[c] : start[c] + m]
        s = signs[start[c] : start[c] + m]
        order = np.argsort(z)
        above = 0  # the winding number at the bottom of the column: every crossing is above
        for q in range(m):
            above += s[order[q]]
        i, j = c // n1, c % n1
        q = 0
        for k in range(n2):
            zc = origin[2] + (k + 0.5) * h
            while q < m and z[order[q]] <= zc:
                above -= s[order[q]]
                q += 1
            if above != 0:
                occ[i, j, k] = True


@njit(cache=True)
def _merge(occ: NDArray[np.bool_], cap: int) -> tuple[NDArray[np.int64], int]:
    """Greedy boxes over ``occ``: from each cell not yet covered, the run along x, then as many
    rows along y, then as many layers along z as are wholly occupied and not yet covered. Returns
    ``(boxes (cap, 6) int64 [i0, j0, k0, i1, j1, k1) half-open, count)``; stops at ``cap``."""
    n0, n1, n2 = occ.shape
    used = np.zeros(occ.shape, np.bool_)
    boxes = np.zeros((cap, 6), np.int64)
    count = 0
    for k in range(n2):
        for j in range(n1):
            for i in range(n0):
                if not occ[i, j, k] or used[i, j, k]:
                    continue
                if count == cap:
                    return boxes, count
                i1 = i + 1
                while i1 < n0 and occ[i1, j, k] and not used[i1, j, k]:
                    i1 += 1
                j1 = j + 1
                while j1 < n1:
                    ok = True
                    for x in range(i, i1):
                        if not occ[x, j1, k] or used[x, j1, k]:
                            ok = False
                            break
                    if not ok:
                        break
                    j1 += 1
                k1 = k + 1
                while k1 < n2:
                    ok = True
                    for y in range(j, j1):
                        for x in range(i, i1):
                            if not occ[x, y, k1] or used[x, y, k1]:
                                ok = False
                                break
                        if not ok:
                            break
                    if not ok:
                        break
                    k1 += 1
                used[i:i1, j:j1, k:k1] = True
                boxes[count, 0], boxes[count, 1], boxes[count, 2] = i, j, k
                boxes[count, 3], boxes[count, 4], boxes[count, 5] = i1, j1, k1
                count += 1
    return boxes, count


def warm_up() -> None:
    """Load the cover kernels from numba's cache (or compile them once) on a unit cube."""
    V = np.array([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
    F = np.array(
        [
            [1, 3, 0],
            [4, 1, 0],
            [0, 3, 2],
            [2, 4, 0],
            [1, 7, 3],
            [5, 1, 4],
            [5, 7, 1],
            [3, 7, 2],
            [6, 4, 2],
            [2, 7, 6],
            [6, 5, 4],
            [7, 5, 6],
        ],
        np.int64,
    )
    cover(make_geometry(V, F), np.ones(3), 0.5, True)
