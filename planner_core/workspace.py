"""Workspace of the Delta arm and the revised workspace W_R (paper Sec. III-B).

Steps, each a function below:

1. ``sample_workspace``: the workspace W in the arm frame D by forward kinematics over a joint
   grid within the limits (points in the working mode only).
2. ``workspace_polyhedron``: W approximated as a convex polyhedron ``A_D p <= b_D`` (eq.
   workspace), from the convex hull of the samples with near-coplanar facets merged.
3. ``tilted_polyhedron`` / ``intersection_polyhedron``: the tilted workspaces ``W_{theta,phi}``
   (eq. W_theta_phi) at ``theta = +/- tilt_max, phi = 0`` and ``theta = 0, phi = +/- tilt_max``,
   expressed in the yaw-aligned body frame (z-up, origin at the CoG), and their intersection
   ``W_I`` (eq. intersection).
4. ``largest_cuboid``: the largest axis-aligned cuboid inscribed in ``W_I`` (maximum volume,
   solved as a small convex programme maximising ``sum log h`` over centre ``c`` and half-widths
   ``h`` subject to ``a . c + |a| . h <= b`` for every row ``a`` of ``W_I``).
5. ``verify_cuboid``: because W is not convex, every point of a lattice of the cuboid is checked
   with the exact inverse kinematics at the level attitude and at each tilt extreme; the cuboid
   is shrunk about its centre until every point passes.

Tilt: ``R_{theta,phi} = R_y(theta) R_x(phi)``, pitch ``theta`` about the body y-axis, roll
``phi`` about the body x-axis. A tip position in the yaw-aligned body frame is
``p = R_{theta,phi} (R_D^B p^D + p_C^B)``, so ``p^D = R_D^B^T (R_{theta,phi}^T p - p_C^B)``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

from planner_core.delta import DEFAULT_ARM, R_D_B, DeltaArm
from planner_core.errors import PlanningError
from planner_core.params import PAPER_W_MAX, PAPER_W_MIN

#: Joint-grid points per joint for sampling W.
GRID_PER_JOINT = 21
#: Facets of the hull whose normals differ by less than this merge into one row [rad].
MERGE_ANGLE = math.radians(6.0)
#: Lattice points per axis for the IK verification of the cuboid (corners included).
LATTICE_PER_AXIS = 7
#: Factor applied to the cuboid's half-widths on every failed verification.
SHRINK_FACTOR = 0.98
#: Cap on shrink iterations.
MAX_SHRINK = 200
#: Slide steps per half-width when a face is cut inwards (``face_cuts``), and cap on cutting rounds.
CUT_STEPS = 25
MAX_CUT_ROUNDS = 12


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
    return rot_y(theta) @ rot_x(phi)


def tilt_extremes(tilt_max: float) -> tuple[tuple[float, float], ...]:
    """The four attitudes ``(theta, phi)`` [rad] of eq. intersection: each bound alone."""
    return ((-tilt_max, 0.0), (tilt_max, 0.0), (0.0, -tilt_max), (0.0, tilt_max))


# ------------------------------------------------------------------ W by sampling
def sample_workspace(arm: DeltaArm, n: int = GRID_PER_JOINT) -> np.ndarray:
    """Tip positions ``p_E^D`` (M, 3) [m] of an ``n^3`` joint grid over ``[q_min, q_max]^3``,
    keeping the configurations in the working mode."""
    g = np.linspace(arm.q_min, arm.q_max, n)
    Q = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    P, ok = arm.fk_many(Q)
    return P[ok]


def merge_facets(equations: np.ndarray, areas: np.ndarray, points: np.ndarray,
                 angle: float = MERGE_ANGLE) -> tuple[np.ndarray, np.ndarray]:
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
    for nrm in normals:
        if k and np.max(kept[:k] @ nrm) >= cos_tol:
            continue
        kept[k] = nrm
        k += 1
    A = kept[:k].copy()
    b = np.max(points @ A.T, axis=0)
    return A, b


def workspace_polyhedron(arm: DeltaArm, n: int = GRID_PER_JOINT, angle: float = MERGE_ANGLE) -> tuple[np.ndarray, np.ndarray]:
    """Convex polyhedron ``A_D p^D <= b_D`` approximating W in the arm frame D [m]."""
    pts = sample_workspace(arm, n)
    if len(pts) < 4:
        raise PlanningError("workspace", f"the arm reaches only {len(pts)} grid configurations; check its geometry")
    try:
        hull = ConvexHull(pts)
    except QhullError as e:
        raise PlanningError("workspace", f"the sampled workspace is degenerate (flat): {str(e).splitlines()[0]}") from None
    tri = hull.points[hull.simplices]  # (F, 3 vertices, 3)
    areas = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    return merge_facets(hull.equations, areas, pts[hull.vertices], angle)


# ------------------------------------------------------------- tilted workspaces
def tilted_polyhedron(A_D: np.ndarray, b_D: np.ndarray, arm: DeltaArm, theta: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """``W_{theta,phi}`` in the yaw-aligned body frame (eq. W_theta_phi):
    ``A_D (R_{theta,phi} R_D^B)^T p <= b_D + A_D R_D^B^T p_C^B``."""
    R = tilt_rotation(theta, phi) @ R_D_B
    return A_D @ R.T, b_D + A_D @ R_D_B.T @ arm.p_C


def intersection_polyhedron(A_D: np.ndarray, b_D: np.ndarray, arm: DeltaArm, tilt_max: float) -> tuple[np.ndarray, np.ndarray]:
    """``W_I``, the intersection of the four tilted workspaces (eq. intersection), rows stacked."""
    parts = [tilted_polyhedron(A_D, b_D, arm, th, ph) for th, ph in tilt_extremes(tilt_max)]
    return np.vstack([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


# ----------------------------------------------------------------------- cuboid
def largest_cuboid(A: np.ndarray, b: np.ndarray, start: tuple[np.ndarray, np.ndarray] | None = None,
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Largest-volume axis-aligned box ``{c - h <= p <= c + h}`` inside ``A p <= b``.

    The box lies inside the half-space ``a . p <= b_k`` iff ``a . c + |a| . h <= b_k``. With
    ``x = [c, h]`` and ``G = [A, |A|]`` the programme is

        maximise  sum_j log h_j   subject to   G x <= b,

    concave with linear rows: solved by a log-barrier Newton method to a log-volume gap of
    ``1e-6``, started strictly inside: from ``start = (c, h)`` when given (a box strictly inside
    the polyhedron), else from half the largest inscribed cube (an LP). Returns ``(c, h)`` [m].
    """
    G = np.hstack([A, np.abs(A)])
    if start is not None and np.all(G @ np.concatenate(start) < b) and np.all(start[1] > 0.0):
        x = np.concatenate(start).astype(float)
    else:
        G_cube = np.hstack([A, np.abs(A).sum(axis=1, keepdims=True)])
        lp = linprog(np.array([0.0, 0.0, 0.0, -1.0]), A_ub=G_cube, b_ub=b,
                     bounds=[(None, None)] * 3 + [(0.0, None)], method="highs")
        if lp.status != 0 or lp.x[3] <= 1e-9:
            raise PlanningError("workspace", "the intersection of the tilted workspaces W_I is empty; reduce tilt_max")
        x = np.concatenate([lp.x[:3], np.full(3, 0.5 * lp.x[3])])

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


