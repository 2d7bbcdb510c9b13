"""Collision avoidance for the arm (paper Sec. V-C): shape polyhedron, local map, GJK, pinhole
mirrors.

- **Shape polyhedron** (z-up, READING-NOTES 6): upper vertices on the rotor disk,
  ``p_U,i = p_B + R_psi [r_S cos phi_i, r_S sin phi_i, 0]``; lower vertices around the open
  gripper, ``p_L,i = p_E + R_psi [l_C cos phi_i, l_C sin phi_i, -l_C]``; ``phi_i = 2 (i-1) pi / 3``.
  Both triangles are horizontal and turned alike, so the hull is a triangular frustum with a fixed
  face list (8 triangles) and no hull computation per sample.
- **Local map** (eq. box, grown): only obstacles meeting the bounding box of the base over the
  reach (or retract) and the object, grown by ``l_S + r_S`` (the paper's ``l_S`` alone left out
  obstacles the rotor triangle, ``r_S`` from the base, can touch).
- **GJK**: python-fcl (libccd) ``collide`` of the frustum against each local box. Before it, a
  compiled cull over all pairs (``collision_kernel``): bounding boxes, then separating axes. A pair
  whose projections on some axis are apart by more than ``SEPARATION_EPS`` cannot meet, so GJK only
  sees the pairs that may (on example 1, about 450 of 5,300 bounding-box candidates per plan).
- **Pinhole mapping**: for each obstacle ``i`` the colliding samples form an interval with end
  points ``T_L``, ``T_R`` (EE positions); pinhole ``p_P = (T_L + T_R) / 2``; mirror
  ``p_M = 2 p_P - O_i``; weight ``lambda_i += alpha ||T_L - T_R||``. A one-sample interval has
  ``T_L = T_R``; its step is floored at the distance between samples so that the loop always
  makes progress.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import fcl
import numpy as np
from numpy.typing import NDArray

from .collision_kernel import may_meet
from .frames import yaw_matrix
from .grid import box_arrays

if TYPE_CHECKING:
    from .ee_trajectory import EEQP
    from .params import Params
    from .scene import Obstacle
    from .trajectory import PiecewiseBezier

_PHI = np.array([2.0 * i * math.pi / 3.0 for i in range(3)])
# Frustum faces over vertices 0-2 (upper) and 3-5 (lower), outward for a lower triangle below.
_FACES = np.array(
    [[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]]
)
_FACES_FLAT = np.hstack([np.full((len(_FACES), 1), 3), _FACES]).ravel().tolist()
_CORNER_SIGNS = np.array(
    [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float
)

SEPARATION_EPS = 1e-6
"""Gap [m] beyond which a separating axis decides "apart" without GJK: well above libccd's own
tolerance, so a pair the cull drops is one fcl would also call apart."""


def shape_vertices(
    p_B: np.ndarray, p_E: np.ndarray, yaw: np.ndarray | float, r_S: float, l_C: float
) -> np.ndarray:
    """Vertices (m, 6, 3) [m] of the shape polyhedron for bases ``p_B`` and EEs ``p_E`` (m, 3)."""
    p_B, p_E = np.atleast_2d(p_B), np.atleast_2d(p_E)
    yaw = np.broadcast_to(np.asarray(yaw, float), (p_B.shape[0],))
    ang = yaw[:, None] + _PHI[None, :]
    up = np.stack([r_S * np.cos(ang), r_S * np.sin(ang), np.zeros_like(ang)], axis=2)
    low = np.stack([l_C * np.cos(ang), l_C * np.sin(ang), np.full_like(ang, -l_C)], axis=2)
    verts: NDArray[np.float64] = np.concatenate(
        [p_B[:, None, :] + up, p_E[:, None, :] + low], axis=1
    )
    return verts


def local_obstacles(obstacles: Sequence[Obstacle], points: np.ndarray, margin: float) -> list[int]:
    """Indices of the obstacles that meet the local map box: the bounding box of ``points`` (m, 3)
    [m] grown by ``margin`` [m]. The paper's box (eq. box) spans the base at ``t_B`` and the object
    grown by ``l_S``; the shape polyhedron reaches ``r_S`` beyond the base, so the pipeline passes
    the base over the whole window and the object, grown by ``l_S + r_S``: every obstacle the shape
    can touch is in the map."""
    pts = np.atleast_2d(np.asarray(points, float))
    lo = pts.min(axis=0) - margin
    hi = pts.max(axis=0) + margin
    boxes = box_arrays(obstacles)  # one test over all boxes: 10,000 of them cost no Python loop
    return np.flatnonzero(np.all(boxes.lo <= hi, axis=1) & np.all(boxes.hi >= lo, axis=1)).tolist()


class ObstacleSet:
    """fcl boxes for a subset of the scene's obstacles, built once per plan."""

    def __init__(self, obstacles: Sequence[Obstacle], indices: list[int]) -> None:
        self.obstacles = [obstacles[i] for i in indices]
        self.names = [ob.name for ob in self.obstacles]
        self.centers = np.array([ob.center for ob in self.obstacles], float).reshape(-1, 3)
        boxes = box_arrays(tuple(self.obstacles))
        self.aabb_lo, self.aabb_hi = boxes.lo, boxes.hi
        # Per box: its axes (rows, world frame) and corners (8, 3), for the separating-axis cull.
        self.axes = np.zeros((len(self.obstacles), 3, 3))
        self.corners = np.zeros((len(self.obstacles), 8, 3))
        self.objects: list[fcl.CollisionObject] = []
        for k, ob in enumerate(self.obstacles):
            R = yaw_matrix(ob.yaw)
            self.axes[k] = R.T
            self.corners[k] = (
                np.asarray(ob.center, float)
                + (_CORNER_SIGNS * (0.5 * np.asarray(ob.size, float))) @ R.T
            )
            tf = fcl.Transform(R, np.asarray(ob.center, float))
            self.objects.append(fcl.CollisionObject(fcl.Box(*map(float, ob.size)), tf))

    def __len__(self) -> int:
        return len(self.obstacles)


