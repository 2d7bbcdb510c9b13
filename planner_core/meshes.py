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
    from . import mesh_kernel  # numba: only a scene with a mesh obstacle loads it

    mesh_kernel.surface_cells(V, geometry.faces, origin, float(h), half, occ)
    if solid:
        mesh_kernel.fill_inside(V, geometry.faces, origin, float(h), occ)
    boxes, count = mesh_kernel.merge_boxes(occ, int(max_boxes) + 1)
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
