"""Drawing: scenes, plans and the robot into named viser subtrees, one subtree per layer.

Every ``draw_*`` method of ``LayerDrawer`` is a function of its arguments only: it replaces the
whole content of its layer (nodes it drew before and does not draw now are removed). Visibility
is a property of the layer's root frame, so a toggle never redraws. The caller (the studio's
render thread) wraps the calls in ``server.atomic()`` and flushes once.

Node names (the layers' roots):

- ``/scene/room``, ``/scene/obstacles``, ``/scene/tasks``, ``/scene/start_end``
- ``/plan/path``, ``/plan/corridor``, ``/plan/manipulation``, ``/plan/approach`` (hover and
  depart points, the ways in and out), ``/plan/approach_tubes``, ``/plan/base``, ``/plan/ee``,
  ``/plan/collision``, ``/plan/no_avoidance``, ``/plan/failure``
- ``/robot/vehicle`` (body, rotor disk, arm, gripper), ``/robot/collision_model`` (the verifier's
  model now: the flying sphere, or the rotor disk and the shape polyhedron near a task)

Defaults: ``DEFAULT_TOGGLES``, and per scene ``default_toggles(scene)`` (the no-avoidance
comparison is on when the scene's description mentions ``--no-avoidance``).

The pure geometry (box edges, disk and cylinder meshes, arrows) is in ``geometry.py``; colours in
``palette.py``.

Line segments always carry per-vertex colours (N, 2, 3) uint8 (a node that switches between one
colour and per-vertex colours draws grey in viser 1.1).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner_core.polytope import Polytope

from . import palette as P
from .editing import yaw_to_wxyz
from .geometry import (arrow_segments, box_edges, cylinder_mesh, disk_mesh, merge_meshes, obstacle_box_edges,
                       points_in_obstacles, segments_of)
from .robot import CollisionModel, RobotPose, rotation_to_wxyz


@dataclass(frozen=True)
class LayerSpec:
    key: str
    label: str
    root: str
    default: bool = True


LAYERS: tuple[LayerSpec, ...] = (
    LayerSpec("room", "Room bounds and ground grid", "/scene/room"),
    LayerSpec("obstacles", "Obstacles", "/scene/obstacles"),
    LayerSpec("tasks", "Object and target (yaw)", "/scene/tasks"),
    LayerSpec("start_end", "Start and end", "/scene/start_end"),
    LayerSpec("path", "A* path", "/plan/path"),
    LayerSpec("corridor", "Moving-stage corridor", "/plan/corridor"),
    LayerSpec("manipulation", "Manipulation polyhedra", "/plan/manipulation"),
    LayerSpec("approach", "Approach: hover points and directions", "/plan/approach"),
    LayerSpec("approach_tubes", "Approach tubes (straight ways in and out)", "/plan/approach_tubes"),
    LayerSpec("base", "Base trajectory", "/plan/base"),
    LayerSpec("ee", "End-effector trajectory", "/plan/ee"),
    LayerSpec("collision_model", "Collision model (now)", "/robot/collision_model"),
    LayerSpec("collision", "Collision stretches and mirror points", "/plan/collision"),
    LayerSpec("no_avoidance", "No-avoidance trajectory", "/plan/no_avoidance", default=False),
    LayerSpec("robot", "Robot (body, rotor disk, arm, gripper)", "/robot/vehicle"),
    LayerSpec("violations", "Verifier violations (red markers)", "/plan/violations"),
)
LAYER_KEYS = tuple(s.key for s in LAYERS)
DEFAULT_TOGGLES = {s.key: s.default for s in LAYERS}
FAILURE_ROOT = "/plan/failure"
NO_AVOIDANCE_HINT = "--no-avoidance"
"""A scene whose description mentions this shows the no-avoidance comparison by default."""


def default_toggles(scene) -> dict[str, bool]:
    """The layers shown by default for ``scene``: ``DEFAULT_TOGGLES``, with the no-avoidance
    comparison on when the scene's description mentions ``--no-avoidance`` (the scene invites the
    reader to compare, e.g. the paper's example 1)."""
    out = dict(DEFAULT_TOGGLES)
    if NO_AVOIDANCE_HINT in (getattr(scene, "description", "") or ""):
        out["no_avoidance"] = True
    return out

