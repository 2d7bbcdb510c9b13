"""Seeded scene generator for the suite (``aerial-pnp suite``): rooms with screens, shelves,
pillars and clutter near the objects, at a chosen density in [0, 1].

``generate_scene(seed, index)`` is a function of its arguments alone: the random generator is
``numpy.random.default_rng(SeedSequence([seed, index]))``, so scene ``index`` of a seed is the
same whether a suite asks for 4 scenes or 200, and on every machine. Every scene is valid by
construction, checked with the distances the planner itself uses (``grid.box_distances``):

- it passes ``scene.parse_scene`` (bounds, limits, parameters);
- ``start`` and ``end`` keep from every box the clearance the path search needs at a waypoint
  (``fly_clearance``: r_S, half the diagonal of the corridor's face-point lattice, the corridor
  overlap radius, one grid cell as the hover points get), and ``r_S`` plus a cell from the walls;
- every object sits ``SUPPORT_GAP`` above its support and keeps ``l_C`` + 1 cm from every box (the
  open gripper at the object meets nothing: the pipeline's "under the gripper" can never hold),
  and no box enters the cone that holds the shape polyhedron at the grasp pose (``shape_cone``)
  shrunk by ``1 - CLUTTER_SQUEEZE``: clutter comes nearer as the density grows;
  room furniture (screens, shelves, pillars) keeps ``FURNITURE_CLEAR`` from each object and from
  the base above it.

Whether a scene can be *planned* is the planner's question: clutter may block every way in, a
screen may close a passage. Those are the suite's failures, by stage and cause.

Density ``d`` scales the counts: per task ``Binomial(CLUTTER_MAX, d)`` clutter boxes on its
support, and in the room ``Binomial(SCREENS_MAX, d)`` screens, ``Binomial(SHELVES_MAX, d)``
shelves, ``Binomial(PILLARS_MAX, d)`` pillars (a box that finds no valid place in
``PLACEMENT_TRIES`` draws is left out; the scene's ``description`` gives the counts made).
World frame z-up, metres; yaws in degrees in the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import limits
from .grid import box_distances
from .params import Params
from .scene import SCENE_FORMAT, Scene, parse_scene

GENERATOR = "planner_core.scenegen@1"
"""Name and version of the generator: a change that alters the scenes of a seed bumps it."""
ROOM_HEIGHT = 3.0
"""Floor to ceiling [m]."""
ROOM_WIDTH = (5.0, 8.0)
"""Default range of the room's width along x and along y [m], drawn per scene."""
ROOM_WIDTH_LIMITS = (4.0, 20.0)
"""Widths [m] a caller may ask for: below 4 m two tasks and their supports do not fit."""
RESOLUTION = 0.1
"""Grid cell [m], as in the bundled scenes."""
TASK_WALL_INSET = 1.0
"""Horizontal distance [m] of each object from the walls (the base and its hover point need
room)."""
TASK_SPACING = 1.6
"""Least horizontal distance [m] between two objects (their supports and clutter do not meet)."""
OBJECT_Z = (0.6, 1.3)
"""Height range of the objects [m] (a low table to a high shelf top)."""
SUPPORT_GAP = 0.08
"""Object above its support's top [m]: the open gripper reaches ``l_C`` (0.06 m) below the
object."""
SUPPORT_EDGE = (0.5, 0.9)
"""Support (table) footprint edges [m]."""
SUPPORT_INSET = 0.1
"""Least distance [m] of the object from its support's edge, in the support's frame."""
CLUTTER_MAX = 6
"""Clutter boxes per task at density 1."""
CLUTTER_EDGE = (0.04, 0.14)
"""Clutter footprint edges [m]."""
CLUTTER_TOP = 0.25
"""Highest clutter top above its object [m]: well below the rotor disk at the grasp (about
0.45 m)."""
CLUTTER_REACH = 0.55
"""Farthest clutter centre from its object, horizontally [m]."""
BASE_HEIGHT_MIN = 0.40
"""Least height [m] of the base above the end-effector at a grasp: the top of the paper's
workspace (``w_max`` z = -0.40 m), whatever base position the base-helps step picks in ``W``."""
SHAPE_MARGIN = 0.02
"""Clearance [m] every box keeps from the shape cone (also covers the base's few millimetres of
horizontal offset from the object)."""
CLUTTER_SQUEEZE = 0.5
"""At density ``d`` clutter may come into the shape cone down to ``1 - CLUTTER_SQUEEZE d`` of its
radius: at density 0 the arm's shape at the grasp pose is clear of it whatever the yaw, at density
1 it may meet it at the task's yaw, for the collision loop and the base-helps step to resolve."""
SCREENS_MAX, SHELVES_MAX, PILLARS_MAX = 2, 2, 4
"""Room furniture at density 1."""
FURNITURE_CLEAR = 1.0
"""Distance [m] of every screen, shelf and pillar from each object and from the base above it."""
FURNITURE_GAP = 0.05
"""Horizontal gap [m] between the footprints of two pieces of furniture or supports."""
START_Z = (1.2, 2.2)
"""Height range of the start and the end [m]."""
PLACEMENT_TRIES = 60
"""Draws per box (or per task, start, end) before it is left out."""
_Footprint = tuple[NDArray[np.float64], NDArray[np.float64], float]
"""A yawed rectangle: centre xy [m], half edges [m], yaw [rad]."""