def unreachable_points(arm: DeltaArm, points: np.ndarray, tilt_max: float) -> np.ndarray:
    """Mask (M,) of yaw-aligned body-frame points [m] that the arm cannot reach (exact IK, within
    limits) at the level attitude or at any of the four tilt extremes."""
    bad = np.zeros(len(points), dtype=bool)
    for th, ph in ((0.0, 0.0),) + tilt_extremes(tilt_max):
        R = tilt_rotation(th, ph)
        _, ok = arm.ik_body_many(points @ R)  # rows: R^T p, the point in the tilted body frame
        bad |= ~ok
    return bad


def face_cuts(arm: DeltaArm, c: np.ndarray, h: np.ndarray, tilt_max: float,
              n: int = LATTICE_PER_AXIS) -> tuple[np.ndarray, np.ndarray] | None:
    """Axis-aligned cuts that move faces of the box ``c +/- h`` inwards past its unreachable
    lattice points.

    Each failing lattice point ``p`` is slid along each axis ``k`` towards the centre's side
    (direction ``-sigma e_k``, ``sigma = sign(p_k - c_k)``), in steps of ``h_k / CUT_STEPS`` up to
    the opposite face, until it is reachable at every attitude (``unreachable_points``) after a
    slide ``t``. Moving face ``(k, sigma)`` to ``sigma x_k <= sigma p_k - t`` excludes ``p``; the
    point picks the axis that costs the smallest fraction of the box's width. Visiting the points
    from the cheapest, a point not yet excluded by the rows chosen so far tightens its face. Returns ``(A_cut, b_cut)`` (empty when every point passes), or
    ``None`` when some point cannot be fixed that way (unreachable across the whole box).
    """
    pts = lattice(c - h, c + h, n)
    bad = unreachable_points(arm, pts, tilt_max)
    if not bad.any():
        return np.zeros((0, 3)), np.zeros(0)
    P = pts[bad]
    sigma = np.where(P >= c, 1.0, -1.0)
    steps = np.arange(1, 2 * CUT_STEPS + 1) / CUT_STEPS  # slides in units of h_k
    loss = np.full(P.shape, np.inf)  # fraction of the box's width lost on axis k
    bound = np.full(P.shape, np.nan)
    for k in range(3):
        room = (sigma[:, k] * (P[:, k] - c[k]) + h[k]) / h[k]  # distance to the opposite face / h_k
        slid = np.repeat(P[:, None, :], len(steps), axis=1)
        slid[:, :, k] -= sigma[:, k, None] * steps[None, :] * h[k]
        ok = ~unreachable_points(arm, slid.reshape(-1, 3), tilt_max).reshape(len(P), len(steps))
        ok &= steps[None, :] < room[:, None]
        first = np.argmax(ok, axis=1)
        found = ok.any(axis=1)
        t = steps[first] * h[k]
        bound[:, k] = sigma[:, k] * P[:, k] - t
        loss[:, k] = np.where(found, (sigma[:, k] * c[k] + h[k] - bound[:, k]) / (2.0 * h[k]), np.inf)
    axis = np.argmin(loss, axis=1)
    best = loss[np.arange(len(P)), axis]
    if not np.all(np.isfinite(best)):
        return None
    # Cheapest points first; a point already excluded by an earlier cut needs none of its own.
    rows: dict[tuple[int, float], float] = {}
    for i in np.argsort(best, kind="stable"):
        if any(sg * P[i, k] > bd for (k, sg), bd in rows.items()):
            continue
        key = (int(axis[i]), float(sigma[i, axis[i]]))
        rows[key] = min(rows.get(key, math.inf), float(bound[i, axis[i]]))
    A_cut = np.zeros((len(rows), 3))
    b_cut = np.zeros(len(rows))
    for i, ((k, sg), bd) in enumerate(sorted(rows.items())):
        A_cut[i, k] = sg
        b_cut[i] = bd
    return A_cut, b_cut