MAX_LINE_POINTS = 400


def _u8(c) -> np.ndarray:
    return np.asarray(c, dtype=np.uint8)


def decimate(n: int, keep: np.ndarray | None = None, limit: int = MAX_LINE_POINTS) -> np.ndarray:
    """Indices of at most about ``limit`` of ``n`` samples, always the last one, plus every index
    where ``keep`` is True (e.g. the short manipulation windows, drawn at full resolution)."""
    step = max(1, int(math.ceil(n / limit)))
    mask = np.zeros(n, bool)
    mask[::step] = True
    mask[-1] = True
    if keep is not None:  # the windows at a finer step, a quarter of the budget
        k = np.flatnonzero(keep)
        if len(k):
            mask[k[:: max(1, int(math.ceil(len(k) / (limit / 2))))]] = True
    return np.flatnonzero(mask)


def speed_colors(v: np.ndarray, lo: np.ndarray, hi: np.ndarray, v_ref: float | None = None) -> np.ndarray:
    """Per-vertex colours (m-1, 2, 3) of a polyline from speeds ``|v|`` (m,), slow ``lo`` to fast ``hi``."""
    s = np.linalg.norm(np.asarray(v, float), axis=1)
    ref = v_ref if v_ref else max(float(s.max()) if len(s) else 0.0, 1e-6)
    c = P.ramp(lo, hi, s / ref)
    return np.stack([c[:-1], c[1:]], axis=1)


def solid_colors(n_segments: int, color: np.ndarray) -> np.ndarray:
    return np.broadcast_to(_u8(color), (n_segments, 2, 3)).copy()


def collision_stretches(plan, ee: np.ndarray, windows: np.ndarray, n_along: int = 6) -> np.ndarray:
    """Segments (k, 2, 3) of the end-effector trajectory ``ee`` (samples of ``plan``) along which
    the arm, approximated by the segment from the base to the end-effector, meets an obstacle.

    A cheap drawing aid for the studio (points in boxes), only inside ``windows`` (a mask of the
    samples of the reach and retract); the planner's GJK check is the authority."""
    s = plan.samples
    idx = np.flatnonzero(windows)
    if len(idx) < 2 or not plan.scene.obstacles:
        return np.zeros((0, 2, 3))
    pB, pE = s.base_position[idx], ee[idx]
    f = np.linspace(0.15, 1.0, n_along)
    pts = pB[:, None, :] + f[None, :, None] * (pE - pB)[:, None, :]
    hit = points_in_obstacles(pts.reshape(-1, 3), plan.scene.obstacles).reshape(len(idx), n_along)
    bad = np.any(hit >= 0, axis=1)
    seg = bad[:-1] & bad[1:] & (np.diff(idx) == 1)
    return np.stack([pE[:-1][seg], pE[1:][seg]], axis=1)


def manipulation_mask(plan) -> np.ndarray | None:
    s = plan.samples
    if s is None:
        return None
    m = np.zeros(len(s.t), bool)
    for man in plan.manipulations:
        m |= (s.t >= man.t_B) & (s.t <= man.t_retracted)
    return m