@dataclass(frozen=True)
class GeneratedScene:
    """A generated scene and what made it: ``meta`` holds ``generator``, ``seed``, ``index``,
    ``density`` and ``counts`` (tasks, picks, places, screens, shelves, pillars, clutter,
    obstacles)."""

    scene: Scene
    meta: dict[str, Any] = field(default_factory=dict)


def fly_clearance(params: Params, resolution: float = RESOLUTION) -> float:
    """Clearance [m] from every box that a waypoint (start, end) needs: the sphere ``r_S``, half the
    diagonal of the corridor's face-point lattice (``CORRIDOR_POINT_SPACING`` cells apart), the
    corridor overlap radius (pipeline ``_free_space``) and one grid cell (as its hover points)."""
    h = limits.CORRIDOR_POINT_SPACING * resolution
    return params.r_S + h / math.sqrt(2.0) + params.corridor_overlap_radius + resolution


def shape_cone(z: float, params: Params) -> float:
    """Radius [m] at height ``z`` [m] above the object of the cone that holds the shape polyhedron
    at the grasp pose: its lower triangle (circumradius ``l_C``, ``l_C`` below the EE) and its
    upper one (circumradius ``r_S``, at the base, at least ``BASE_HEIGHT_MIN`` above). The hull of
    two aligned, concentric triangles has triangular sections whose circumradius grows linearly,
    so whatever the yaw, a box farther from the object's vertical than this at every height of the
    box cannot meet the shape there."""
    t = (z + params.l_C) / (BASE_HEIGHT_MIN + params.l_C)
    return params.l_C + (params.r_S - params.l_C) * min(max(t, 0.0), 1.0)


def clearance_problems(
    scene: Scene, params: Params | None = None, squeeze: float = CLUTTER_SQUEEZE
) -> list[str]:
    """What breaks the generator's promises in ``scene`` (empty: none), in words: ``start``/``end``
    too near a box or a wall, a box too near an object or inside its shape cone shrunk by
    ``1 - squeeze``, furniture too near a task. Measured with ``grid.box_distances``; ``params``
    default to the scene's."""
    params = params or scene.planner_params()
    obs = scene.obstacles
    out: list[str] = []
    if not obs:
        return out
    boxes = _SceneBoxes(
        obs,
        np.array([o.center for o in obs], float),
        0.5 * np.array([o.size for o in obs], float),
        np.radians([o.yaw_deg for o in obs]),
    )
    for name, rest in (("start", scene.start), ("end", scene.end)):
        out += _rest_problems(scene, params, boxes, name, np.asarray(rest))
    for i, t in enumerate(scene.tasks):
        p = np.asarray(t.position, float)
        out += _object_problems(params, boxes, i, p)
        out += _cone_problems(params, boxes, i, p, squeeze)
        out += _furniture_problems(boxes, i, p)
    return out