def refine_cuboid(arm: DeltaArm, A: np.ndarray, b: np.ndarray, tilt_max: float, n: int = LATTICE_PER_AXIS,
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """Largest cuboid in ``A p <= b`` whose lattice passes the exact IK check, by cutting planes.

    Solve ``largest_cuboid``, add the ``face_cuts`` of its failing points to the rows, solve again
    (the centre and the other faces move freely), until a box passes or ``MAX_CUT_ROUNDS`` is
    reached. Returns ``(c, h, A_cut, b_cut, rounds)``; the last box may still fail (then
    ``verify_cuboid`` shrinks it).
    """
    A_cut, b_cut = np.zeros((0, 3)), np.zeros(0)
    c, h = largest_cuboid(A, b)
    for rounds in range(1, MAX_CUT_ROUNDS + 1):
        cuts = face_cuts(arm, c, h, tilt_max, n)
        if cuts is None or len(cuts[1]) == 0:
            return c, h, A_cut, b_cut, rounds - 1
        A_cut, b_cut = np.vstack([A_cut, cuts[0]]), np.concatenate([b_cut, cuts[1]])
        # Warm start: the old box with its cut faces pulled in, shrunk a little (strictly inside).
        lo, hi = c - h, c + h
        for row, bound in zip(cuts[0], cuts[1]):
            k = int(np.flatnonzero(row)[0])
            if row[k] > 0:
                hi[k] = min(hi[k], bound)
            else:
                lo[k] = max(lo[k], -bound)
        start = (0.5 * (lo + hi), 0.49 * (hi - lo)) if np.all(hi > lo) else None
        c, h = largest_cuboid(np.vstack([A, A_cut]), np.concatenate([b, b_cut]), start)
    return c, h, A_cut, b_cut, MAX_CUT_ROUNDS


def verify_cuboid(arm: DeltaArm, c: np.ndarray, h: np.ndarray, tilt_max: float,
                  n: int = LATTICE_PER_AXIS) -> tuple[np.ndarray, int, bool, int]:
    """Shrink the box ``c +/- h`` about its centre ``c`` until every point of its ``n^3`` lattice
    passes ``unreachable_points``.

    Each iteration multiplies by ``SHRINK_FACTOR`` the half-widths of the axes on which the
    failing points lie at the box's surface (for a failing point, the axes of its largest
    normalised coordinate ``|p - c| / h``): a failure on the top face shrinks only the height.
    Returns ``(h, iterations, verified, n_unreachable)`` with ``n_unreachable`` the failures of
    the returned box (0 when verified).
    """
    h = np.array(h, dtype=float)
    for it in range(MAX_SHRINK + 1):
        pts = lattice(c - h, c + h, n)
        bad = unreachable_points(arm, pts, tilt_max)
        if not bad.any():
            return h, it, True, 0
        if it == MAX_SHRINK:
            break
        u = np.abs(pts[bad] - c) / h
        axes = np.any(u >= u.max(axis=1, keepdims=True) - 1e-9, axis=0)
        h[axes] *= SHRINK_FACTOR
    return h, MAX_SHRINK, False, int(bad.sum())


# ------------------------------------------------------------------------ result
@dataclass(frozen=True, eq=False)
class RevisedWorkspace:
    """The revised workspace ``W_R = {p | w_min <= p <= w_max}`` in the yaw-aligned body frame
    (z-up, origin at the CoG) [m], with the intermediates that produced it.

    - ``w_min``, ``w_max`` (3,) [m]; ``volume`` [m^3]
    - ``verified``: every lattice point is reachable (exact IK, within joint limits) at the level
      attitude and at every tilt extreme; ``n_unreachable`` counts the failures otherwise
    - ``A_W``, ``b_W``: the convex approximation of W, ``A_W p^D <= b_W`` in the arm frame D
    - ``A_I``, ``b_I``: ``W_I``, ``A_I p <= b_I`` in the yaw-aligned body frame
    - ``A_cut``, ``b_cut``: the axis-aligned cuts (same frame as ``A_I``) that ``refine_cuboid``
      added in ``cut_rounds`` rounds; the cuboid lies in ``W_I`` and in every cut
    - ``lattice_per_axis``: lattice points per axis of the check (``lattice_per_axis^3`` points)
    - ``shrink_iterations``: shrinks about the centre (``verify_cuboid``) after the cuts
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
    A_cut: np.ndarray
    b_cut: np.ndarray
    cut_rounds: int
    lattice_per_axis: int
    shrink_iterations: int
    tilt_max: float
    source: str
    n_unreachable: int = 0

    @property
    def centre(self) -> np.ndarray:
        """Centre of the cuboid (3,) [m]."""
        return 0.5 * (self.w_min + self.w_max)

    def to_dict(self) -> dict[str, Any]:
        """JSON-friendly: lists of floats, angles also in degrees."""
        return {
            "source": self.source,
            "w_min": self.w_min.tolist(),
            "w_max": self.w_max.tolist(),
            "size": (self.w_max - self.w_min).tolist(),
            "volume": float(self.volume),
            "verified": bool(self.verified),
            "n_unreachable": int(self.n_unreachable),
            "lattice_per_axis": int(self.lattice_per_axis),
            "lattice_points": int(self.lattice_per_axis) ** 3,
            "cut_rounds": int(self.cut_rounds),
            "shrink_iterations": int(self.shrink_iterations),
            "tilt_max": float(self.tilt_max),
            "tilt_max_deg": math.degrees(self.tilt_max),
            "workspace_polyhedron": {"frame": "arm D (z down)", "A": self.A_W.tolist(), "b": self.b_W.tolist()},
            "intersection_polyhedron": {"frame": "yaw-aligned body (z up)", "A": self.A_I.tolist(), "b": self.b_I.tolist()},
            "cuts": {"frame": "yaw-aligned body (z up)", "A": self.A_cut.tolist(), "b": self.b_cut.tolist()},
        }


def _frozen(*arrays: np.ndarray) -> list[np.ndarray]:
    out = []
    for a in arrays:
        a = np.array(a, dtype=float)
        a.setflags(write=False)
        out.append(a)
    return out


def _check_tilt(tilt_max: float) -> float:
    tilt_max = float(tilt_max)
    if not 0.0 <= tilt_max < math.pi / 4:
        raise ValueError(f"tilt_max must lie in [0, pi/4) rad, got {tilt_max}")
    return tilt_max


@functools.lru_cache(maxsize=32)
def compute_revised_workspace(arm: DeltaArm = DEFAULT_ARM, tilt_max: float = math.radians(8.0),
                              lattice_per_axis: int = LATTICE_PER_AXIS) -> RevisedWorkspace:
    """The revised workspace of ``arm`` for roll and pitch within ``+/- tilt_max`` [rad].

    Cached on the arguments (the result's arrays are read-only). Raises
    ``PlanningError(stage="workspace")`` when ``W_I`` is empty or no cuboid verifies.
    """
    tilt_max = _check_tilt(tilt_max)
    A_W, b_W = workspace_polyhedron(arm)
    A_I, b_I = intersection_polyhedron(A_W, b_W, arm, tilt_max)
    c, h, A_cut, b_cut, rounds = refine_cuboid(arm, A_I, b_I, tilt_max, lattice_per_axis)
    h, iterations, verified, n_bad = verify_cuboid(arm, c, h, tilt_max, lattice_per_axis)
    if not verified:
        raise PlanningError(
            "workspace",
            f"no verified revised workspace: {n_bad} lattice points stay unreachable after {iterations} shrinks "
            f"(tilt_max = {math.degrees(tilt_max):.1f} deg)")
    w_min, w_max, A_W, b_W, A_I, b_I, A_cut, b_cut = _frozen(c - h, c + h, A_W, b_W, A_I, b_I, A_cut, b_cut)
    return RevisedWorkspace(w_min=w_min, w_max=w_max, verified=True, volume=float(np.prod(2.0 * h)),
                            A_W=A_W, b_W=b_W, A_I=A_I, b_I=b_I, A_cut=A_cut, b_cut=b_cut, cut_rounds=rounds,
                            lattice_per_axis=lattice_per_axis, shrink_iterations=iterations,
                            tilt_max=tilt_max, source="arm")


@functools.lru_cache(maxsize=8)
def paper_workspace(tilt_max: float = math.radians(8.0), lattice_per_axis: int = LATTICE_PER_AXIS) -> RevisedWorkspace:
    """The preset "paper": the paper's ``w_min``, ``w_max`` (Sec. VI), checked, not shrunk, against
    ``DEFAULT_ARM`` the same way as a computed workspace; ``verified`` says whether it passes."""
    tilt_max = _check_tilt(tilt_max)
    arm = DEFAULT_ARM
    A_W, b_W = workspace_polyhedron(arm)
    A_I, b_I = intersection_polyhedron(A_W, b_W, arm, tilt_max)
    w_min, w_max = np.array(PAPER_W_MIN), np.array(PAPER_W_MAX)
    n_bad = int(unreachable_points(arm, lattice(w_min, w_max, lattice_per_axis), tilt_max).sum())
    w_min, w_max, A_W, b_W, A_I, b_I, A_cut, b_cut = _frozen(w_min, w_max, A_W, b_W, A_I, b_I, np.zeros((0, 3)), np.zeros(0))
    return RevisedWorkspace(w_min=w_min, w_max=w_max, verified=n_bad == 0, volume=float(np.prod(w_max - w_min)),
                            A_W=A_W, b_W=b_W, A_I=A_I, b_I=b_I, A_cut=A_cut, b_cut=b_cut, cut_rounds=0,
                            lattice_per_axis=lattice_per_axis,
                            shrink_iterations=0, tilt_max=tilt_max, source="paper", n_unreachable=n_bad)


def revised_workspace(params: Any) -> RevisedWorkspace:
    """The revised workspace a ``planner_core.params.Params`` asks for: ``params.workspace`` is
    ``"arm"`` (computed from ``DEFAULT_ARM`` at ``params.tilt_max`` [rad]) or ``"paper"``."""
    if params.workspace == "arm":
        return compute_revised_workspace(DEFAULT_ARM, params.tilt_max)
    if params.workspace == "paper":
        return paper_workspace(params.tilt_max)
    raise ValueError(f"unknown workspace {params.workspace!r}; expected 'arm' or 'paper'")