def colliding(verts: np.ndarray, obs: ObstacleSet) -> np.ndarray:
    """(m, k) bool: sample ``j``'s shape polyhedron (vertices ``verts[j]``) meets obstacle ``i``
    (GJK)."""
    m = verts.shape[0]
    hit: NDArray[np.bool_] = np.zeros((m, len(obs)), bool)
    if m == 0 or len(obs) == 0:
        return hit
    may = may_meet(
        np.ascontiguousarray(verts, float),
        obs.aabb_lo,
        obs.aabb_hi,
        obs.corners,
        obs.axes,
        SEPARATION_EPS,
    )
    for j, i in zip(*np.nonzero(may)):
        shape = fcl.Convex(verts[j], len(_FACES), _FACES_FLAT)
        res = fcl.CollisionResult()
        if fcl.collide(fcl.CollisionObject(shape), obs.objects[i], fcl.CollisionRequest(), res):
            hit[j, i] = True
    return hit


@dataclass(frozen=True)
class CollisionInterval:
    """A run of consecutive colliding samples against one obstacle."""

    obstacle: str
    obstacle_index: int  # index into the ObstacleSet
    i0: int
    i1: int  # inclusive
    T_L: NDArray[np.float64]
    T_R: NDArray[np.float64]
    length: float  # EE arc length over the run [m]

    @property
    def pinhole(self) -> NDArray[np.float64]:
        return 0.5 * (self.T_L + self.T_R)


def intervals(hit: np.ndarray, p_E: np.ndarray, obs: ObstacleSet) -> list[CollisionInterval]:
    """Collision intervals per obstacle from the (m, k) hit table and EE samples (m, 3)."""
    out: list[CollisionInterval] = []
    seg = np.linalg.norm(np.diff(p_E, axis=0), axis=1)
    for i in range(hit.shape[1]):
        h = hit[:, i].astype(np.int8)
        if not h.any():
            continue
        d = np.diff(np.concatenate([[0], h, [0]]))
        starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1
        for a, b in zip(starts, ends):
            out.append(
                CollisionInterval(
                    obs.names[i],
                    i,
                    int(a),
                    int(b),
                    p_E[a].copy(),
                    p_E[b].copy(),
                    float(seg[a:b].sum()),
                )
            )
    return out


def mirror_point(iv: CollisionInterval, obs: ObstacleSet) -> np.ndarray:
    """``p_M = 2 p_P - O_i``: the obstacle centre reflected through the pinhole."""
    p_M: NDArray[np.float64] = 2.0 * iv.pinhole - obs.centers[iv.obstacle_index]
    return p_M