@dataclass(frozen=True)
class _SceneBoxes:
    """A scene's box obstacles as arrays: centres [m] (n, 3), half sizes [m] (n, 3), yaws [rad]."""

    obs: tuple[Any, ...]
    C: NDArray[np.float64]
    H: NDArray[np.float64]
    Y: NDArray[np.float64]

    def distance(self, points: NDArray[np.float64], k: int | np.intp) -> NDArray[np.float64]:
        """Distances [m] of ``points`` (m, 3) from box ``k`` alone, shape (m,)."""
        return box_distances(points, self.C[k : k + 1], self.H[k : k + 1], self.Y[k : k + 1])[:, 0]


def _rest_problems(
    scene: Scene, params: Params, boxes: _SceneBoxes, name: str, rest: NDArray[np.float64]
) -> list[str]:
    """``start`` or ``end`` (``name``) nearer than ``fly_clearance`` to a box, or nearer than
    ``r_S`` plus a cell to a wall."""
    out: list[str] = []
    need = fly_clearance(params, scene.resolution)
    lo, hi = np.asarray(scene.bounds.min), np.asarray(scene.bounds.max)
    d = box_distances(rest[None], boxes.C, boxes.H, boxes.Y)[0]
    if d.min() < need - 1e-9:
        out.append(
            f"{name} is {d.min():.3f} m from {boxes.obs[int(d.argmin())].name}, "
            f"less than {need:.3f} m"
        )
    wall = min(np.min(rest - lo), np.min(hi - rest))
    if wall < params.r_S + scene.resolution - 1e-9:
        out.append(
            f"{name} is {wall:.3f} m from a wall, less than {params.r_S + scene.resolution:.3f} m"
        )
    return out


def _object_problems(
    params: Params, boxes: _SceneBoxes, i: int, p: NDArray[np.float64]
) -> list[str]:
    """The nearest box to task ``i``'s object ``p`` nearer than ``l_C`` + 1 cm (open gripper)."""
    d = box_distances(p[None], boxes.C, boxes.H, boxes.Y)[0]
    if d.min() < params.l_C + 0.01 - 1e-9:
        return [f"task {i}: {boxes.obs[int(d.argmin())].name} is {d.min():.3f} m from the object"]
    return []


def _cone_problems(
    params: Params, boxes: _SceneBoxes, i: int, p: NDArray[np.float64], squeeze: float
) -> list[str]:
    """Boxes inside task ``i``'s shape cone shrunk by ``1 - squeeze`` (plus ``SHAPE_MARGIN``)."""
    out: list[str] = []
    top, bottom = boxes.C[:, 2] + boxes.H[:, 2], boxes.C[:, 2] - boxes.H[:, 2]
    # The binding height of a box is its highest one inside the cone (the cone widens upwards).
    z = np.minimum(top, p[2] + BASE_HEIGHT_MIN) - p[2]
    inside = (z >= -params.l_C) & (bottom - p[2] <= z)
    for k in np.flatnonzero(inside):
        q = np.array([p[0], p[1], p[2] + z[k]])
        dk = boxes.distance(q[None], k)[0]
        if dk < (1.0 - squeeze) * shape_cone(z[k], params) + SHAPE_MARGIN - 1e-9:
            out.append(
                f"task {i}: {boxes.obs[k].name} enters the shape cone ({dk:.3f} m from the "
                f"object's vertical at {z[k]:+.3f} m)"
            )
    return out


def _furniture_problems(boxes: _SceneBoxes, i: int, p: NDArray[np.float64]) -> list[str]:
    """Screens, shelves and pillars nearer than ``FURNITURE_CLEAR`` to task ``i``'s object ``p``
    or to the base ``BASE_HEIGHT_MIN`` above it."""
    out: list[str] = []
    base = p + np.array([0.0, 0.0, BASE_HEIGHT_MIN])
    furniture = [
        k
        for k, o in enumerate(boxes.obs)
        if o.kind == "screen" or o.name.startswith(("pillar", "shelf"))
    ]
    for k in furniture:
        dk = min(boxes.distance(np.array([p, base]), k))
        if dk < FURNITURE_CLEAR - 1e-9:
            out.append(
                f"task {i}: {boxes.obs[k].name} is {dk:.3f} m from the task, "
                f"less than {FURNITURE_CLEAR} m"
            )
    return out


