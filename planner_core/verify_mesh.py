"""The verifier's distances to mesh obstacles: to the mesh itself, never to the planner's cover.

Part of the independent verifier (``verify.py``), and like it sharing no code with the planner's
stages: the mesh is placed in the world here again (``p = position + R_z(yaw) (s * v)``, docs/
scene-format.md) from the geometry the scene read, and measured with python-fcl's ``BVHModel``
(a bounding-volume tree of its triangles) against the robot's models of ``verify.py``: the
flying sphere, the rotor disk (``fcl.Cylinder``) and the shape polyhedron (``fcl.Convex``).

Signed distance of a model to a mesh obstacle [m], negative when they overlap:

- fcl's ``collide`` finds a contact with a triangle: minus the deepest penetration fcl reports
  for a triangle (the translation that frees the model from that triangle: at most the depth into
  the whole mesh, so "at least this deep");
- no contact, and for a solid (watertight) mesh the base inside it (the base is a point of every
  model, which then lies wholly inside): minus the distance to the surface (at least the depth);
- otherwise the distance to the surface, fcl's GJK on the triangles near it: exact for the point
  (the sphere's centre; the sphere's distance is that minus ``r_S``) and the polyhedron (to 1e-15
  m in trials), within about 2e-5 m for the cylinder (fcl's GJK on a curved shape).

Inside a solid mesh: the winding number of the point, the signed crossings of the upward ray
from it with the triangles (+1 where the face's normal points up), is not zero (the non-zero
rule: a union of closed parts is inside wherever one part is). The ray is moved by ``RAY_OFFSET``
[m] in x and y off any edge it would graze; a point that near the surface is in contact anyway.

Every pair whose bounding boxes are apart by more than the smallest distance found so far (and
more than 0) is left out: the gap is at most the distance, so the minimum and every contact are
the same as over every pair (branch and bound, in increasing gap).
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import fcl
import numpy as np

RAY_OFFSET = (1.3e-9, 2.9e-9)
"""Offset [m] of the inside test's vertical ray from the point, off any grid-aligned edge."""
MAX_CONTACTS = 64
"""Contacts fcl reports per collide query, of which the deepest is the pair's depth."""
INSIDE_CHUNK = 2_000_000
"""Most (point, triangle) pairs the inside test holds at once."""