@dataclass(frozen=True)
class LoopResult:
    """Outcome of the collision loop for one reach or retract."""

    ctrl: np.ndarray | None  # best control points (n_E + 1, 3), None when no QP solved
    iterations: int
    collision_free: bool
    collision_length: float  # EE arc length still colliding [m]
    colliding: tuple[str, ...]
    mirrors: tuple[tuple[float, float, float], ...]
    lambdas: tuple[float, ...]
    qp_ms: float
    check_ms: float
    infeasible_family: str | None = None
    history: tuple[float, ...] = ()  # collision length per iteration [m]
    stretches: tuple[dict[str, Any], ...] = ()
    """The best trajectory's collision intervals: obstacle, t_start, t_end [s], length [m], T_L,
    T_R."""


def collision_loop(
    qp: EEQP, base: PiecewiseBezier, obs: ObstacleSet, params: Params, avoidance: bool = True
) -> LoopResult:
    """Iterate QP and collision check (Sec. V-C) until the arm is collision-free or the cap.

    ``qp`` is an ``ee_trajectory.EEQP``; ``base`` the base trajectory (the real one, not the fit).
    With ``avoidance=False`` the QP runs once and the collisions it leaves are reported.
    """
    import time

    prob = qp.prob
    n_s = max(2, int(math.ceil(prob.duration / params.collision_sample_dt)) + 1)
    ts = np.linspace(prob.t0, prob.t1, n_s)
    tau = (ts - prob.t0) / prob.duration
    p_B = base.evaluate(ts)
    from . import bezier

    B = bezier.bernstein(qp.n, tau)
    step = float(np.max(np.linalg.norm(np.diff(p_B, axis=0), axis=1), initial=0.0))
    weights: dict[str, float] = {}
    mirrors: dict[str, np.ndarray] = {}
    # control points, collision length, colliding names, score, stretches
    best: (
        tuple[
            np.ndarray,
            float,
            tuple[str, ...],
            tuple[int, float],
            tuple[dict[str, Any], ...],
        ]
        | None
    ) = None
    qp_ms = check_ms = 0.0
    history: list[float] = []
    cap = params.collision_max_iterations if avoidance else 1
    it = 0
    for it in range(1, cap + 1):
        res, ctrl = qp.solve()
        qp_ms += res.solve_ms
        if ctrl is None:
            fam = qp.diagnose()
            if best is not None:
                break
            return LoopResult(
                None,
                it,
                False,
                math.inf,
                (),
                (),
                (),
                qp_ms,
                check_ms,
                infeasible_family=fam or "combined",
            )
        t0 = time.perf_counter()
        p_E = B @ ctrl
        hit = colliding(shape_vertices(p_B, p_E, prob.yaw, params.r_S, params.l_C), obs)
        ivs = intervals(hit, p_E, obs)
        check_ms += (time.perf_counter() - t0) * 1e3
        length = float(sum(iv.length for iv in ivs))
        history.append(length)
        names = tuple(sorted({iv.obstacle for iv in ivs}))
        score = (
            int(hit.any(axis=1).sum()),
            length,
        )  # colliding samples first: a lone sample has length 0
        if best is None or score < best[3]:
            stretches = tuple(
                {
                    "obstacle": iv.obstacle,
                    "t_start": float(ts[iv.i0]),
                    "t_end": float(ts[iv.i1]),
                    "length_m": iv.length,
                    "T_L": iv.T_L.tolist(),
                    "T_R": iv.T_R.tolist(),
                }
                for iv in ivs
            )
            best = (ctrl, length, names, score, stretches)
        if not ivs or not avoidance:
            break
        # One update per obstacle, from its longest interval this iteration.
        longest: dict[str, CollisionInterval] = {}
        for iv in ivs:
            if iv.obstacle not in longest or iv.length > longest[iv.obstacle].length:
                longest[iv.obstacle] = iv
        for name, iv in longest.items():
            mirrors[name] = mirror_point(iv, obs)
            d = max(float(np.linalg.norm(iv.T_L - iv.T_R)), step, 1e-3)
            weights[name] = weights.get(name, 0.0) + params.alpha * d
        order = sorted(weights)
        qp.set_collision_terms([weights[k] for k in order], [mirrors[k] for k in order])
    assert best is not None  # the first iteration returns or sets it (cap >= 1)
    ctrl, length, names, score, stretches = best
    order = sorted(weights)
    return LoopResult(
        ctrl,
        it,
        score[0] == 0,
        length,
        names,
        tuple((float(mirrors[k][0]), float(mirrors[k][1]), float(mirrors[k][2])) for k in order),
        tuple(weights[k] for k in order),
        qp_ms,
        check_ms,
        history=tuple(history),
        stretches=stretches,
    )