# --------------------------------------------------------------------------- generation
class _Builder:
    """The boxes placed so far, with their footprints for overlap tests."""

    def __init__(self, rng: np.random.Generator, width: tuple[float, float], params: Params):
        self.rng, self.params = rng, params
        self.half = (0.5 * width[0], 0.5 * width[1])
        self.boxes: list[dict[str, Any]] = []
        self.footprints: list[_Footprint] = []  # centre xy, half xy, yaw of supports, furniture

    def add(
        self,
        name: str,
        center: Iterable[float],
        size: Iterable[float],
        yaw_deg: float,
        kind: str,
        footprint: bool = False,
    ) -> dict[str, Any]:
        box: dict[str, Any] = {
            "name": name,
            "center": [_mm(x) for x in center],
            "size": [_mm(x) for x in size],
            "yaw_deg": round(float(yaw_deg), 1) + 0.0,
            "kind": kind,
        }
        self.boxes.append(box)
        if footprint:
            self.footprints.append(
                (
                    np.array(box["center"][:2]),
                    0.5 * np.array(box["size"][:2]),
                    math.radians(box["yaw_deg"]),
                )
            )
        return box

    def arrays(
        self, boxes: list[dict[str, Any]] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        boxes = self.boxes if boxes is None else boxes
        C = np.array([b["center"] for b in boxes], float).reshape(-1, 3)
        H = 0.5 * np.array([b["size"] for b in boxes], float).reshape(-1, 3)
        return C, H, np.radians([b["yaw_deg"] for b in boxes]).reshape(-1)

    def free_footprint(self, c: ArrayLike, half: ArrayLike, yaw_deg: float) -> bool:
        """No overlap (with ``FURNITURE_GAP``) with a support's or a furniture's footprint."""
        a: _Footprint = (
            np.asarray(c, float)[:2],
            np.asarray(half, float)[:2] + FURNITURE_GAP,
            math.radians(yaw_deg),
        )
        return not any(_rectangles_overlap(a, b) for b in self.footprints)

    def inside_room(
        self, c: NDArray[np.float64], half: NDArray[np.float64], yaw_deg: float, inset: float = 0.0
    ) -> bool:
        ext = _extent(half, yaw_deg)
        return all(abs(c[a]) + ext[a] <= self.half[a] - inset + 1e-9 for a in range(2))


def _mm(x: float) -> float:
    return round(float(x), 3) + 0.0  # millimetres in the file; no -0.0


def _extent(half: NDArray[np.float64], yaw_deg: float) -> NDArray[np.float64]:
    """Half extent along x and y [m] of a footprint of half edges ``half`` at ``yaw_deg``."""
    c, s = abs(math.cos(math.radians(yaw_deg))), abs(math.sin(math.radians(yaw_deg)))
    return np.array([c * half[0] + s * half[1], s * half[0] + c * half[1]])


def _rectangles_overlap(a: _Footprint, b: _Footprint) -> bool:
    """Separating-axis test of two yawed rectangles ``(centre xy, half edges, yaw [rad])``."""
    (ca, ha, ya), (cb, hb, yb) = a, b
    axes_a = np.array([[math.cos(ya), math.sin(ya)], [-math.sin(ya), math.cos(ya)]])
    axes_b = np.array([[math.cos(yb), math.sin(yb)], [-math.sin(yb), math.cos(yb)]])
    d = cb - ca
    for n in (*axes_a, *axes_b):
        ra = ha[0] * abs(axes_a[0] @ n) + ha[1] * abs(axes_a[1] @ n)
        rb = hb[0] * abs(axes_b[0] @ n) + hb[1] * abs(axes_b[1] @ n)
        if abs(d @ n) > ra + rb:
            return False
    return True


def _place_tasks(b: _Builder, count: int) -> list[NDArray[np.float64]]:
    objects: list[NDArray[np.float64]]
    rng, objects = b.rng, []
    for _ in range(count):
        for _ in range(PLACEMENT_TRIES):
            xy = np.array([rng.uniform(-h + TASK_WALL_INSET, h - TASK_WALL_INSET) for h in b.half])
            if all(np.hypot(*(xy - o[:2])) >= TASK_SPACING for o in objects):
                objects.append(np.array([_mm(xy[0]), _mm(xy[1]), _mm(rng.uniform(*OBJECT_Z))]))
                break
    return objects


def _support(b: _Builder, i: int, p: NDArray[np.float64]) -> dict[str, Any]:
    """A table under the object, its top ``SUPPORT_GAP`` below it, the object within its top."""
    rng = b.rng
    for _ in range(PLACEMENT_TRIES):
        size = rng.uniform(*SUPPORT_EDGE, 2)
        yaw = rng.uniform(-180.0, 180.0)
        off = np.array([rng.uniform(-1, 1) * (0.5 * s - SUPPORT_INSET) for s in size])
        c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
        xy = p[:2] - np.array([c * off[0] - s * off[1], s * off[0] + c * off[1]])
        height = p[2] - SUPPORT_GAP
        if b.inside_room(xy, 0.5 * size, yaw) and b.free_footprint(xy, 0.5 * size, yaw):
            return b.add(
                f"table-{i + 1}",
                (xy[0], xy[1], 0.5 * height),
                (size[0], size[1], height),
                yaw,
                "support",
                footprint=True,
            )
    # Beyond hope of a yawed table: an axis-aligned one centred under the object always fits the
    # room.
    height = p[2] - SUPPORT_GAP
    return b.add(
        f"table-{i + 1}",
        (p[0], p[1], 0.5 * height),
        (0.5, 0.5, height),
        0.0,
        "support",
        footprint=True,
    )


def _clutter(
    b: _Builder, i: int, p: NDArray[np.float64], table: dict[str, Any], count: int, squeeze: float
) -> int:
    """Up to ``count`` small boxes on the object's table, outside its shape cone shrunk by
    ``1 - squeeze``."""
    rng, made = b.rng, 0
    Ct, Ht, Yt = b.arrays([table])
    for j in range(count):
        for _ in range(PLACEMENT_TRIES):
            edge = rng.uniform(*CLUTTER_EDGE, 2)
            top = rng.uniform(0.0, CLUTTER_TOP)  # above the object
            height = p[2] + top - (Ct[0, 2] + Ht[0, 2])
            r, ang = rng.uniform(0.1, CLUTTER_REACH), rng.uniform(0.0, 2.0 * math.pi)
            c = np.array(
                [
                    p[0] + r * math.cos(ang),
                    p[1] + r * math.sin(ang),
                    Ct[0, 2] + Ht[0, 2] + 0.5 * height,
                ]
            )
            yaw = rng.uniform(-180.0, 180.0)
            # standing on the table: its centre over the table top
            if box_distances(np.array([[c[0], c[1], Ct[0, 2]]]), Ct, Ht, Yt)[0, 0] > 0.0:
                continue
            box: dict[str, Any] = {
                "center": [_mm(x) for x in c],
                "size": [_mm(edge[0]), _mm(edge[1]), _mm(height)],
                "yaw_deg": round(yaw, 1),
            }
            C, H, Y = b.arrays([box])
            z = min(C[0, 2] + H[0, 2], p[2] + BASE_HEIGHT_MIN) - p[2]
            d = box_distances(np.array([[p[0], p[1], p[2] + z]]), C, H, Y)[0, 0]
            if d < (1.0 - squeeze) * shape_cone(z, b.params) + SHAPE_MARGIN:
                continue
            b.add(
                f"clutter-{i + 1}-{j + 1}", box["center"], box["size"], box["yaw_deg"], "obstacle"
            )
            made += 1
            break
    return made


def _far_from(
    b: _Builder, boxes: list[dict[str, Any]], points: NDArray[np.float64], clear: float
) -> bool:
    C, H, Y = b.arrays(boxes)
    return bool(box_distances(points, C, H, Y).min() >= clear)


def _rest(b: _Builder, need: float) -> NDArray[np.float64] | None:
    """A start or end: ``need`` from every box, ``r_S`` and a cell from the walls."""
    rng, wall = b.rng, b.params.r_S + RESOLUTION
    for _ in range(PLACEMENT_TRIES * 4):
        p = np.array(
            [_mm(rng.uniform(-h + wall, h - wall)) for h in b.half] + [_mm(rng.uniform(*START_Z))]
        )
        if not b.boxes or _far_from(b, b.boxes, p[None], need):
            return p
    return None


_Part = tuple[str, tuple[float, float, float], tuple[float, float, float], float, str]
"""One box of a piece of furniture: name, centre [m], size [m], yaw [deg], kind."""
_Piece = tuple[NDArray[np.float64], NDArray[np.float64], float, list[_Part]]
"""A drawn piece of furniture: footprint centre xy [m], half edges [m], yaw [deg]; its boxes."""


def _pillar(b: _Builder, k: int) -> _Piece:
    """A square pillar, floor to ceiling, at any yaw and place."""
    rng = b.rng
    e = rng.uniform(0.2, 0.4)
    half, yaw = np.array([0.5 * e, 0.5 * e]), rng.uniform(-180.0, 180.0)
    xy = np.array([rng.uniform(-h, h) for h in b.half])
    return (
        xy,
        half,
        yaw,
        [(f"pillar-{k}", (xy[0], xy[1], 0.5 * ROOM_HEIGHT), (e, e, ROOM_HEIGHT), yaw, "obstacle")],
    )


def _screen(b: _Builder, k: int) -> _Piece:
    """A thin standing screen (5 cm), 1.2 m to 3 m long (at most half the room), 1.6 m to 2.2 m
    high, at any yaw and place."""
    rng = b.rng
    length = rng.uniform(1.2, max(1.2, min(3.0, 0.5 * min(2 * h for h in b.half))))
    height = rng.uniform(1.6, 2.2)
    half, yaw = np.array([0.5 * length, 0.025]), rng.uniform(-180.0, 180.0)
    xy = np.array([rng.uniform(-h, h) for h in b.half])
    return (
        xy,
        half,
        yaw,
        [(f"screen-{k}", (xy[0], xy[1], 0.5 * height), (length, 0.05, height), yaw, "screen")],
    )


def _shelf(b: _Builder, k: int) -> _Piece:
    """A shelf against a wall: two sides and three or four boards, its length along the wall."""
    rng = b.rng
    length, depth, height = rng.uniform(1.0, 2.0), 0.35, rng.uniform(1.4, 2.0)
    wall = int(rng.integers(4))  # +y, +x, -y, -x
    normal = (1, 0, 1, 0)[wall]  # the axis the wall is normal to
    sign = 1.0 if wall < 2 else -1.0
    along = np.array([1.0, 0.0]) if normal == 1 else np.array([0.0, 1.0])
    xy = np.zeros(2)
    xy[normal] = sign * (b.half[normal] - 0.5 * depth - 0.02)
    xy[1 - normal] = rng.uniform(-1.0, 1.0) * max(0.0, b.half[1 - normal] - 0.5 * length - 0.05)
    half = (
        np.array([0.5 * length, 0.5 * depth])
        if normal == 1
        else np.array([0.5 * depth, 0.5 * length])
    )
    part_yaw = 0.0 if normal == 1 else 90.0  # the boards' length along the wall
    parts: list[_Part] = []
    for side in (-1, 1):
        off = side * (0.5 * length - 0.015) * along
        parts.append(
            (
                f"shelf-{k}-side-{'ab'[side > 0]}",
                (xy[0] + off[0], xy[1] + off[1], 0.5 * height),
                (0.03, depth, height),
                part_yaw,
                "obstacle",
            )
        )
    boards = int(rng.integers(3, 5))
    for j in range(boards):
        z = 0.1 + j * (height - 0.12) / (boards - 1)
        parts.append(
            (
                f"shelf-{k}-board-{j + 1}",
                (xy[0], xy[1], z),
                (length - 0.06, depth, 0.03),
                part_yaw,
                "obstacle",
            )
        )
    return xy, half, 0.0, parts  # the footprint's yaw is 0: in world axes


_PIECES = {"pillar": _pillar, "screen": _screen, "shelf": _shelf}
"""The drawing of one piece of furniture, by kind."""


def _furniture(
    b: _Builder,
    kind: str,
    k: int,
    protected: NDArray[np.float64],
    rests: NDArray[np.float64],
    need: float,
) -> bool:
    """One screen, shelf or pillar (named ``kind-k``) clear of the tasks and the rests: drawn
    up to ``PLACEMENT_TRIES`` times until it lies in the room, off every footprint, at least
    ``FURNITURE_CLEAR`` from the ``protected`` points and ``need`` from the ``rests``."""
    for _ in range(PLACEMENT_TRIES):
        xy, half, yaw, parts = _PIECES[kind](b, k)
        if not b.inside_room(xy, half, yaw) or not b.free_footprint(xy, half, yaw):
            continue
        boxes: list[dict[str, Any]] = [
            {"center": [_mm(x) for x in c_], "size": [_mm(x) for x in s_], "yaw_deg": round(y_, 1)}
            for _, c_, s_, y_, _ in parts
        ]
        if len(protected) and not _far_from(b, boxes, protected, FURNITURE_CLEAR):
            continue
        if not _far_from(b, boxes, rests, need):
            continue
        for (name, c_, s_, y_, kd), box in zip(parts, boxes):
            b.add(name, box["center"], box["size"], box["yaw_deg"], kd)
        b.footprints.append((xy, half, math.radians(yaw)))
        return True
    return False


def _check_arguments(
    seed: int, index: int, density: float | None, room: float | None, max_tasks: int
) -> None:
    """``generate_scene``'s arguments within range, else ``ValueError``."""
    if not (isinstance(seed, int) and seed >= 0 and isinstance(index, int) and index >= 0):
        raise ValueError("seed and index must be integers >= 0")
    if density is not None and not 0.0 <= density <= 1.0:
        raise ValueError(f"density {density} is not within [0, 1]")
    if room is not None and not ROOM_WIDTH_LIMITS[0] <= room <= ROOM_WIDTH_LIMITS[1]:
        raise ValueError(
            f"room width {room} m is not within {ROOM_WIDTH_LIMITS[0]:g} to "
            f"{ROOM_WIDTH_LIMITS[1]:g} m"
        )
    if not 1 <= max_tasks <= 4:
        raise ValueError(f"max_tasks {max_tasks} is not within 1 to 4")


def _tasks(rng: np.random.Generator, objects: list[NDArray[np.float64]]) -> list[dict[str, Any]]:
    """The tasks at the objects, alternately picks and places, each at a drawn yaw [deg] and
    yaw tolerance (0 or 30 deg)."""
    tasks = []
    for i, p in enumerate(objects):
        kind = "pick" if i % 2 == 0 else "place"
        yaw = round(float(rng.uniform(-180.0, 180.0)), 1) + 0.0
        tol = float(rng.choice([0.0, 30.0]))
        task: dict[str, Any] = {
            "kind": kind,
            "position": [float(x) for x in p],
            "yaw_deg": yaw,
            "name": f"{kind}-{i + 1}",
        }
        if tol:
            task["yaw_tolerance_deg"] = tol
        tasks.append(task)
    return tasks


def _supports_and_clutter(b: _Builder, objects: list[NDArray[np.float64]], d: float) -> int:
    """A table under each object, then ``Binomial(CLUTTER_MAX, d)`` clutter boxes on each (the
    shape cone shrunk by ``1 - CLUTTER_SQUEEZE d``); the number of clutter boxes made."""
    tables = [_support(b, i, p) for i, p in enumerate(objects)]
    return sum(
        _clutter(b, i, p, tables[i], int(b.rng.binomial(CLUTTER_MAX, d)), CLUTTER_SQUEEZE * d)
        for i, p in enumerate(objects)
    )


def _start_end(
    b: _Builder, need: float, seed: int, index: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The start and the end (the start itself half of the time), ``need`` from every box."""
    start = _rest(b, need)
    end = start if b.rng.uniform() < 0.5 else _rest(b, need)
    if start is None or end is None:  # the clutter left no room: place it before the clutter
        raise RuntimeError(f"seed {seed}, scene {index}: no clear start found (a generator bug)")
    return start, end


def _room_furniture(
    b: _Builder,
    d: float,
    objects: list[NDArray[np.float64]],
    rests: NDArray[np.float64],
    need: float,
) -> dict[str, int]:
    """``Binomial(cap, d)`` tries at each kind of furniture, clear of each object and of the base
    ``BASE_HEIGHT_MIN`` above it; the counts made, by kind."""
    protected = np.array(
        [q for p in objects for q in (p, p + np.array([0.0, 0.0, BASE_HEIGHT_MIN]))]
    ).reshape(-1, 3)
    counts = {"screens": 0, "shelves": 0, "pillars": 0}
    for kind, key, cap in (
        ("screen", "screens", SCREENS_MAX),
        ("shelf", "shelves", SHELVES_MAX),
        ("pillar", "pillars", PILLARS_MAX),
    ):
        for _ in range(int(b.rng.binomial(cap, d))):
            counts[key] += _furniture(b, kind, counts[key] + 1, protected, rests, need)
    return counts


def _scene_data(
    seed: int,
    index: int,
    d: float,
    b: _Builder,
    counts: dict[str, int],
    tasks: list[dict[str, Any]],
    rests: tuple[NDArray[np.float64], NDArray[np.float64]],
) -> dict[str, Any]:
    """The scene file's content (``aerial-pnp/scene@1``): the title and description say what
    was made."""
    width = (2.0 * b.half[0], 2.0 * b.half[1])
    return {
        "format": SCENE_FORMAT,
        "title": f"Generated scene {index} (seed {seed}, density {d:.2f})",
        "description": (
            f"{GENERATOR}: {counts['tasks']} task(s) ({counts['picks']} pick, "
            f"{counts['places']} place), "
            f"{counts['screens']} screen(s), {counts['shelves']} shelf(s), "
            f"{counts['pillars']} pillar(s), "
            f"{counts['clutter']} clutter box(es) near the objects, in a {width[0]:g} m x "
            f"{width[1]:g} m x {ROOM_HEIGHT:g} m room."
        ),
        "bounds": {
            "min": [-0.5 * width[0], -0.5 * width[1], 0.0],
            "max": [0.5 * width[0], 0.5 * width[1], ROOM_HEIGHT],
        },
        "resolution": RESOLUTION,
        "start": [float(x) for x in rests[0]],
        "end": [float(x) for x in rests[1]],
        "tasks": tasks,
        "obstacles": b.boxes,
        "params": {},
    }


def generate_scene(
    seed: int,
    index: int = 0,
    *,
    density: float | None = None,
    room: float | None = None,
    max_tasks: int = 4,
) -> GeneratedScene:
    """Scene ``index`` of ``seed``: ``density`` in [0, 1] (None: drawn uniformly per scene),
    ``room`` the width along x and y [m] (None: drawn from ``ROOM_WIDTH`` per axis), one to
    ``max_tasks`` (1 to 4) tasks, alternately picks and places, at any yaw. Raises ``ValueError``
    for arguments out of range; the scene returned always satisfies ``clearance_problems``."""
    _check_arguments(seed, index, density, room, max_tasks)
    rng = np.random.default_rng(np.random.SeedSequence([seed, index]))
    params = Params()
    # Draw every number in a fixed order whatever the options, so that changing one option does
    # not reshuffle what the others produce.
    d = round(float(rng.uniform(0.0, 1.0)), 2)
    d = d if density is None else float(density)
    width: tuple[float, float] = (_mm(rng.uniform(*ROOM_WIDTH)), _mm(rng.uniform(*ROOM_WIDTH)))
    width = width if room is None else (_mm(room), _mm(room))
    b = _Builder(rng, width, params)
    objects = _place_tasks(b, int(rng.integers(1, max_tasks + 1)))
    tasks = _tasks(rng, objects)
    clutter = _supports_and_clutter(b, objects, d)
    need = fly_clearance(params)
    rests = _start_end(b, need, seed, index)
    counts = _room_furniture(b, d, objects, np.array(rests), need)
    counts.update(
        tasks=len(tasks),
        picks=sum(t["kind"] == "pick" for t in tasks),
        places=sum(t["kind"] == "place" for t in tasks),
        clutter=clutter,
        obstacles=len(b.boxes),
    )
    data = _scene_data(seed, index, d, b, counts, tasks, rests)
    scene = parse_scene(data, f"<{GENERATOR} seed {seed} scene {index}>")
    problems = clearance_problems(scene, params)
    if problems:  # a broken promise is the generator's bug, never a scene handed on
        raise RuntimeError(f"seed {seed}, scene {index}: " + "; ".join(problems))
    meta = {
        "generator": GENERATOR,
        "seed": seed,
        "index": index,
        "density": d,
        "room_m": list(width),
        "counts": counts,
    }
    return GeneratedScene(scene, meta)
