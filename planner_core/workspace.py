"""Workspace of the Delta arm and the revised workspace W_R (paper Sec. III-B).

Steps, each a function below:

1. ``sample_workspace``: the workspace W in the arm frame D by forward kinematics over a joint
   grid within the limits (points in the working mode only).
2. ``workspace_polyhedron``: W approximated as a convex polyhedron ``A_D p <= b_D`` (eq.
   workspace), from the convex hull of the samples with near-coplanar facets merged.
3. ``tilted_polyhedron`` / ``intersection_polyhedron``: the tilted workspaces ``W_{theta,phi}``
   (eq. W_theta_phi) at ``tilt_max`` towards ``TILT_AZIMUTHS`` directions (``tilt_ring``; the
   paper's four, roll and pitch each alone, are among them), expressed in the yaw-aligned body
   frame (z-up, origin at the CoG), and their intersection ``W_I`` (eq. intersection). The
   planner bounds the total tilt in every direction, so every direction counts.
4. ``largest_cuboid``: the largest axis-aligned cuboid inscribed in ``W_I`` (maximum volume,
   solved as a small convex programme maximising ``sum log h`` over centre ``c`` and half-widths
   ``h`` subject to ``a . c + |a| . h <= b`` for every row ``a`` of ``W_I``).
5. ``shrink_cuboid``: because W is not convex (its hull bridges the lobes of a Delta workspace),
   every point of a lattice of the cuboid is checked with the exact inverse kinematics at the
   ``attitudes`` (level, ``TILT_MARGIN`` times the bound towards ``TILT_AZIMUTHS`` directions,
   half the bound towards half as many; ``unreachable_points``); the cuboid is shrunk about
   its centre (one scale for all axes, by bisection) until every point passes.
6. ``grow_cuboid``: the uniform shrink also gives away room on faces that were never the
   problem; each face is then pushed back outwards in small steps for as long as the box stays
   inside ``W_I`` and its lattice still passes (READING-NOTES 10: verify, never trust the
   convex approximation alone).

Disk cache: steps 1-6 take about half a second, so a computed W_R is kept in the user's cache
folder (``userdirs.user_cache_dir``), keyed by the arm, the tilt bound, the lattice and a hash of
the code that computes it. A cached box is never trusted: on load its lattice is checked again at
every attitude (a few ms), and a box that fails, or a file that does not read, is recomputed.

Tilt: an attitude ``R`` tilts the body about a horizontal axis (``axis_tilt``; the paper's
``R_{theta,phi} = R_y(theta) R_x(phi)``, pitch then roll, is ``tilt_rotation``). A tip position in
the yaw-aligned body frame is ``p = R (R_D^B p^D + p_C^B)``, so ``p^D = R_D^B^T (R^T p - p_C^B)``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import math
import os
import tempfile
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from planner_core.delta import DEFAULT_ARM, R_D_B, DeltaArm
from planner_core.errors import PlanningError
from planner_core.params import PAPER_W_MAX, PAPER_W_MIN, Params
from planner_core.userdirs import user_cache_dir

log = logging.getLogger(__name__)

#: Joint-grid points per joint for sampling W.
GRID_PER_JOINT = 21
#: Facets of the hull whose normals differ by less than this merge into one row [rad].
MERGE_ANGLE = math.radians(6.0)
#: Lattice points per axis for the IK verification of the cuboid (corners included).
LATTICE_PER_AXIS = 7
#: Shrinking about the centre: precision of the scale, and the smallest scale tried.
SHRINK_TOL = 1e-3
MIN_SCALE = 1e-3
#: Azimuths of the tilt checked on the bound (every 22.5 deg); half as many at half the bound.
TILT_AZIMUTHS = 16
#: The ring is checked this much beyond the bound: between its azimuths a lattice point can be
#: out of reach at the bound itself (found at 128 azimuths without it).
TILT_MARGIN = 1.05
#: Face moves while re-growing the verified cuboid: first step, smallest step [m].
GROW_STEP = 0.004
GROW_MIN_STEP = 0.001


# --------------------------------------------------------------------- rotations
def rot_x(a: float) -> np.ndarray:
    """Rotation by ``a`` [rad] about x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Rotation by ``a`` [rad] about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def tilt_rotation(theta: float, phi: float) -> np.ndarray:
    """``R_{theta,phi} = R_y(theta) R_x(phi)``: pitch ``theta``, roll ``phi`` [rad]."""
    R: np.ndarray = rot_y(theta) @ rot_x(phi)
    return R


