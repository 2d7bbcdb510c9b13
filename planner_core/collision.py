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
- **GJK**: a compiled separating-axis test over all pairs (``collision_kernel``): bounding boxes,
  then the full set of axes. A pair whose projections on some axis are apart by more than
  ``SEPARATION_EPS`` cannot meet; one whose projections overlap by more than it on every axis
  meets. Only the pairs in between (touching within the tolerance, rare) go to python-fcl's
  (libccd) GJK ``collide``; the hit table is the one GJK gives on every pair (property tests).
- **Pinhole mapping**: for each obstacle ``i`` the colliding samples form an interval with end
  points ``T_L``, ``T_R`` (EE positions); pinhole ``p_P = (T_L + T_R) / 2``; mirror
  ``p_M = 2 p_P - O_i``; weight ``lambda_i += alpha ||T_L - T_R||``. A one-sample interval has
  ``T_L = T_R``; its step is floored at the distance between samples so that the loop always
  makes progress.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING, Any

import fcl
import numpy as np
from numpy.typing import NDArray

from . import bezier
from .collision_kernel import OVERLAP, TOUCH, classify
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
    """Vertices (m, 6, 3) [m] of the shape polyhedron for bases ``p_B`` and EEs ``p_E`` (m, 3).
    One ``yaw`` [rad] for all (a float) turns the triangles once, not once per sample."""
    p_B, p_E = np.atleast_2d(p_B), np.atleast_2d(p_E)
    yaw = np.asarray(yaw, float)
    yaw = yaw.reshape(1) if yaw.ndim == 0 else np.broadcast_to(yaw, (p_B.shape[0],))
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
    """A subset of the scene's obstacles as the collision check reads them: bounding boxes, axes
    and corners for the compiled test, fcl boxes (built on first use: only pairs that touch within
    ``SEPARATION_EPS`` need them)."""

    def __init__(self, obstacles: Sequence[Obstacle], indices: list[int]) -> None:
        self.obstacles = [obstacles[i] for i in indices]
        self.names = [ob.name for ob in self.obstacles]
        self.centers = np.array([ob.center for ob in self.obstacles], float).reshape(-1, 3)
        boxes = box_arrays(tuple(self.obstacles))
        self.aabb_lo, self.aabb_hi = boxes.lo, boxes.hi
        # Per box: its axes (rows, world frame) and corners (8, 3), for the separating-axis cull.
        self.axes = np.zeros((len(self.obstacles), 3, 3))
        self.corners = np.zeros((len(self.obstacles), 8, 3))
        for k, ob in enumerate(self.obstacles):
            R = yaw_matrix(ob.yaw)
            self.axes[k] = R.T
            self.corners[k] = (
                np.asarray(ob.center, float)
                + (_CORNER_SIGNS * (0.5 * np.asarray(ob.size, float))) @ R.T
            )

    @cached_property
    def objects(self) -> list[fcl.CollisionObject]:
        """The boxes as fcl objects (GJK's)."""
        return [
            fcl.CollisionObject(
                fcl.Box(*map(float, ob.size)),
                fcl.Transform(yaw_matrix(ob.yaw), np.asarray(ob.center, float)),
            )
            for ob in self.obstacles
        ]

    def __len__(self) -> int:
        return len(self.obstacles)


def colliding(verts: np.ndarray, obs: ObstacleSet) -> np.ndarray:
    """(m, k) bool: sample ``j``'s shape polyhedron (vertices ``verts[j]``) meets obstacle ``i``.
    The compiled separating-axis test decides the pairs that are apart or overlap by more than
    ``SEPARATION_EPS`` on every axis; GJK (fcl) the pairs that touch within it."""
    m = verts.shape[0]
    if m == 0 or len(obs) == 0:
        return np.zeros((m, len(obs)), bool)
    cls = classify(
        np.ascontiguousarray(verts, float),
        obs.aabb_lo,
        obs.aabb_hi,
        obs.corners,
        obs.axes,
        SEPARATION_EPS,
    )
    hit: NDArray[np.bool_] = cls == OVERLAP
    for j, i in zip(*np.nonzero(cls == TOUCH)):
        hit[j, i] = _gjk(verts[j], obs.objects[i])
    return hit


