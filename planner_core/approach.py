"""Near a task: where the robot stops being a sphere (READING-NOTES 12, paper Sec. VI-A).

While flying between tasks the robot is the sphere of radius ``r_S`` about the base and the
corridor keeps it clear. Near a task it is its real shape: the **rotor disk** (a cylinder of radius
``r_S`` and thickness ``rotor_thickness`` about the base, normal to the thrust) plus the paper's
**shape polyhedron** (rotor-plane triangle and gripper triangle about the EE). So obstacles inside
the sphere but clear of that shape (a bin's rim, cups beside the object) are legal near a task,
and the arm must avoid them (Sec. V-C).

Geometry of one task, for a *base choice* (offset ``f``, yaw ``psi``, direction rank):

- base grasp position ``p_G = p_Bf + R_psi (f * h)`` [m], ``h = (w_max - w_min) / 2``: any
  ``|f_k| < 1`` keeps the object inside ``W_R`` (``f = 0``: the paper's ``p_Bf``);
- approach direction ``d`` (unit, pointing from ``p_G`` to where the base comes from) and hover
  point ``p_H = p_G + s d``: the nearest point along ``d`` where the flying sphere is clear again;
- the base flies straight from ``p_H`` to ``p_G`` inside the **tube** ``{p : -e <= u.(p - p_G) <=
  s + e_H, |w_i.(p - p_G)| <= delta}`` (``u = d``, ``w_i`` perpendicular), and out again along the
  departure direction after the retract.

The shape must be clear wherever the base may be in the tube. The robot with the arm retracted is
rigid in the yaw frame; its convex hull ``S`` holds a level cylinder of radius
``r_S + (t/2) sin(theta_max)`` and half thickness ``t/2 + r_S sin(theta_max)`` (every disk tilted by
at most ``theta_max``, the tilt the base's acceleration limits allow, lies in it) and the gripper
triangle at the top point. For a convex set of base positions with vertices ``c_j`` (the tube is a
box) the swept set is ``conv(S + c_j)``. The disk and the polyhedron are swept apart (the robot is
their union, not their hull), so two convex hulls and a GJK distance per obstacle decide a whole
approach, conservatively; the reach itself (the arm moving) is the collision loop's work, and the
verifier checks every sample exactly.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import fcl
import numpy as np
from numpy.typing import NDArray

from .errors import Margin, PlanningError, point_words
from .frames import yaw_matrix
from .grasp import grasp_base_position
from .grid import box_arrays, box_distances

if TYPE_CHECKING:
    from .params import Params
    from .scene import Obstacle, Scene, Task

DISK_SIDES = 16
"""Sides of the polygon circumscribing the rotor disk in the swept-shape check."""
HOVER_STEP = 0.05
"""Step [m] of the search for the hover point along a direction."""
HOVER_MIN = 0.10
"""Shortest approach [m]: even in open space the base comes in along a straight tube this long."""
TUBE_END = 0.05
"""The tube runs on this far [m] past the hover point, so that the last corridor cell and the tube
share more than a point."""
SWEEP_MARGIN = 0.01
"""Clearance [m] the swept rotor disk must keep from every obstacle."""
CLEARANCE_ENOUGH = 0.10
"""Swept clearances are exact below this [m]; above it they are lower bounds (bounding boxes)."""
ARM_DODGE = 0.03
"""How deep [m] the retracted arm swept along a tube may meet an obstacle for the direction still to
be tried: the arm reaches while the base flies the tube and can pass above (``p_top`` lies 3 cm
below the top of ``W_R``) or beside it; the collision loop decides, and the base-helps step tries
the next direction when it cannot."""


@dataclass(frozen=True)
class BaseChoice:
    """Where the base grasps from: offset ``f`` (fractions of the manipulation polyhedron's half
    extents, in the yaw frame), yaw [rad], and how many valid approach directions to pass over
    (0: the first, in the order of ``direction_candidates``)."""

    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw: float | None = None  # None: the task's yaw
    direction_rank: int = 0
    reason: str = "default"

    def describe(self) -> dict[str, Any]:
        return {
            "offset": list(self.offset),
            "yaw_deg": None if self.yaw is None else math.degrees(self.yaw),
            "direction_rank": self.direction_rank,
            "reason": self.reason,
        }


@dataclass(frozen=True)
class Approach:
    """A straight way in or out between the base grasp position and a hover point."""

    p_G: np.ndarray
    p_H: np.ndarray
    direction: np.ndarray  # unit, from p_G towards p_H
    length: float  # s [m]
    A: np.ndarray  # the tube, A p <= b
    b: np.ndarray
    clearance: float  # of the swept rotor disk [m] (>= SWEEP_MARGIN)
    arm_clearance: (
        float  # of the swept retracted arm [m] (>= -ARM_DODGE: the collision loop decides)
    )
    tried: tuple[str, ...] = field(default_factory=tuple)  # why earlier directions were refused


def robot_parts(yaw: float, p_top: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """Two point sets (k, 3) [m], relative to the base, whose convex hulls hold the robot near a
    task with the arm retracted at ``p_top`` (yaw frame): the rotor disk, as a circumscribed polygon
    at the top and bottom of a level cylinder thick enough for every tilt up to
    ``params.tilt_bound``; and the shape polyhedron (rotor triangle at the base, gripper triangle
    ``l_C`` about and below the EE). Their union, not their hull, is the robot."""
    R = yaw_matrix(yaw)
    ang = yaw + 2.0 * math.pi * np.arange(DISK_SIDES) / DISK_SIDES
    # A disk tilted by theta reaches r cos(theta) + (t/2) sin(theta) sideways,
    # r sin(theta) + (t/2) cos(theta) up.
    tilt = params.tilt_bound
    r = (params.r_S + 0.5 * params.rotor_thickness * math.sin(tilt)) / math.cos(
        math.pi / DISK_SIDES
    )
    half = 0.5 * params.rotor_thickness + params.r_S * math.sin(tilt)
    ring = np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros(DISK_SIDES)], axis=1)
    disk = np.vstack([ring + [0.0, 0.0, half], ring - [0.0, 0.0, half]])
    phi = yaw + 2.0 * math.pi * np.arange(3) / 3.0
    ee = R @ np.asarray(p_top, float)
    rotor = np.stack([params.r_S * np.cos(phi), params.r_S * np.sin(phi), np.zeros(3)], axis=1)
    grip = ee + np.stack(
        [params.l_C * np.cos(phi), params.l_C * np.sin(phi), np.full(3, -params.l_C)], axis=1
    )
    return disk, np.vstack([rotor, grip])


def _convex(points: np.ndarray) -> fcl.CollisionObject:
    """The convex hull of ``points`` as an fcl object (faces outward, as fcl wants them)."""
    from scipy.spatial import ConvexHull  # 0.2 s to import: only when a hull is made

    hull = ConvexHull(points)
    remap = np.full(len(points), -1, dtype=np.int64)
    remap[hull.vertices] = np.arange(len(hull.vertices))
    tri = remap[hull.simplices]
    a, b, c = (points[hull.simplices[:, k]] for k in range(3))
    inward = np.einsum("ij,ij->i", np.cross(b - a, c - a), hull.equations[:, :3]) < 0.0
    tri[inward] = tri[inward][:, [0, 2, 1]]
    faces = np.hstack([np.full((len(tri), 1), 3), tri]).astype(np.int32).ravel()
    return fcl.CollisionObject(fcl.Convex(points[hull.vertices], len(tri), faces), fcl.Transform())


def swept_clearance(
    corners: np.ndarray,
    parts: Sequence[np.ndarray],
    obstacles: Sequence[Obstacle],
    enough: float = math.inf,
    bounds: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> tuple[float, str | None]:
    """Smallest distance [m] between the robot swept over the convex hull of the base positions
    ``corners`` (k, 3) (convex ``parts``: point sets relative to the base; the sweep of each is
    ``conv(part + corners)``) and the obstacles, with the obstacle that gives it (negative: they
    overlap; ``(inf, None)`` without obstacles).

    An obstacle whose bounding box keeps at least ``enough`` [m] from the sweep's is not looked at
    closer: it contributes that gap, a lower bound of its distance (what a yes-or-no question at a
    threshold below ``enough`` needs, without a convex hull). The others are measured (GJK) in
    increasing gap while the gap is below the smallest distance found: a gap is at most the
    distance, so the rest cannot lower it. The result is the same as measuring each of them.
    ``bounds``: ``_box_bounds(obstacles)`` when the caller has it."""
    best, name = math.inf, None
    if not obstacles:
        return best, name
    request = fcl.DistanceRequest(enable_signed_distance=True)
    centres, lo_box, hi_box = _box_bounds(obstacles) if bounds is None else bounds
    for shape in parts:
        pts = (shape[None, :, :] + corners[:, None, :]).reshape(-1, 3)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        g = np.maximum(np.maximum(lo - hi_box, lo_box - hi), 0.0)
        gaps = np.sqrt((g * g).sum(axis=1))  # between the bounding boxes: at most the distance
        far = np.flatnonzero(gaps >= enough)
        if len(far):
            i = int(far[np.argmin(gaps[far])])
            if gaps[i] < best:
                best, name = float(gaps[i]), obstacles[i].name
        hull = None
        close = np.flatnonzero(gaps < enough)
        for i in close[np.argsort(gaps[close], kind="stable")]:
            if gaps[i] >= best:
                break
            ob = obstacles[int(i)]
            if hull is None:
                hull = _convex(pts)
            box = fcl.CollisionObject(
                fcl.Box(*map(float, ob.size)), fcl.Transform(yaw_matrix(ob.yaw), centres[i])
            )
            d = float(fcl.distance(hull, box, request, fcl.DistanceResult()))
            if fcl.collide(hull, box, fcl.CollisionRequest(), fcl.CollisionResult()):
                d = min(d, -1e-6)  # a contact, however fcl's depth turns out
            if d < best:
                best, name = d, ob.name
    return best, name


def _box_bounds(obstacles: Sequence[Obstacle]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centres (M, 3) [m] and world bounding boxes ``lo``, ``hi`` (M, 3) [m] of the boxes."""
    b = box_arrays(obstacles)
    return b.C, b.lo, b.hi