class _MeshCache:
    """Polytope meshes by their (A, b) bytes: a drag replans often with unchanged polyhedra."""

    def __init__(self, size: int = 512):
        self._d: OrderedDict[bytes, tuple[np.ndarray, np.ndarray] | None] = OrderedDict()
        self._size = size

    def mesh(self, A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        key = np.ascontiguousarray(A, float).tobytes() + b"|" + np.ascontiguousarray(b, float).tobytes()
        if key in self._d:
            self._d.move_to_end(key)
            return self._d[key]
        try:
            out = Polytope(A, b).mesh()
        except Exception:  # an empty or unbounded polyhedron is not drawn
            out = None
        self._d[key] = out
        while len(self._d) > self._size:
            self._d.popitem(last=False)
        return out


def approach_arrows(m) -> tuple[np.ndarray, np.ndarray]:
    """The ways in and out of a manipulation ``m``, segments (k, 2, 3) each: the arrow from the
    hover point to the base grasp position ``base_position`` (the base flies in), and the arrow from
    ``base_position`` to the depart point (it flies out). Empty without the points."""
    none = np.zeros((0, 2, 3))
    p = np.asarray(m.base_position, float)
    h, d = getattr(m, "hover_point", None), getattr(m, "depart_point", None)
    way_in = arrow_segments(np.asarray(h, float), p) if h is not None else none
    way_out = arrow_segments(p, np.asarray(d, float)) if d is not None else none
    return way_in, way_out


_STRUCTURAL = {"wireframe", "side", "flat_shading", "material", "cast_shadow", "receive_shadow", "point_shape",
               "anchor", "show_axes", "plane", "thickness_units"}


class _Node:
    __slots__ = ("kind", "handle", "shape")

    def __init__(self, kind: str, handle: Any, shape: tuple):
        self.kind, self.handle, self.shape = kind, handle, shape


class _Batch:
    """The nodes one ``draw_*`` call wants in a layer. A node of the same kind and structure as
    before is updated in place (viser skips unchanged properties); others are created; nodes not
    wanted any more are removed when the batch closes. Creating a node costs about a millisecond
    in viser 1.1, updating one a few microseconds, which keeps a drag's redraws cheap."""

    def __init__(self, drawer: "LayerDrawer", key: str):
        self.d, self.key = drawer, key
        self.root = drawer._root_path(key)
        self.old: dict[str, _Node] = drawer._nodes[key]
        self.new: dict[str, _Node] = {}

    def __enter__(self) -> "_Batch":
        return self

    def __exit__(self, *exc) -> None:
        for name, n in self.old.items():
            if name not in self.new:
                n.handle.remove()
        self.d._nodes[self.key] = self.new

    def _upsert(self, name: str, kind: str, shape: tuple, create, props: dict[str, Any]) -> Any:
        n = self.old.get(name)
        if n is not None and n.kind == kind and n.shape == shape:
            for k, v in props.items():
                setattr(n.handle, k, v)
        else:
            if n is not None:
                n.handle.remove()
            n = _Node(kind, create(), shape)
        self.new[name] = n
        return n.handle

    def _add(self, method: str, name: str, shape_keys: tuple, args: tuple, kw: dict[str, Any]) -> Any:
        path = f"{self.root}/{name}"
        structural = tuple(sorted((k, v) for k, v in kw.items() if k in _STRUCTURAL))
        shape = (structural,) + tuple(np.shape(a) for a in shape_keys)
        fn = getattr(self.d.api, method)
        props = {k: v for k, v in kw.items() if k not in _STRUCTURAL}
        return self._upsert(name, method, shape, lambda: fn(path, *args, **kw), props)

    def box(self, name: str, **kw) -> Any:
        return self._add("add_box", name, (), (), kw)

    def sphere(self, name: str, **kw) -> Any:
        return self._add("add_icosphere", name, (), (), kw)

    def lines(self, name: str, points: np.ndarray, colors: np.ndarray, **kw) -> Any:
        points = np.asarray(points, np.float32)
        colors = np.asarray(colors, np.uint8)
        h = self._add("add_line_segments", name, (points,), (points, colors), kw)
        if self.new[name].handle is h and self.old.get(name) is self.new[name]:
            h.points, h.colors = points, colors
        return h

    def mesh(self, name: str, vertices: np.ndarray, faces: np.ndarray, **kw) -> Any:
        vertices, faces = np.asarray(vertices, np.float32), np.asarray(faces, np.uint32)
        h = self._add("add_mesh_simple", name, (vertices, faces), (vertices, faces), kw)
        if self.old.get(name) is self.new[name]:
            h.vertices, h.faces = vertices, faces
        return h

    def points(self, name: str, points: np.ndarray, colors: np.ndarray, **kw) -> Any:
        points = np.asarray(points, np.float32)
        h = self._add("add_point_cloud", name, (points,), (points, colors), kw)
        if self.old.get(name) is self.new[name]:
            h.points = points
            h.colors = np.broadcast_to(np.asarray(colors, np.uint8), points.shape).copy() \
                if np.shape(colors) == (3,) else np.asarray(colors, np.uint8)
        return h

    def label(self, name: str, text: str, **kw) -> Any:
        h = self._add("add_label", name, (), (text,), kw)
        if self.old.get(name) is self.new[name]:
            h.text = text
        return h

    def frame(self, name: str, **kw) -> Any:
        kw.setdefault("show_axes", False)
        return self._add("add_frame", name, (), (), kw)

    def raw(self, name: str, kind: str, create) -> Any:
        """A node created once by ``create(path)`` and kept as it is while the batch wants it."""
        n = self.old.get(name)
        if n is None or n.kind != kind:
            if n is not None:
                n.handle.remove()
            n = _Node(kind, create(f"{self.root}/{name}"), ())
        self.new[name] = n
        return n.handle


def _t(c) -> tuple[int, int, int]:
    return tuple(int(x) for x in np.asarray(c).reshape(3))  # type: ignore[return-value]


class LayerDrawer:
    """Retained drawing into ``scene_api`` (``server.scene``); see the module docstring."""

    def __init__(self, scene_api):
        self.api = scene_api
        self.roots: dict[str, Any] = {}
        self._nodes: dict[str, dict[str, _Node]] = {}
        self._meshes = _MeshCache()
        for top in ("/scene", "/plan", "/robot"):
            self.api.add_frame(top, show_axes=False)
        for spec in LAYERS:
            self.roots[spec.key] = self.api.add_frame(spec.root, show_axes=False, visible=spec.default)
            self._nodes[spec.key] = {}
        self.roots["failure"] = self.api.add_frame(FAILURE_ROOT, show_axes=False)
        self._nodes["failure"] = {}

    # ------------------------------------------------------------------ plumbing
    def set_visible(self, key: str, visible: bool) -> None:
        self.roots[key].visible = bool(visible)

    def _root_path(self, key: str) -> str:
        return FAILURE_ROOT if key == "failure" else next(s.root for s in LAYERS if s.key == key)

    def layer(self, key: str) -> _Batch:
        return _Batch(self, key)

    def node_names(self, key: str) -> list[str]:
        return sorted(self._nodes[key])

    def handle(self, key: str, name: str) -> Any:
        n = self._nodes[key].get(name)
        return n.handle if n is not None else None

    # ------------------------------------------------------------------ scene
    def draw_scene(self, scene, highlight_obstacle: str | None = None, highlight_task: int | None = None) -> None:
        self._draw_room(scene)
        self._draw_obstacles(scene, highlight_obstacle)
        self._draw_tasks(scene, highlight_task)
        self._draw_start_end(scene)

    def _draw_room(self, scene) -> None:
        lo, hi = np.array(scene.bounds.min), np.array(scene.bounds.max)
        with self.layer("room") as L:
            e = box_edges(lo, hi)
            L.lines("edges", e, solid_colors(len(e), P.ROOM_EDGES), thickness=0.012)
            key = (tuple(lo), tuple(hi))
            L.raw(f"grid_{abs(hash(key))}", "grid", lambda path: self.api.add_grid(
                path, width=float(hi[0] - lo[0]), height=float(hi[1] - lo[1]), plane="xy", cell_size=0.5,
                section_size=1.0, cell_color=_t(P.GRID_CELL), section_color=_t(P.GRID_SECTION), shadow_opacity=0.0,
                position=((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2] + 1e-3)))

    def _draw_obstacles(self, scene, highlight: str | None) -> None:
        with self.layer("obstacles") as L:
            for i, o in enumerate(scene.obstacles):
                key = f"o{i}"
                bad = o.name == highlight
                color = P.FAILURE if bad else P.OBSTACLE.get(o.kind, P.OBSTACLE["obstacle"])
                opacity = 0.55 if (o.kind == "screen" and not bad) else None
                L.box(key, color=_t(color), dimensions=tuple(float(x) for x in o.size), position=tuple(o.center),
                      wxyz=yaw_to_wxyz(o.yaw), opacity=opacity, cast_shadow=False, receive_shadow=False)
                e = obstacle_box_edges(o)
                L.lines(key + "_edges", e, solid_colors(len(e), P.FAILURE if bad else P.dim(color, -0.35)),
                        thickness=0.02 if bad else 0.006)

    def _draw_tasks(self, scene, highlight: int | None) -> None:
        with self.layer("tasks") as L:
            for i, t in enumerate(scene.tasks):
                key = f"task{i}"
                p = np.array(t.position, float)
                if t.kind == "pick":
                    L.box(key + "_pick", color=_t(P.OBJECT), dimensions=(0.1, 0.06, 0.06), position=tuple(p),
                          wxyz=yaw_to_wxyz(t.yaw), cast_shadow=False)
                else:
                    L.box(key + "_place", color=_t(P.TARGET), dimensions=(0.16, 0.12, 0.012),
                          position=tuple(p - [0, 0, 0.03]), wxyz=yaw_to_wxyz(t.yaw), opacity=0.8, cast_shadow=False)
                d = np.array([math.cos(t.yaw), math.sin(t.yaw), 0.0])
                tip = p + 0.3 * d
                side = np.array([-d[1], d[0], 0.0])
                arrow = np.array([[p, tip], [tip, tip - 0.07 * d + 0.04 * side], [tip, tip - 0.07 * d - 0.04 * side]])
                L.lines(key + "_yaw", arrow, solid_colors(3, P.YAW_ARROW), thickness=0.012)
                if highlight == i:
                    L.sphere(key + "_bad", radius=0.14, color=_t(P.FAILURE), position=tuple(p), wireframe=True)

    def _draw_start_end(self, scene) -> None:
        with self.layer("start_end") as L:
            L.sphere("start", radius=0.07, color=_t(P.START), position=tuple(scene.start), cast_shadow=False)
            L.sphere("end", radius=0.09, color=_t(P.END), wireframe=True, position=tuple(scene.end))

    # ------------------------------------------------------------------ plan
    def clear_plan(self) -> None:
        for key in ("path", "corridor", "manipulation", "approach", "approach_tubes", "base", "ee", "collision"):
            with self.layer(key):
                pass

    def draw_plan(self, plan, dimmed: bool = False, speed_as_color: bool = True) -> None:
        """Every plan layer of ``plan`` (whatever fields it has), dimmed for a superseded plan."""
        c = (lambda col: P.dim(col)) if dimmed else (lambda col: _u8(col))  # noqa: E731
        op = P.DIM_OPACITY if dimmed else 1.0

        with self.layer("path") as L:  # A* path and the grasp base positions
            segs = [segments_of(q) for q in plan.paths if len(q) >= 2]
            if segs:
                s = np.concatenate(segs)
                L.lines("lines", s, solid_colors(len(s), c(P.PATH)), thickness=0.012)
            if plan.waypoints is not None and len(plan.waypoints) > 2:
                L.points("waypoints", np.asarray(plan.waypoints[1:-1]), c(P.WAYPOINT), point_size=0.06,
                         point_shape="circle")

        # corridor polyhedra: one batched (merged) mesh per kind, duplicates drawn once
        for kind, key, color, opacity in (("moving", "corridor", P.CORRIDOR, P.CORRIDOR_OPACITY),
                                          ("manipulation", "manipulation", P.MANIPULATION, P.MANIPULATION_OPACITY),
                                          ("approach", "approach_tubes", P.APPROACH, P.APPROACH_OPACITY)):
            seen, meshes = set(), []
            for span in plan.corridor:
                if span.kind != kind:
                    continue
                k = span.A.tobytes() + span.b.tobytes()
                if k in seen:
                    continue
                seen.add(k)
                m = self._meshes.mesh(span.A, span.b)
                if m is not None:
                    meshes.append(m)
            merged = merge_meshes(meshes)
            with self.layer(key) as L:
                if merged is not None:  # side="front": "double" halves the frame rate in software WebGL
                    L.mesh("mesh", merged[0], merged[1], color=_t(c(color)), opacity=opacity * op,
                           flat_shading=True, side="front", cast_shadow=False, receive_shadow=False)

        self.draw_approach(plan, dimmed)
        s = plan.samples
        man = manipulation_mask(plan)
        with self.layer("base") as L:
            if s is not None and len(s.t) >= 2:
                idx = decimate(len(s.t))
                pts = s.base_position[idx]
                cols = speed_colors(s.base_velocity[idx], P.BASE_SLOW, P.BASE_FAST) if speed_as_color else \
                    solid_colors(len(idx) - 1, P.BASE_SLOW)
                L.lines("line", segments_of(pts), c(cols), thickness=0.04)
            elif plan.base is not None:
                pts = plan.base.evaluate(np.linspace(0.0, plan.base.t_end, 400))
                L.lines("line", segments_of(pts), c(solid_colors(len(pts) - 1, P.BASE_SLOW)), thickness=0.04)

        with self.layer("ee") as L:
            if s is not None and s.ee_position is not None and len(s.t) >= 2:
                idx = decimate(len(s.t), keep=man)
                ee = np.asarray(s.ee_position)
                idx = idx[np.all(np.isfinite(ee[idx]), axis=1)]
                if len(idx) >= 2:
                    v = s.ee_velocity[idx] if s.ee_velocity is not None else np.zeros((len(idx), 3))
                    cols = speed_colors(v, P.EE_SLOW, P.EE_FAST) if speed_as_color else \
                        solid_colors(len(idx) - 1, P.EE_SLOW)
                    L.lines("line", segments_of(ee[idx]), c(cols), thickness=0.025)
        self.draw_collision(plan, dimmed)

    def draw_approach(self, plan, dimmed: bool = False) -> None:
        """Per manipulation: a marker at the hover point (solid, where the base switches from the
        sphere to its real shape on the way in) and at the depart point (a ring, where it switches
        back), and arrows along the straight ways in and out of ``base_position``."""
        c = (lambda col: P.dim(col)) if dimmed else (lambda col: _u8(col))  # noqa: E731
        with self.layer("approach") as L:
            ins, outs = [], []
            for k, m in enumerate(plan.manipulations):
                way_in, way_out = approach_arrows(m)
                ins.append(way_in)
                outs.append(way_out)
                if getattr(m, "hover_point", None) is not None:
                    L.sphere(f"hover{k}", radius=0.045, color=_t(c(P.APPROACH)),
                             position=tuple(float(x) for x in m.hover_point), cast_shadow=False, receive_shadow=False)
                if getattr(m, "depart_point", None) is not None:
                    L.sphere(f"depart{k}", radius=0.075, color=_t(c(P.DEPART)), wireframe=True,
                             position=tuple(float(x) for x in m.depart_point), cast_shadow=False,
                             receive_shadow=False)
            for name, segs, color in (("way_in", ins, P.APPROACH), ("way_out", outs, P.DEPART)):
                e = np.concatenate(segs) if segs else np.zeros((0, 2, 3))
                if len(e):
                    L.lines(name, e, solid_colors(len(e), c(color)), thickness=0.016)

    def draw_collision(self, plan, dimmed: bool = False) -> None:
        """The collision loop of ``plan``: arm-obstacle stretches along its end-effector trajectory,
        the mirror points, and the obstacles the loop fought with."""
        c = (lambda col: P.dim(col)) if dimmed else (lambda col: _u8(col))  # noqa: E731
        s = plan.samples
        with self.layer("collision") as L:
            if s is not None and s.ee_position is not None and len(s.t) >= 2:
                stretches = collision_stretches(plan, np.asarray(s.ee_position), manipulation_mask(plan))
                if len(stretches):
                    L.lines("stretches", stretches, solid_colors(len(stretches), c(P.COLLISION)), thickness=0.03)
            mirrors = [p for m in plan.manipulations for p in m.mirror_points]
            if mirrors:
                L.points("mirrors", np.asarray(mirrors), c(P.MIRROR), point_size=0.05, point_shape="diamond")
            names = {n for m in plan.manipulations for n in m.colliding_obstacles}
            boxes = [obstacle_box_edges(o) for o in plan.scene.obstacles if o.name in names]
            if boxes:
                e = np.concatenate(boxes)
                L.lines("obstacles", e, solid_colors(len(e), c(P.MIRROR)), thickness=0.012)

    def draw_no_avoidance(self, plan) -> None:
        """The end-effector trajectory planned without the collision loop, for comparison (grey),
        and where it collides: the planner's ``collision_stretches`` of each manipulation, thick
        red from ``T_L`` to ``T_R`` along the trajectory, their ends marked, and the obstacle named."""
        with self.layer("no_avoidance") as L:
            s = getattr(plan, "samples", None) if plan is not None else None
            if s is None or s.ee_position is None:
                return
            ee = np.asarray(s.ee_position)
            finite = np.all(np.isfinite(ee), axis=1)
            idx = np.flatnonzero(manipulation_mask(plan) & finite)
            if len(idx) >= 2:
                seg = np.stack([ee[idx[:-1]], ee[idx[1:]]], axis=1)[np.diff(idx) == 1]
                L.lines("line", seg, solid_colors(len(seg), P.NO_AVOIDANCE), thickness=0.02)
            hits, ends, named = [], [], {}  # named: obstacle -> (where to label it, the time spans)
            for st in (x for m in plan.manipulations for x in getattr(m, "collision_stretches", ())):
                t0, t1 = float(st["t_start"]), float(st["t_end"])
                inside = ee[(s.t > t0) & (s.t < t1) & finite]
                pts = np.vstack([np.reshape(st["T_L"], (1, 3)), inside, np.reshape(st["T_R"], (1, 3))])
                hits.append(segments_of(pts))
                ends += [st["T_L"], st["T_R"]]
                named.setdefault(str(st["obstacle"]), (pts[len(pts) // 2], []))[1].append(f"{t0:.2f}-{t1:.2f} s")
            for k, (name, (p, spans)) in enumerate(named.items()):  # one label per obstacle
                L.label(f"hit{k}", f"no avoidance: hits {name} (t {', '.join(spans)})",
                        position=tuple(float(x) for x in p + [0.0, 0.0, 0.12]))
            if hits:
                e = np.concatenate(hits)
                L.lines("stretches", e, solid_colors(len(e), P.COLLISION), thickness=0.05)
                L.points("stretch_ends", np.asarray(ends, float), P.COLLISION, point_size=0.05,
                         point_shape="circle")

    def draw_failure(self, failure, scene) -> None:
        """The offending point of a failed plan (the obstacle and task are highlighted by draw_scene)."""
        with self.layer("failure") as L:
            if failure is None:
                return
            point = failure.point
            if point is None and failure.task is not None and failure.task < len(scene.tasks):
                point = scene.tasks[failure.task].position
            if point is None and failure.obstacle is not None:
                try:
                    point = scene.obstacle(failure.obstacle).center
                except KeyError:
                    point = None
            if point is None:
                return
            p = tuple(float(x) for x in point)
            L.sphere("point", radius=0.08, color=_t(P.FAILURE), position=p, opacity=0.85, cast_shadow=False)
            L.label("label", f"failed: {failure.stage}", position=(p[0], p[1], p[2] + 0.15), anchor="bottom-center")

    # ------------------------------------------------------------------ robot
    def draw_violations(self, points) -> None:
        """A red marker and the check's name where each failed verifier check happened
        (``points``: ``(name, position, t)`` from ``plots.violation_points``)."""
        with self.layer("violations") as L:
            for k, (name, p, t) in enumerate(points):
                L.sphere(f"m{k}", radius=0.09, color=_t(P.FAILURE), position=tuple(float(x) for x in p))
                L.label(f"l{k}", f"{name} at t = {t:.2f} s", position=tuple(float(x) for x in p + [0, 0, 0.2]))

    def draw_robot(self, pose: RobotPose | None, dimmed: bool = False) -> None:
        """The robot at one instant (body and rotor disk move as one frame; the arm is redrawn)."""
        c = (lambda col: P.dim(col)) if dimmed else (lambda col: _u8(col))  # noqa: E731
        with self.layer("robot") as L:
            if pose is None:
                return
            L.frame("body", position=tuple(pose.position), wxyz=tuple(rotation_to_wxyz(pose.R)))
            arms = np.array([[[-0.17, -0.17, 0.0], [0.17, 0.17, 0.0]], [[-0.17, 0.17, 0.0], [0.17, -0.17, 0.0]]])
            L.box("body/hull", color=_t(c(P.BODY)), dimensions=(0.16, 0.16, 0.06), cast_shadow=False)
            L.lines("body/arms", arms, solid_colors(2, c(P.BODY)), thickness=0.02)
            v, f = disk_mesh(pose.rotor_radius, 0.04)
            L.mesh("body/disk", v, f, color=_t(c(P.ROTOR_DISK)), opacity=0.3 * (0.6 if dimmed else 1.0),
                   side="double", cast_shadow=False, receive_shadow=False)
            links = np.concatenate([pose.base_plate, pose.upper_links, pose.lower_links, pose.platform, pose.gripper])
            cols = np.concatenate([
                solid_colors(len(pose.base_plate), c(P.ARM_UPPER)), solid_colors(len(pose.upper_links), c(P.ARM_UPPER)),
                solid_colors(len(pose.lower_links), c(P.ARM_LOWER) if pose.ik_ok else c(P.FAILURE)),
                solid_colors(len(pose.platform), c(P.ARM_UPPER)),
                solid_colors(len(pose.gripper), c(P.GRIPPER_CLOSED if pose.phase == "gripping" else P.GRIPPER))])
            L.lines("links", links, cols, thickness=0.012)

    def draw_collision_model(self, model: CollisionModel | None, dimmed: bool = False) -> None:
        """The robot as the verifier checks it now (``robot.collision_model``): the translucent
        sphere of radius ``r_S`` about the base while flying; near a task the rotor disk (a cylinder
        ``r_S`` x ``rotor_thickness`` centred on the base, tilted with the flatness attitude) and the
        shape polyhedron. Crossing ``t_approach`` or ``t_depart`` swaps the nodes."""
        c = (lambda col: P.dim(col)) if dimmed else (lambda col: _u8(col))  # noqa: E731
        op = P.DIM_OPACITY if dimmed else 1.0
        with self.layer("collision_model") as L:
            if model is None:
                return
            centre = tuple(float(x) for x in model.center)
            if model.kind == "sphere":
                L.sphere("sphere", radius=float(model.radius), color=_t(c(P.SHAPE)), position=centre,
                         opacity=P.SPHERE_OPACITY * op, cast_shadow=False, receive_shadow=False)
                return
            v, f = cylinder_mesh(model.radius, model.thickness)
            L.mesh("disk", v, f, color=_t(c(P.SHAPE)), opacity=P.SHAPE_OPACITY * op, position=centre,
                   wxyz=tuple(float(x) for x in rotation_to_wxyz(model.R)), flat_shading=True, side="double",
                   cast_shadow=False, receive_shadow=False)
            L.mesh("polyhedron", model.shape_vertices, model.shape_faces, color=_t(c(P.SHAPE)),
                   opacity=P.SHAPE_OPACITY * op, flat_shading=True, side="double", cast_shadow=False,
                   receive_shadow=False)