def axis_tilt(tilt: float, azimuth: float) -> np.ndarray:
    """Rotation by ``tilt`` [rad] about the horizontal axis at ``azimuth`` [rad] from x (Rodrigues):
    the body's z axis then leans ``tilt`` away from the vertical. Azimuths 0 and 90 deg are the
    paper's roll and pitch alone."""
    k = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    R: np.ndarray = np.eye(3) + math.sin(tilt) * K + (1.0 - math.cos(tilt)) * (K @ K)
    return R


def tilt_ring(tilt: float, n: int = TILT_AZIMUTHS) -> tuple[np.ndarray, ...]:
    """The attitudes tilted by ``tilt`` [rad] towards ``n`` evenly spaced azimuths."""
    return tuple(axis_tilt(tilt, 2.0 * math.pi * k / n) for k in range(n))


# ------------------------------------------------------------------ W by sampling
def sample_workspace(arm: DeltaArm, n: int = GRID_PER_JOINT) -> np.ndarray:
    """Tip positions ``p_E^D`` (M, 3) [m] of an ``n^3`` joint grid over ``[q_min, q_max]^3``,
    keeping the configurations in the working mode."""
    g = np.linspace(arm.q_min, arm.q_max, n)
    Q = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    P, ok = arm.fk_many(Q)
    return P[ok]


def merge_facets(
    equations: np.ndarray, areas: np.ndarray, points: np.ndarray, angle: float = MERGE_ANGLE
) -> tuple[np.ndarray, np.ndarray]:
    """Merge near-coplanar half-spaces into a modest set of rows ``A p <= b``.

    ``equations`` (F, 4) rows ``[n, d]`` with ``n . p + d <= 0`` (scipy's ``ConvexHull``), unit
    ``n``; ``areas`` (F,) the facet areas. Visiting facets from the largest, a normal is kept
    unless it lies within ``angle`` [rad] of a kept one; a kept normal ``a`` gets
    ``b = max over points of a . p`` (the support function), so the merged polyhedron still
    contains every point and touches the point set on every row.
    """
    normals = equations[np.argsort(-areas, kind="stable"), :3]
    kept = np.empty_like(normals)
    k = 0
    cos_tol = math.cos(angle)
    for start in range(0, len(normals), 256):
        chunk = normals[start : start + 256]
        if k:  # drop, in one product, the facets already represented
            chunk = chunk[(chunk @ kept[:k].T).max(axis=1) < cos_tol]
        for nrm in chunk:
            if k and np.max(kept[:k] @ nrm) >= cos_tol:
                continue
            kept[k] = nrm
            k += 1
    A = kept[:k].copy()
    b = np.max(points @ A.T, axis=0)
    return A, b


def workspace_polyhedron(
    arm: DeltaArm, n: int = GRID_PER_JOINT, angle: float = MERGE_ANGLE
) -> tuple[np.ndarray, np.ndarray]:
    """Convex polyhedron ``A_D p^D <= b_D`` approximating W in the arm frame D [m]."""
    from scipy.spatial import ConvexHull, QhullError  # 0.2 s to import: only when not cached

    pts = sample_workspace(arm, n)
    if len(pts) < 4:
        raise PlanningError(
            "workspace", f"the arm reaches only {len(pts)} grid configurations; check its geometry"
        )
    try:
        hull = ConvexHull(pts)
    except QhullError as e:
        raise PlanningError(
            "workspace", f"the sampled workspace is degenerate (flat): {str(e).splitlines()[0]}"
        ) from None
    tri = hull.points[hull.simplices]  # (F, 3 vertices, 3)
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return merge_facets(hull.equations, areas, pts[hull.vertices], angle)