def _tube_axes(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    d = np.asarray(d, float) / np.linalg.norm(d)
    helper = np.array([0.0, 0.0, 1.0]) if abs(d[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    w1 = np.cross(d, helper)
    w1 /= np.linalg.norm(w1)
    return d, w1, np.cross(d, w1)


def tube_corners(p_G: np.ndarray, d: np.ndarray, length: float, halfwidth: float) -> np.ndarray:
    """The 8 vertices (8, 3) [m] of ``tube(p_G, d, length, halfwidth)``."""
    d, w1, w2 = _tube_axes(d)
    return np.array(
        [
            p_G + a * d + b * w1 + c * w2
            for a in (-halfwidth, length + TUBE_END)
            for b in (-halfwidth, halfwidth)
            for c in (-halfwidth, halfwidth)
        ]
    )


def tube(
    p_G: np.ndarray, d: np.ndarray, length: float, halfwidth: float
) -> tuple[np.ndarray, np.ndarray]:
    """The tube ``A p <= b`` around ``[p_G, p_G + length d]``: along ``d`` from ``-halfwidth`` to
    ``length + TUBE_END``, ``halfwidth`` across (two unit normals perpendicular to ``d``)."""
    d, w1, w2 = _tube_axes(d)
    A = np.vstack([d, -d, w1, -w1, w2, -w2])
    o = A @ np.asarray(p_G, float)
    b = o + np.array([length + TUBE_END, halfwidth, halfwidth, halfwidth, halfwidth, halfwidth])
    return A, b


def direction_candidates(
    p_G: np.ndarray, other: np.ndarray | None, elevation: float
) -> list[np.ndarray]:
    """Approach directions to try, best first: along the flight direction (horizontally towards
    ``other``, the rest the base comes from or goes to, raised by ``elevation`` [rad]); straight
    up; the eight compass directions at that elevation, nearest the flight direction first; the
    same at 45 degrees."""
    ce, se = math.cos(elevation), math.sin(elevation)
    out: list[np.ndarray] = []
    heading = None
    if other is not None:
        h = np.asarray(other, float)[:2] - np.asarray(p_G, float)[:2]
        if np.linalg.norm(h) > 1e-6:
            heading = math.atan2(h[1], h[0])
            out.append(np.array([ce * math.cos(heading), ce * math.sin(heading), se]))
    out.append(np.array([0.0, 0.0, 1.0]))
    compass = [k * math.pi / 4 for k in range(8)]
    if heading is not None:
        compass.sort(key=lambda a: abs(math.remainder(a - heading, 2 * math.pi)))
    for el in (elevation, math.radians(45.0)):
        c, s = math.cos(el), math.sin(el)
        for a in compass:
            v = np.array([c * math.cos(a), c * math.sin(a), s])
            if all(np.dot(v, u) < 0.999 for u in out):
                out.append(v)
    return out


@dataclass(frozen=True)
class _Surroundings:
    """What one task's approaches are checked against: the room shrunk by ``r_S`` (``lo``, ``hi``
    [m]), the obstacles (a mesh as its cover of boxes) with their ``_box_bounds``, those the
    retracted arm must keep from (all but the ones it meets at the grasp pose) with theirs, and the
    boxes that can stop a hover point (indices ``near`` into ``obstacles``; centres, half sizes
    [m], yaws [rad])."""

    lo: np.ndarray
    hi: np.ndarray
    obstacles: list[Obstacle]
    bounds: tuple[np.ndarray, np.ndarray, np.ndarray]
    arm_obstacles: list[Obstacle]
    arm_bounds: tuple[np.ndarray, np.ndarray, np.ndarray]
    near: np.ndarray
    centres: np.ndarray
    halves: np.ndarray
    yaws: np.ndarray


@dataclass
class _Refusals:
    """Why the directions tried so far were refused: one line each (``tried``); the swept part
    that came nearest an obstacle, ``(distance [m], obstacle, part)``; the clearest hover point of
    the directions without one, ``(clearance [m], point [m], obstacle)``; and how many valid
    directions were passed over for the rank asked."""

    tried: list[str] = field(default_factory=list)
    nearest: tuple[float, str | None, str] = (math.inf, None, "")
    best_hover: tuple[float, np.ndarray | None, str | None] = (-math.inf, None, None)
    valid: int = 0


def _surroundings(
    scene: Scene,
    params: Params,
    p_G: np.ndarray,
    reach: float,
    at_grasp: tuple[str, ...],
) -> _Surroundings:
    """The obstacles of ``scene`` as ``find_approach`` looks at them from ``p_G``. Every hover point
    lies within ``reach - r_clear`` of ``p_G``: a box whose bounding box keeps more than ``r_clear``
    from that cube (half side ``reach`` [m] in all) cannot stop one, so only the others are
    ``near``."""
    lo = np.asarray(scene.bounds.min, float) + params.r_S
    hi = np.asarray(scene.bounds.max, float) - params.r_S
    boxes_in = scene.planning_boxes()  # a mesh as its cover of boxes, each named after it
    obstacles = list(boxes_in)
    bounds = _box_bounds(boxes_in)
    if at_grasp:
        arm_keep = np.array([ob.name not in at_grasp for ob in obstacles], dtype=bool)
        arm_obstacles = [ob for ob, keep in zip(obstacles, arm_keep) if keep]
        arm_bounds = (bounds[0][arm_keep], bounds[1][arm_keep], bounds[2][arm_keep])
    else:
        arm_obstacles, arm_bounds = obstacles, bounds
    _, lo_box, hi_box = bounds
    near = np.flatnonzero(np.all((lo_box <= p_G + reach) & (hi_box >= p_G - reach), axis=1))
    boxes = box_arrays(boxes_in)
    centres, halves, yaws = boxes.C[near], boxes.H[near], boxes.yaw[near]
    return _Surroundings(
        lo, hi, obstacles, bounds, arm_obstacles, arm_bounds, near, centres, halves, yaws
    )


def _hover_point(
    env: _Surroundings,
    p_G: np.ndarray,
    d: np.ndarray,
    steps: np.ndarray,
    need: float,
    params: Params,
    refusals: _Refusals,
) -> tuple[float, np.ndarray] | None:
    """The nearest hover point ``p_H = p_G + s d`` over ``steps`` (s [m]) inside the room and
    ``need`` [m] from every obstacle, as ``(s, p_H)``; ``None`` when there is none (then the
    refusal is recorded, with the clearest point inside the room as the best hover so far)."""
    cand = p_G[None, :] + steps[:, None] * d[None, :]
    inside = np.all((cand >= env.lo) & (cand <= env.hi), axis=1)
    dists = box_distances(cand, env.centres, env.halves, env.yaws)
    clear = dists.min(axis=1, initial=math.inf)
    ok = np.flatnonzero(inside & (clear >= need))
    if len(ok):
        k = int(ok[0])
        return float(steps[k]), cand[k].copy()
    refusals.tried.append(
        f"{point_words(d)}: no hover point within {params.hover_distance_max:.2f} m"
    )
    if inside.any():
        k = int(np.flatnonzero(inside)[np.argmax(clear[inside])])
        if clear[k] > refusals.best_hover[0]:
            refusals.best_hover = (
                float(clear[k]),
                cand[k].copy(),
                env.obstacles[int(env.near[np.argmin(dists[k])])].name,
            )
    return None


def _swept_clear(
    env: _Surroundings,
    p_G: np.ndarray,
    d: np.ndarray,
    s: float,
    shape: tuple[np.ndarray, np.ndarray],
    delta: float,
    refusals: _Refusals,
) -> tuple[float, float] | None:
    """The clearances [m] of the rotor disk and of the retracted arm swept along the tube of length
    ``s`` and half width ``delta`` [m], ``(disk, arm)``, when the disk keeps ``SWEEP_MARGIN`` and
    the arm reaches no deeper than ``ARM_DODGE``; else ``None`` (the refusal recorded, and the part
    as the nearest when it came nearer than any before)."""
    corners = tube_corners(p_G, d, s, delta)
    disk, disk_name = swept_clearance(
        corners, shape[:1], env.obstacles, CLEARANCE_ENOUGH, env.bounds
    )
    arm, arm_name = swept_clearance(
        corners, shape[1:], env.arm_obstacles, CLEARANCE_ENOUGH, env.arm_bounds
    )
    if disk >= SWEEP_MARGIN and arm >= -ARM_DODGE:
        return disk, arm
    dist, name = (disk, disk_name) if disk < SWEEP_MARGIN else (arm, arm_name)
    part = "rotor disk" if disk < SWEEP_MARGIN else "retracted arm"
    refusals.tried.append(f"{point_words(d)}: the {part} meets {name!r} on the way ({dist:.3f} m)")
    if dist < refusals.nearest[0]:
        refusals.nearest = (dist, name, part)
    return None


def find_approach(
    scene: Scene,
    task_index: int,
    p_G: np.ndarray,
    yaw: float,
    other: np.ndarray | None,
    p_top: np.ndarray,
    params: Params,
    r_clear: float | Margin,
    rank: int = 0,
    what: str = "approach",
    at_grasp: tuple[str, ...] = (),
) -> Approach:
    """The ``rank``-th valid straight way between ``p_G`` and a hover point (see the module
    docstring; ``params.approach_order`` orders the ways, ``_ranked``): the hover point inside the
    room (``r_S`` from its walls) and ``r_clear`` [m] from every obstacle (the flying sphere with
    the corridor's margins; a ``Margin`` says of what), the swept shape along the tube
    ``SWEEP_MARGIN`` clear, the retracted arm's no deeper than ``ARM_DODGE`` into an obstacle other
    than those of ``at_grasp`` (they meet the shape at the grasp pose itself, the collision stage's
    matter). Raises ``PlanningError("grasp")`` when there is none, naming the obstacle that stopped
    the best direction and by how much (the swept shape's clearance, or the clearest hover point's
    against ``r_clear``)."""
    task = scene.tasks[task_index]
    steps = np.arange(HOVER_MIN, params.hover_distance_max + 1e-9, HOVER_STEP)  # s [m]
    need = float(r_clear)
    reach = (steps[-1] if len(steps) else 0.0) + need
    env = _surroundings(scene, params, p_G, reach, at_grasp)
    shape = robot_parts(yaw, p_top, params)
    refusals = _Refusals()
    ways = _ways(env, p_G, other, steps, need, shape, params, refusals)
    way = _ranked(ways, rank, params, refusals)
    if way is None:
        raise _no_approach(task, task_index, p_G, params, r_clear, rank, what, env, refusals)
    return way.approach(p_G, params.approach_tube_halfwidth)


def _ways(
    env: _Surroundings,
    p_G: np.ndarray,
    other: np.ndarray | None,
    steps: np.ndarray,
    need: float,
    shape: tuple[np.ndarray, np.ndarray],
    params: Params,
    refusals: _Refusals,
) -> Iterator[_Way]:
    """The valid ways in, in the order of ``direction_candidates`` (each refusal recorded)."""
    for d in direction_candidates(p_G, other, params.approach_elevation):
        hover = _hover_point(env, p_G, d, steps, need, params, refusals)
        if hover is None:
            continue
        s, p_H = hover
        swept = _swept_clear(env, p_G, d, s, shape, params.approach_tube_halfwidth, refusals)
        if swept is not None:
            yield _Way(d, s, p_H, swept, tuple(refusals.tried))


def _ranked(ways: Iterator[_Way], rank: int, params: Params, refusals: _Refusals) -> _Way | None:
    """The ``rank``-th of ``ways`` (0: the first). With ``approach_order`` "arm_clear" the ways on
    which the retracted arm keeps clear come first and those where it must dodge an obstacle after
    them: a dodge needs a longer arm window and leaves the arm a margin of millimetres, where the
    paper measured 1 cm of base tracking error while manipulating (Sec. VI)."""
    dodging: list[_Way] = []
    for way in ways:
        if params.approach_order == "arm_clear" and way.swept[1] < 0.0:
            dodging.append(way)
            refusals.tried.append(
                f"{point_words(way.d)}: the retracted arm reaches {-way.swept[1]:.3f} m into an "
                "obstacle on the way (passed over for a way on which it keeps clear)"
            )
        elif refusals.valid < rank:
            refusals.valid += 1
        else:
            return way
    if rank - refusals.valid < len(dodging):
        return dodging[rank - refusals.valid]
    refusals.valid += len(dodging)
    return None


@dataclass(frozen=True)
class _Way:
    """A valid direction ``d`` of ``find_approach``: its length ``s`` and hover point ``p_H`` [m],
    the swept clearances ``(disk, arm)`` [m], and why the directions before it were refused."""

    d: np.ndarray
    s: float
    p_H: np.ndarray
    swept: tuple[float, float]
    tried: tuple[str, ...]

    def approach(self, p_G: np.ndarray, delta: float) -> Approach:
        A, b = tube(p_G, self.d, self.s, delta)
        return Approach(p_G.copy(), self.p_H, self.d.copy(), self.s, A, b, *self.swept, self.tried)


def _no_approach(
    task: Task,
    task_index: int,
    p_G: np.ndarray,
    params: Params,
    r_clear: float | Margin,
    rank: int,
    what: str,
    env: _Surroundings,
    refusals: _Refusals,
) -> PlanningError:
    """The error ``find_approach`` raises when no direction gives the ``rank``-th way: fewer valid
    ways than asked for, or why none is valid (``_why_none``)."""
    label = f"the {task.kind} at {point_words(task.position)} (task {task_index})"
    tried = refusals.tried
    if rank and refusals.valid:
        return PlanningError(
            "grasp",
            f"{label} has only {refusals.valid} way(s) to {what} (asked for another)",
            task=task_index,
            details={"tried": tried},
        )
    obstacle, why = _why_none(p_G, params, r_clear, env, refusals)
    return PlanningError(
        "grasp",
        f"no way to {what} {label}: {why} ({len(tried)} directions tried)",
        obstacle=obstacle,
        task=task_index,
        point=tuple(float(x) for x in p_G),
        details={"tried": tried},
    )


def _why_none(
    p_G: np.ndarray,
    params: Params,
    r_clear: float | Margin,
    env: _Surroundings,
    refusals: _Refusals,
) -> tuple[str | None, str]:
    """The obstacle to name and why no direction is valid, best reason first: the swept shape met
    an obstacle (the nearest meeting and by how much); no hover point is clear of ``r_clear`` [m]
    (the clearest and its shortfall); no point along any direction lies in the room at all."""
    obstacle = refusals.nearest[1]
    if obstacle:
        dist, _, part = refusals.nearest
        return obstacle, (
            f"the robot's real shape (rotor disk and arm) meets obstacle {obstacle!r} "
            f"from every direction "
            f"before the flying sphere is clear "
            f"(at best the swept {part} {_swept_bound(dist, part)})"
        )
    clearest, point, name = refusals.best_hover
    if point is not None:
        hover = Margin.of(r_clear, "the hover clearance").describe()
        return name, (
            f"no point within {params.hover_distance_max:.2f} m of the base position "
            f"{point_words(p_G)} in any direction "
            f"leaves the flying sphere clear: the clearest, {point_words(point)}, "
            f"is {clearest:.3f} m from "
            f"obstacle {name!r}, short of {hover} by {float(r_clear) - clearest:.3f} m"
        )
    return obstacle, (
        f"no point within {params.hover_distance_max:.2f} m of the base position "
        f"{point_words(p_G)} in any direction "
        f"lies in the room {point_words(env.lo - params.r_S)} .. "
        f"{point_words(env.hi + params.r_S)} at least r_S "
        f"{params.r_S:.3f} m from its walls"
    )


def _swept_bound(dist: float, part: str) -> str:
    """How far [m] the swept ``part`` that came nearest is from what it must keep."""
    if part == "retracted arm":
        return f"reaches {-dist:.3f} m into it, more than the {ARM_DODGE:.3f} m the arm can dodge"
    if dist < 0.0:
        return f"overlaps it by {-dist:.3f} m, where it must keep {SWEEP_MARGIN:.3f} m clear"
    return f"keeps only {dist:.3f} m of the {SWEEP_MARGIN:.3f} m it must"


def base_grasp_position(
    p_O: np.ndarray, yaw: float, w_min: np.ndarray, w_max: np.ndarray, offset: Sequence[float]
) -> np.ndarray:
    """``p_G = p_Bf + R_psi (f * h)`` [m]: a base position from which the object still lies in
    ``W_R`` when every ``|f_k| < 1``."""
    h = 0.5 * (np.asarray(w_max, float) - np.asarray(w_min, float))
    p_G: NDArray[np.float64] = grasp_base_position(p_O, yaw, w_min, w_max) + yaw_matrix(yaw) @ (
        np.asarray(offset, float) * h
    )
    return p_G


def helper_choices(task: Task, params: Params, first: BaseChoice) -> list[BaseChoice]:
    """The other base choices the base-helps step tries for a task, in order: the next approach
    directions; other yaws within the task's tolerance; other base positions inside the
    manipulation polyhedron (0.6 of its half extents along and between the yaw frame's axes).
    At most ``params.base_helps_candidates``."""
    out = [BaseChoice(first.offset, first.yaw, r, "another approach direction") for r in (1, 2, 3)]
    tol = task.yaw_tolerance
    if tol > 0:
        for frac in (1.0, -1.0, 0.5, -0.5):
            out.append(BaseChoice(first.offset, task.yaw + frac * tol, 0, "another yaw"))
    f = 0.6
    for off in (
        (f, 0, 0),
        (-f, 0, 0),
        (0, f, 0),
        (0, -f, 0),
        (0, 0, f),
        (0, 0, -f),
        (f, f, 0),
        (-f, f, 0),
        (f, -f, 0),
        (-f, -f, 0),
    ):
        offset = (float(off[0]), float(off[1]), float(off[2]))
        out.append(BaseChoice(offset, first.yaw, 0, "another base position"))
    return out[: params.base_helps_candidates]