def _gjk(verts: NDArray[np.float64], box: fcl.CollisionObject) -> bool:
    """Whether the shape polyhedron of vertices ``verts`` (6, 3) meets ``box`` (fcl's GJK)."""
    shape = fcl.CollisionObject(fcl.Convex(verts, len(_FACES), _FACES_FLAT))
    return bool(fcl.collide(shape, box, fcl.CollisionRequest(), fcl.CollisionResult()))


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


@dataclass(frozen=True)
class _Window:
    """The samples the loop checks over the reach or retract window: times ``ts`` [s] at most
    ``collision_sample_dt`` apart, the base there ``p_B`` (m, 3) [m], the Bernstein matrix ``B``
    that maps EE control points to the EE there, and ``step`` [m], the longest base move between
    samples (the floor of a weight step)."""

    ts: NDArray[np.float64]
    p_B: NDArray[np.float64]
    B: NDArray[np.float64]
    step: float

    @classmethod
    def of(cls, qp: EEQP, base: PiecewiseBezier, params: Params) -> _Window:
        prob = qp.prob
        n_s = max(2, int(math.ceil(prob.duration / params.collision_sample_dt)) + 1)
        ts = np.linspace(prob.t0, prob.t1, n_s)
        tau = (ts - prob.t0) / prob.duration
        p_B = base.evaluate(ts)
        step = float(np.max(np.linalg.norm(np.diff(p_B, axis=0), axis=1), initial=0.0))
        return cls(ts, p_B, bezier.bernstein(qp.n, tau), step)


@dataclass(frozen=True)
class _Best:
    """The best trajectory so far: control points, collision length [m], colliding obstacles,
    score (colliding samples, then length: a lone sample has length 0) and its stretches."""

    ctrl: NDArray[np.float64]
    length: float
    names: tuple[str, ...]
    score: tuple[int, float]
    stretches: tuple[dict[str, Any], ...]


@dataclass
class _LoopState:
    """What the loop accumulates: the collision term per obstacle (weight ``lambda_i`` and mirror
    point ``p_M,i``), the best trajectory, the time spent [ms] and the length per iteration."""

    weights: dict[str, float] = field(default_factory=dict)
    mirrors: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    best: _Best | None = None
    qp_ms: float = 0.0
    check_ms: float = 0.0
    history: list[float] = field(default_factory=list)

    def check(
        self, window: _Window, ctrl: NDArray[np.float64], qp: EEQP, obs: ObstacleSet, params: Params
    ) -> list[CollisionInterval]:
        """GJK of the shape polyhedron at every sample of the EE curve ``ctrl``; keep it when it
        beats the best; its collision intervals."""
        t0 = time.perf_counter()
        p_E = window.B @ ctrl
        verts = shape_vertices(window.p_B, p_E, qp.prob.yaw, params.r_S, params.l_C)
        hit = colliding(verts, obs)
        ivs = intervals(hit, p_E, obs)
        self.check_ms += (time.perf_counter() - t0) * 1e3
        length = float(sum(iv.length for iv in ivs))
        self.history.append(length)
        names = tuple(sorted({iv.obstacle for iv in ivs}))
        score = (int(hit.any(axis=1).sum()), length)
        if self.best is None or score < self.best.score:
            self.best = _Best(ctrl, length, names, score, _stretches(ivs, window.ts))
        return ivs

    def update(
        self, ivs: list[CollisionInterval], obs: ObstacleSet, step: float, params: Params
    ) -> None:
        """Pinhole mapping, one update per obstacle from its longest interval this iteration:
        ``p_M = 2 p_P - O_i``, ``lambda_i += alpha max(||T_L - T_R||, step, 1 mm)``."""
        longest: dict[str, CollisionInterval] = {}
        for iv in ivs:
            if iv.obstacle not in longest or iv.length > longest[iv.obstacle].length:
                longest[iv.obstacle] = iv
        for name, iv in longest.items():
            self.mirrors[name] = mirror_point(iv, obs)
            d = max(float(np.linalg.norm(iv.T_L - iv.T_R)), step, 1e-3)
            self.weights[name] = self.weights.get(name, 0.0) + params.alpha * d

    def terms(self) -> tuple[list[float], list[NDArray[np.float64]]]:
        """Weights and mirror points in the order of the obstacles' names."""
        order = sorted(self.weights)
        return [self.weights[k] for k in order], [self.mirrors[k] for k in order]