# ------------------------------------------------------------- tilted workspaces
def tilted_polyhedron(
    A_D: np.ndarray, b_D: np.ndarray, arm: DeltaArm, R_tilt: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The workspace at the attitude ``R_tilt`` in the yaw-aligned body frame (eq. W_theta_phi with
    ``R_{theta,phi}`` any tilt): ``A_D (R_tilt R_D^B)^T p <= b_D + A_D R_D^B^T p_C^B``."""
    R = np.asarray(R_tilt, float) @ R_D_B
    return A_D @ R.T, b_D + A_D @ R_D_B.T @ arm.p_C


def intersection_polyhedron(
    A_D: np.ndarray, b_D: np.ndarray, arm: DeltaArm, tilt_max: float
) -> tuple[np.ndarray, np.ndarray]:
    """``W_I``, the intersection of the tilted workspaces (eq. intersection) at the bound towards
    every azimuth of ``tilt_ring`` (the paper's four, each bound alone, are among them), rows
    stacked."""
    parts = [tilted_polyhedron(A_D, b_D, arm, R) for R in tilt_ring(tilt_max)]
    return np.vstack([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


# ----------------------------------------------------------------------- cuboid
def largest_cuboid(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest-volume axis-aligned box ``{c - h <= p <= c + h}`` inside ``A p <= b``.

    The box lies inside the half-space ``a . p <= b_k`` iff ``a . c + |a| . h <= b_k``. With
    ``x = [c, h]`` and ``G = [A, |A|]`` the programme is

        maximise  sum_j log h_j   subject to   G x <= b,

    concave with linear rows: solved by a log-barrier Newton method to a log-volume gap of
    ``1e-6``, started strictly inside from half the largest inscribed cube (an LP). Returns
    ``(c, h)`` [m]; raises ``PlanningError(stage="workspace")`` when the polyhedron holds no box.
    """
    from scipy.optimize import (
        linprog,
    )  # only when W_R is computed, not when it is read from the cache

    G = np.hstack([A, np.abs(A)])
    G_cube = np.hstack([A, np.abs(A).sum(axis=1, keepdims=True)])
    lp = linprog(
        np.array([0.0, 0.0, 0.0, -1.0]),
        A_ub=G_cube,
        b_ub=b,
        bounds=[(None, None)] * 3 + [(0.0, None)],
        method="highs",
    )
    lp_x = lp.x  # None only when HiGHS fails (status != 0)
    if lp.status != 0 or lp_x is None or lp_x[3] <= 1e-9:
        raise PlanningError(
            "workspace",
            "the intersection of the tilted workspaces W_I holds no box; reduce tilt_max",
        )
    x = np.concatenate([lp_x[:3], np.full(3, 0.5 * lp_x[3])])

    def barrier(x: np.ndarray, t: float) -> float:
        s = b - G @ x
        if s.min() <= 0.0 or x[3:].min() <= 0.0:
            return math.inf
        return -t * float(np.log(x[3:]).sum()) - float(np.log(s).sum())

    m = len(b)
    t = 1.0
    while True:
        for _ in range(100):  # centring: Newton on  -t sum log h - sum log s
            s = b - G @ x
            gs = G / s[:, None]
            grad = gs.sum(axis=0)
            grad[3:] -= t / x[3:]
            H = gs.T @ gs
            H[3:, 3:] += np.diag(t / x[3:] ** 2)
            dx = -np.linalg.solve(H, grad)
            decrement = -float(grad @ dx)
            if decrement < 1e-8 + 1e-13 * t:  # converged to the precision the scale t allows
                break
            # Largest step keeping every slack and half-width positive, then backtracking.
            rate = max(float((G @ dx / s).max()), float((-dx[3:] / x[3:]).max()))
            step = min(1.0, 0.99 / rate) if rate > 0.0 else 1.0
            f0 = barrier(x, t)
            while barrier(x + step * dx, t) > f0 - 0.25 * step * decrement and step > 1e-10:
                step *= 0.5
            if step <= 1e-10:  # no progress left at this precision
                break
            x = x + step * dx
        if m / t < 1e-6:  # m / t bounds the gap in log-volume
            break
        t *= 100.0
    return x[:3].copy(), x[3:].copy()


def lattice(w_min: np.ndarray, w_max: np.ndarray, n: int = LATTICE_PER_AXIS) -> np.ndarray:
    """``n^3`` points (corners included) of the box ``[w_min, w_max]`` [m], shape (n^3, 3)."""
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(w_min, w_max)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def attitudes(tilt_max: float) -> tuple[np.ndarray, ...]:
    """Attitudes (3, 3) of the exact check: level, the bound towards ``TILT_AZIMUTHS`` azimuths
    and half the bound towards half as many. The planner bounds the total tilt (the angle of the
    thrust from the vertical) where the arm works, in any direction, so every direction counts."""
    if tilt_max == 0.0:
        return (np.eye(3),)
    return (
        (np.eye(3),)
        + tilt_ring(TILT_MARGIN * tilt_max)
        + tilt_ring(0.5 * tilt_max, TILT_AZIMUTHS // 2)
    )


def unreachable_points(arm: DeltaArm, points: np.ndarray, tilt_max: float) -> np.ndarray:
    """Mask (M,) of yaw-aligned body-frame points [m] that the arm cannot reach (exact IK, within
    the joint limits, working mode) at any of the ``attitudes``.

    At attitude ``R`` the point is ``R^T p`` in the tilted body frame (row form ``p @ R``)."""
    points = np.asarray(points, dtype=float)
    rotated = np.concatenate([points @ R for R in attitudes(tilt_max)])
    _, ok = arm.ik_body_many(rotated)
    # ``all(axis=0)`` of a 2-D array is an array (the stubs also allow a scalar)
    mask: np.ndarray = ~np.asarray(ok.reshape(-1, len(points)).all(axis=0))
    return mask


def box_passes(
    arm: DeltaArm,
    A: np.ndarray,
    b: np.ndarray,
    w_min: np.ndarray,
    w_max: np.ndarray,
    tilt_max: float,
    n: int = LATTICE_PER_AXIS,
) -> bool:
    """The box ``[w_min, w_max]`` lies in ``A p <= b`` and every point of its lattice is
    reachable."""
    c, h = 0.5 * (w_min + w_max), 0.5 * (w_max - w_min)
    if np.any(A @ c + np.abs(A) @ h > b + 1e-12):
        return False
    return not unreachable_points(arm, lattice(w_min, w_max, n), tilt_max).any()


def shrink_cuboid(
    arm: DeltaArm, c: np.ndarray, h: np.ndarray, tilt_max: float, n: int = LATTICE_PER_AXIS
) -> tuple[float, int, int]:
    """Shrink the box ``c +/- h`` about its centre until its ``n^3`` lattice passes.

    Finds the largest scale ``s`` in ``(0, 1]`` (to ``SHRINK_TOL``) for which the box
    ``c +/- s h`` passes ``unreachable_points``: ``s = 1`` when the box passes as it is, else
    halving until a scale passes, then bisection. Every returned scale was checked; a smaller
    scale need not pass when W has holes, so the bisection only ever keeps checked scales.
    Returns ``(s, checks, n_unreachable)`` with ``s = 0.0`` and the failures of the last box
    tried when nothing down to ``MIN_SCALE`` passes.
    """

    def failures(scale: float) -> int:
        return int(
            unreachable_points(arm, lattice(c - scale * h, c + scale * h, n), tilt_max).sum()
        )

    checks = 1
    if failures(1.0) == 0:
        return 1.0, checks, 0
    lo = 0.5
    while True:
        checks += 1
        n_bad = failures(lo)
        if n_bad == 0:
            break
        if lo < MIN_SCALE:
            return 0.0, checks, n_bad
        lo *= 0.5
    hi = 2.0 * lo
    while hi - lo > SHRINK_TOL:
        mid = 0.5 * (lo + hi)
        checks += 1
        if failures(mid) == 0:
            lo = mid
        else:
            hi = mid
    return lo, checks, 0


def grow_cuboid(
    arm: DeltaArm,
    A: np.ndarray,
    b: np.ndarray,
    w_min: np.ndarray,
    w_max: np.ndarray,
    tilt_max: float,
    n: int = LATTICE_PER_AXIS,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Push the faces of a passing box outwards while ``box_passes`` holds.

    Faces are tried in turn (top, bottom, then x and y, both sides), each moving by ``step``
    when the moved box passes; a face that fails is not tried again at this step. When every
    face is blocked, ``step`` halves, from ``GROW_STEP`` down to ``GROW_MIN_STEP``. Small steps
    taken in turn keep the growth balanced between faces.
    Returns ``(w_min, w_max, moves)``.
    """
    lo, hi = np.array(w_min, dtype=float), np.array(w_max, dtype=float)
    moves = 0
    step = GROW_STEP
    while step >= GROW_MIN_STEP - 1e-15:
        faces = [(2, 1), (2, -1), (0, 1), (0, -1), (1, 1), (1, -1)]
        while faces:  # a face that failed stays blocked at this step: the box only grows
            for face in list(faces):
                k, side = face
                lo2, hi2 = lo.copy(), hi.copy()
                if side > 0:
                    hi2[k] += step
                else:
                    lo2[k] -= step
                if box_passes(arm, A, b, lo2, hi2, tilt_max, n):
                    lo, hi = lo2, hi2
                    moves += 1
                else:
                    faces.remove(face)
        step *= 0.5
    return lo, hi, moves


# ------------------------------------------------------------------------ result
@dataclass(frozen=True, eq=False)
class RevisedWorkspace:
    """The revised workspace ``W_R = {p | w_min <= p <= w_max}`` in the yaw-aligned body frame
    (z-up, origin at the CoG) [m], with the intermediates that produced it.

    - ``w_min``, ``w_max`` (3,) [m]; ``volume`` [m^3]
    - ``verified``: every point of the ``lattice_per_axis^3`` lattice is reachable (exact IK,
      within the joint limits) at every one of the ``attitudes``;
      ``n_unreachable`` counts the failures otherwise
    - ``A_W``, ``b_W``: the convex approximation of W, ``A_W p^D <= b_W`` in the arm frame D
    - ``A_I``, ``b_I``: ``W_I``, ``A_I p <= b_I`` in the yaw-aligned body frame; the cuboid
      lies inside it
    - ``cuboid_min``, ``cuboid_max``: the largest cuboid of ``W_I`` before the exact check [m]
    - ``shrink_scale``: the scale about its centre at which the cuboid of ``W_I`` first passed
      (``shrink_cuboid``), found with ``shrink_checks`` lattice checks; ``grow_moves``: face
      moves of ``grow_cuboid`` afterwards
    - ``tilt_max``: the roll and pitch bound [rad]; ``source``: ``"arm"`` or ``"paper"``
    """

    w_min: np.ndarray
    w_max: np.ndarray
    verified: bool
    volume: float
    A_W: np.ndarray
    b_W: np.ndarray
    A_I: np.ndarray
    b_I: np.ndarray
    cuboid_min: np.ndarray
    cuboid_max: np.ndarray
    lattice_per_axis: int
    shrink_scale: float
    shrink_checks: int
    grow_moves: int
    tilt_max: float
    source: str
    n_unreachable: int = 0

    @property
    def centre(self) -> np.ndarray:
        """Centre of the cuboid (3,) [m]."""
        c: np.ndarray = 0.5 * (self.w_min + self.w_max)
        return c

    @property
    def size(self) -> np.ndarray:
        """Edge lengths of the cuboid (3,) [m]."""
        size: np.ndarray = self.w_max - self.w_min
        return size

    def corners(self) -> np.ndarray:
        """The eight corners (8, 3) [m]."""
        return np.array(
            [[(self.w_min, self.w_max)[(i >> k) & 1][k] for k in range(3)] for i in range(8)]
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: plain lists and numbers; the tilt bound also in degrees."""
        return {
            "source": self.source,
            "w_min": self.w_min.tolist(),
            "w_max": self.w_max.tolist(),
            "size": self.size.tolist(),
            "volume": float(self.volume),
            "verified": bool(self.verified),
            "n_unreachable": int(self.n_unreachable),
            "lattice_per_axis": int(self.lattice_per_axis),
            "lattice_points": int(self.lattice_per_axis) ** 3,
            "attitudes_checked": len(attitudes(self.tilt_max)),
            "shrink_scale": float(self.shrink_scale),
            "shrink_checks": int(self.shrink_checks),
            "grow_moves": int(self.grow_moves),
            "tilt_max": float(self.tilt_max),
            "tilt_max_deg": math.degrees(self.tilt_max),
            "cuboid_of_W_I": {"w_min": self.cuboid_min.tolist(), "w_max": self.cuboid_max.tolist()},
            "workspace_polyhedron": {
                "frame": "arm D (z down)",
                "A": self.A_W.tolist(),
                "b": self.b_W.tolist(),
            },
            "intersection_polyhedron": {
                "frame": "yaw-aligned body (z up)",
                "A": self.A_I.tolist(),
                "b": self.b_I.tolist(),
            },
        }


def _frozen(*arrays: np.ndarray) -> list[np.ndarray]:
    out = []
    for a in arrays:
        a = np.array(a, dtype=float)
        a.setflags(write=False)
        out.append(a)
    return out


def _check_lattice(n: int) -> int:
    if int(n) != n or n < 2:
        raise ValueError(f"lattice_per_axis must be an integer >= 2, got {n}")
    return int(n)


def _check_tilt(tilt_max: float) -> float:
    tilt_max = float(tilt_max)
    if not 0.0 <= tilt_max < math.pi / 4:
        raise ValueError(f"tilt_max must lie in [0, pi/4) rad, got {tilt_max}")
    return tilt_max


def compute_revised_workspace(
    arm: DeltaArm = DEFAULT_ARM,
    tilt_max: float = math.radians(8.0),
    lattice_per_axis: int = LATTICE_PER_AXIS,
) -> RevisedWorkspace:
    """The revised workspace of ``arm`` for roll and pitch within ``+/- tilt_max`` [rad].

    Steps 1-6 of the module docstring, checked on a ``lattice_per_axis^3`` lattice. Cached on
    ``(arm, tilt_max, lattice_per_axis)`` however they are passed (the result's arrays are
    read-only). Raises ``PlanningError(stage="workspace")`` when ``W_I`` is empty or no cuboid
    passes the exact check.
    """
    return _compute_revised_workspace(arm, _check_tilt(tilt_max), _check_lattice(lattice_per_axis))


@functools.lru_cache(maxsize=32)
def _compute_revised_workspace(
    arm: DeltaArm, tilt_max: float, lattice_per_axis: int
) -> RevisedWorkspace:
    key = _cache_key("arm", arm, tilt_max, lattice_per_axis)
    cached = _load_cached(key, arm)
    if cached is not None:
        return cached
    ws = _revised_from_scratch(arm, tilt_max, lattice_per_axis)
    _store_cached(key, ws)
    return ws


def _revised_from_scratch(
    arm: DeltaArm, tilt_max: float, lattice_per_axis: int
) -> RevisedWorkspace:
    A_W, b_W = workspace_polyhedron(arm)
    A_I, b_I = intersection_polyhedron(A_W, b_W, arm, tilt_max)
    c, h0 = largest_cuboid(A_I, b_I)
    scale, checks, n_bad = shrink_cuboid(arm, c, h0, tilt_max, lattice_per_axis)
    if scale == 0.0:
        raise PlanningError(
            "workspace",
            f"no verified revised workspace: even the box shrunk to {MIN_SCALE:g} of the largest "
            f"cuboid of W_I "
            f"has {n_bad} unreachable lattice points (tilt_max = {math.degrees(tilt_max):.1f} deg)",
        )
    h = scale * h0
    w_min, w_max, moves = grow_cuboid(arm, A_I, b_I, c - h, c + h, tilt_max, lattice_per_axis)
    w_min, w_max, A_W, b_W, A_I, b_I, c_min, c_max = _frozen(
        w_min, w_max, A_W, b_W, A_I, b_I, c - h0, c + h0
    )
    return RevisedWorkspace(
        w_min=w_min,
        w_max=w_max,
        verified=True,
        volume=float(np.prod(w_max - w_min)),
        A_W=A_W,
        b_W=b_W,
        A_I=A_I,
        b_I=b_I,
        cuboid_min=c_min,
        cuboid_max=c_max,
        lattice_per_axis=lattice_per_axis,
        shrink_scale=scale,
        shrink_checks=checks,
        grow_moves=moves,
        tilt_max=tilt_max,
        source="arm",
    )


def paper_workspace(
    tilt_max: float = math.radians(8.0), lattice_per_axis: int = LATTICE_PER_AXIS
) -> RevisedWorkspace:
    """The preset "paper": the paper's ``w_min``, ``w_max`` (Sec. VI), checked, never shrunk,
    against ``DEFAULT_ARM`` the same way as a computed workspace; ``verified`` says whether the
    box lies in ``W_I`` and every lattice point is reachable, ``n_unreachable`` how many are not.
    Cached like ``compute_revised_workspace``."""
    return _paper_workspace(_check_tilt(tilt_max), _check_lattice(lattice_per_axis))


@functools.lru_cache(maxsize=8)
def _paper_workspace(tilt_max: float, lattice_per_axis: int) -> RevisedWorkspace:
    arm = DEFAULT_ARM
    A_W, b_W = workspace_polyhedron(arm)
    A_I, b_I = intersection_polyhedron(A_W, b_W, arm, tilt_max)
    c0, h0 = largest_cuboid(A_I, b_I)
    w_min, w_max = np.array(PAPER_W_MIN), np.array(PAPER_W_MAX)
    c, h = 0.5 * (w_min + w_max), 0.5 * (w_max - w_min)
    inside = bool(np.all(A_I @ c + np.abs(A_I) @ h <= b_I + 1e-12))
    n_bad = int(unreachable_points(arm, lattice(w_min, w_max, lattice_per_axis), tilt_max).sum())
    w_min, w_max, A_W, b_W, A_I, b_I, c_min, c_max = _frozen(
        w_min, w_max, A_W, b_W, A_I, b_I, c0 - h0, c0 + h0
    )
    return RevisedWorkspace(
        w_min=w_min,
        w_max=w_max,
        verified=inside and n_bad == 0,
        volume=float(np.prod(w_max - w_min)),
        A_W=A_W,
        b_W=b_W,
        A_I=A_I,
        b_I=b_I,
        cuboid_min=c_min,
        cuboid_max=c_max,
        lattice_per_axis=lattice_per_axis,
        shrink_scale=1.0,
        shrink_checks=0,
        grow_moves=0,
        tilt_max=tilt_max,
        source="paper",
        n_unreachable=n_bad,
    )


# -------------------------------------------------------------------- disk cache
_ARRAYS = ("w_min", "w_max", "A_W", "b_W", "A_I", "b_I", "cuboid_min", "cuboid_max")
_CODE = ("workspace.py", "delta.py")  # the code a cached W_R depends on


@functools.lru_cache(maxsize=1)
def _code_hash() -> str:
    h = hashlib.sha256()
    for name in _CODE:
        h.update((Path(__file__).parent / name).read_bytes())
    return h.hexdigest()[:16]


def _cache_key(source: str, arm: DeltaArm, tilt_max: float, lattice_per_axis: int) -> str:
    text = json.dumps(
        [source, repr(arm), float(tilt_max).hex(), int(lattice_per_axis), _code_hash()]
    )
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def _cache_path(key: str) -> Path | None:
    folder = user_cache_dir()
    return None if folder is None else folder / f"revised-workspace-{key}.npz"


def _load_cached(key: str, arm: DeltaArm) -> RevisedWorkspace | None:
    """The cached W_R for ``key`` after its lattice passed again, else ``None`` (missing,
    unreadable, another key, or a box that no longer passes: then it is recomputed and the file
    replaced)."""
    path = _cache_path(key)
    if path is None or not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as f:
            meta = json.loads(str(f["meta"]))
            arrays = {name: np.array(f[name], dtype=float) for name in _ARRAYS}
        if meta.pop("key") != key:
            raise ValueError("the file holds another key")
        names = {fl.name for fl in fields(RevisedWorkspace)}
        if set(meta) | set(arrays) != names:
            raise ValueError("fields differ from RevisedWorkspace's")
        # the arrays and the JSON fields, splatted into fields of several types
        frozen: dict[str, Any] = dict(zip(_ARRAYS, _frozen(*arrays.values())))
        ws = RevisedWorkspace(**frozen, **meta)
    except (OSError, ValueError, KeyError, TypeError, json.JSONDecodeError) as e:
        log.warning("ignoring the cached revised workspace %s: %s", path, e)
        return None
    n_bad = int(
        unreachable_points(arm, lattice(ws.w_min, ws.w_max, ws.lattice_per_axis), ws.tilt_max).sum()
    )
    if n_bad or not ws.verified:
        log.warning(
            "the cached revised workspace %s fails its lattice check (%d points); recomputing",
            path,
            n_bad,
        )
        return None
    return ws


def _store_cached(key: str, ws: RevisedWorkspace) -> None:
    """Write ``ws`` for ``key`` atomically; a cache that cannot be written is only logged."""
    path = _cache_path(key)
    if path is None:
        return
    meta = {
        fl.name: getattr(ws, fl.name) for fl in fields(RevisedWorkspace) if fl.name not in _ARRAYS
    }
    meta["key"] = key
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".ws-", suffix=".npz", dir=path.parent)
        with os.fdopen(fd, "wb") as f:
            np.savez(
                f, meta=np.array(json.dumps(meta)), **{name: getattr(ws, name) for name in _ARRAYS}
            )
        os.replace(tmp, path)
        tmp = None
    except OSError as e:
        log.debug("the revised workspace is not cached (%s): %s", path, e)
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)


def revised_workspace(params: Params) -> RevisedWorkspace:
    """The revised workspace a ``planner_core.params.Params`` asks for: ``params.workspace`` is
    ``"arm"`` (computed from ``DEFAULT_ARM`` at ``params.tilt_max`` [rad]) or ``"paper"`` (the
    preset, checked at the same tilt)."""
    if params.workspace == "arm":
        return compute_revised_workspace(DEFAULT_ARM, params.tilt_max)
    if params.workspace == "paper":
        return paper_workspace(params.tilt_max)
    raise ValueError(f"unknown workspace {params.workspace!r}; expected 'arm' or 'paper'")