class MeshSet:
    """Mesh obstacles in the world: per obstacle its name, world vertices ``W`` (n, 3) [m],
    faces ``F`` (m, 3), world bounding box ``lo``, ``hi`` (3,), whether it is ``solid``, and its
    fcl tree (built when first needed)."""

    def __init__(self, obstacles: Sequence[Any]):
        self.names = [o.name for o in obstacles]
        self.W, self.F, self.solid = [], [], []
        for o in obstacles:
            V = np.asarray(o.geometry.vertices, float) * np.broadcast_to(
                np.asarray(o.scale, float), (3,)
            )
            c, s = math.cos(math.radians(o.yaw_deg)), math.sin(math.radians(o.yaw_deg))
            W = np.stack(
                [c * V[:, 0] - s * V[:, 1], s * V[:, 0] + c * V[:, 1], V[:, 2]], axis=1
            ) + np.asarray(o.position, float)
            self.W.append(W)
            self.F.append(np.asarray(o.geometry.faces, np.int64))
            self.solid.append(bool(o.solid))
        self.lo = np.array([W.min(axis=0) for W in self.W]).reshape(-1, 3)
        self.hi = np.array([W.max(axis=0) for W in self.W]).reshape(-1, 3)
        self._fcl: dict[int, fcl.CollisionObject] = {}
        self._rays: dict[int, tuple[np.ndarray, ...]] = {}

    def __len__(self) -> int:
        return len(self.names)

    def fcl(self, j: int) -> fcl.CollisionObject:
        obj = self._fcl.get(j)
        if obj is None:
            bvh = fcl.BVHModel()
            bvh.beginModel(len(self.W[j]), len(self.F[j]))
            bvh.addSubModel(self.W[j], self.F[j])
            bvh.endModel()
            obj = fcl.CollisionObject(bvh, fcl.Transform())
            self._fcl[j] = obj
        return obj

    def contains(self, j: int, point: np.ndarray) -> bool:
        """Whether the point (3,) [m] lies inside solid mesh ``j`` (within its bounding box first,
        then by ``inside``)."""
        return bool(
            self.solid[j]
            and np.all(point >= self.lo[j])
            and np.all(point <= self.hi[j])
            and self.inside(j, point[None])[0]
        )

    def inside(self, j: int, points: np.ndarray) -> np.ndarray:
        """(k,) bool: the points (k, 3) [m] inside solid mesh ``j`` (non-zero winding number)."""
        pts = np.atleast_2d(np.asarray(points, float))
        if not self.solid[j] or not len(pts):
            return np.zeros(len(pts), dtype=bool)
        rays = self._rays.get(j)
        if rays is None:
            T = self.W[j][self.F[j]]  # (m, 3, 3)
            area = (T[:, 1, 0] - T[:, 0, 0]) * (T[:, 2, 1] - T[:, 0, 1]) - (
                T[:, 1, 1] - T[:, 0, 1]
            ) * (T[:, 2, 0] - T[:, 0, 0])
            keep = area != 0.0  # vertical faces: the ray runs along them
            T, area = T[keep], area[keep]
            rays = (
                T,
                np.sign(area),
                T[:, :, 0].min(1),
                T[:, :, 0].max(1),
                T[:, :, 1].min(1),
                T[:, :, 1].max(1),
                T[:, :, 2].max(1),
            )
            self._rays[j] = rays
        T, sgn, x0, x1, y0, y1, z1 = rays
        out = np.zeros(len(pts), dtype=bool)
        if not len(T):
            return out
        step = max(1, INSIDE_CHUNK // len(T))
        for a in range(0, len(pts), step):
            P = pts[a : a + step]
            px, py, pz = P[:, 0:1] + RAY_OFFSET[0], P[:, 1:2] + RAY_OFFSET[1], P[:, 2:3]
            k, t = np.nonzero((x0 <= px) & (px <= x1) & (y0 <= py) & (py <= y1) & (z1 > pz))
            if not len(k):
                continue
            X, Y = px[k, 0], py[k, 0]
            A, B, C = T[t, 0], T[t, 1], T[t, 2]
            s = sgn[t]
            w0 = ((B[:, 0] - X) * (C[:, 1] - Y) - (B[:, 1] - Y) * (C[:, 0] - X)) * s
            w1 = ((C[:, 0] - X) * (A[:, 1] - Y) - (C[:, 1] - Y) * (A[:, 0] - X)) * s
            w2 = ((A[:, 0] - X) * (B[:, 1] - Y) - (A[:, 1] - Y) * (B[:, 0] - X)) * s
            hit = (w0 >= 0.0) & (w1 >= 0.0) & (w2 >= 0.0)
            z = (w0 * A[:, 2] + w1 * B[:, 2] + w2 * C[:, 2]) / np.where(hit, w0 + w1 + w2, 1.0)
            up = hit & (z > P[k, 2])
            winding = np.zeros(len(P), np.int64)
            np.add.at(winding, k[up], s[up].astype(np.int64))
            out[a : a + step] = winding != 0
        return out


def _depth(a: fcl.CollisionObject, b: fcl.CollisionObject) -> float | None:
    """The deepest penetration [m] fcl reports between ``a`` and ``b``, ``None`` without contact."""
    result = fcl.CollisionResult()
    if not fcl.collide(
        a, b, fcl.CollisionRequest(num_max_contacts=MAX_CONTACTS, enable_contact=True), result
    ):
        return None
    return max((abs(float(c.penetration_depth)) for c in result.contacts), default=0.0)


def _gaps(lo: np.ndarray, hi: np.ndarray, mlo: np.ndarray, mhi: np.ndarray) -> np.ndarray:
    """Euclidean gaps [m] between the boxes ``lo``, ``hi`` (k, 3) and one box ``mlo``, ``mhi``
    (3,)."""
    g = np.maximum(np.maximum(mlo - hi, lo - mhi), 0.0)
    gaps: np.ndarray = np.sqrt((g * g).sum(axis=1))
    return gaps


def sphere_distances(
    meshes: MeshSet, j: int, P: np.ndarray, r: float, best: float, tol: float, stats: dict[str, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Signed distances [m] of spheres (centres ``P`` (k, 3), radius ``r``) to mesh ``j`` for the
    samples that may matter (below ``best`` or in contact): ``(indices into P, distances)``."""
    lower = _gaps(P, P, meshes.lo[j], meshes.hi[j]) - r
    point = fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform())
    ks, ds = [], []
    for k in np.argsort(lower, kind="stable"):
        if (
            lower[k] >= max(best, -tol) and lower[k] > -r
        ):  # beyond the minimum, and the sphere's box clear
            break
        point.setTranslation(P[k].astype(float))
        d = float(fcl.distance(meshes.fcl(j), point, fcl.DistanceRequest(), fcl.DistanceResult()))
        stats["fcl_queries"] += 1
        if meshes.contains(j, P[k]):
            d = -d
        ks.append(int(k))
        ds.append(d - r)
        best = min(best, d - r)
    stats["mesh_pairs"] += len(ks)
    return np.array(ks, np.int64), np.array(ds, float)


def shape_distances(
    meshes: MeshSet,
    j: int,
    P: np.ndarray,
    N: np.ndarray,
    V: np.ndarray,
    rotations: np.ndarray,
    lo: np.ndarray,
    hi: np.ndarray,
    r: float,
    ht: float,
    faces: list[int],
    best: float,
    tol: float,
    stats: dict[str, int],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distances [m] of the near-task robot (rotor disks about ``P`` (k, 3) normal to ``N``,
    posed by ``rotations`` (k, 3, 3); shape polyhedra ``V`` (k, 6, 3) with fcl face list ``faces``;
    the models' bounding boxes ``lo``, ``hi``) to mesh ``j``, for the samples that may matter:
    ``(indices, rotor disk distances, polyhedron distances)``."""
    lower = _gaps(lo, hi, meshes.lo[j], meshes.hi[j])
    ks, dd, dp = [], [], []
    request = fcl.DistanceRequest()
    for k in np.argsort(lower, kind="stable"):
        if lower[k] >= best and lower[k] > 0.0:  # beyond the minimum, and no contact possible
            break
        mesh = meshes.fcl(j)  # (built at the first pair that needs it)
        disk = fcl.CollisionObject(fcl.Cylinder(r, 2.0 * ht), fcl.Transform(rotations[k], P[k]))
        poly = fcl.CollisionObject(fcl.Convex(V[k], len(faces) // 4, faces), fcl.Transform())
        out = []
        inside = None
        for obj in (disk, poly):
            depth = _depth(mesh, obj)
            stats["fcl_collide"] += 1
            if depth is not None:
                out.append(-depth)
                continue
            d = float(fcl.distance(mesh, obj, request, fcl.DistanceResult()))
            stats["fcl_queries"] += 1
            if inside is None:
                inside = meshes.contains(j, P[k])
            out.append(-d if inside else d)
        ks.append(int(k))
        dd.append(out[0])
        dp.append(out[1])
        best = min(best, out[0], out[1])
    stats["mesh_pairs"] += len(ks)
    return np.array(ks, np.int64), np.array(dd, float), np.array(dp, float)