def _stretches(ivs: list[CollisionInterval], ts: NDArray[np.float64]) -> tuple[dict[str, Any], ...]:
    """The intervals as records: obstacle, t_start, t_end [s], length [m], T_L, T_R."""
    return tuple(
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


def collision_loop(
    qp: EEQP,
    base: PiecewiseBezier,
    obs: ObstacleSet,
    params: Params,
    avoidance: bool = True,
    give_up: bool = False,
) -> LoopResult:
    """Iterate QP and collision check (Sec. V-C) until the arm is collision-free or the cap.

    ``qp`` is an ``ee_trajectory.EEQP``; ``base`` the base trajectory (the real one, not the fit).
    With ``avoidance=False`` the QP runs once and the collisions it leaves are reported. Each
    iteration: solve; GJK at every sample; stop when clear; else move each colliding obstacle's
    mirror point and raise its weight (``_LoopState.update``). The best iterate is returned. With
    ``give_up`` (a window the caller may replace by a longer one) the loop also stops when an
    iteration collides over the same samples as the one before without beating the best: raising
    the weights moved nothing that matters (``_stuck``).
    """
    window = _Window.of(qp, base, params)
    state = _LoopState()
    cap = params.collision_max_iterations if avoidance else 1
    it = 0
    before: list[CollisionInterval] = []
    for it in range(1, cap + 1):
        res, ctrl = qp.solve()
        state.qp_ms += res.solve_ms
        if ctrl is None:
            fam = qp.diagnose()
            if state.best is not None:
                break
            return _no_solution(state, it, fam or "combined")
        best = state.best
        ivs = state.check(window, ctrl, qp, obs, params)
        if not ivs or not avoidance or (give_up and _stuck(ivs, before, best is state.best)):
            break
        before = ivs
        state.update(ivs, obs, window.step, params)
        qp.set_collision_terms(*state.terms())
    return _result(state, it)


def _stuck(ivs: list[CollisionInterval], before: list[CollisionInterval], kept: bool) -> bool:
    """Whether the loop makes no progress: this iteration's intervals ``ivs`` are the previous
    iteration's ``before`` (obstacle and samples) and the best iterate was ``kept``."""
    runs = [(iv.obstacle, iv.i0, iv.i1) for iv in ivs]
    return kept and runs == [(iv.obstacle, iv.i0, iv.i1) for iv in before]


def _no_solution(state: _LoopState, iterations: int, family: str) -> LoopResult:
    """The outcome when the first QP of the loop is infeasible: ``family`` is to blame
    (``EEQP.diagnose``; "combined" when no single family is)."""
    return LoopResult(
        None,
        iterations,
        False,
        math.inf,
        (),
        (),
        (),
        state.qp_ms,
        state.check_ms,
        infeasible_family=family,
    )


def _result(state: _LoopState, iterations: int) -> LoopResult:
    """The loop's outcome: its best iterate and the collision terms it ended with."""
    best = state.best
    assert best is not None  # the first iteration returns or sets it (cap >= 1)
    weights, mirrors = state.terms()
    return LoopResult(
        best.ctrl,
        iterations,
        best.score[0] == 0,
        best.length,
        best.names,
        tuple((float(m[0]), float(m[1]), float(m[2])) for m in mirrors),
        tuple(weights),
        state.qp_ms,
        state.check_ms,
        history=tuple(state.history),
        stretches=best.stretches,
    )
