"""The scene's layers: the room (bounds, ground grid, axes triad), the obstacles (boxes and
meshes, outlined; the one a failure names in red), the tasks (object or target with its yaw
arrow), the start and end, and the labels. ``SceneLayers`` is a part of ``layers.LayerDrawer``;
every ``_draw_*`` replaces its layer's content (``retained.Batch``).

The obstacles, tasks, start and end take clicks (``SceneLayers.on_pick``), all but the selection,
whose gizmo sits inside it; ``Highlight`` outlines the selection (``palette.SELECTION``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from planner_core.frames import yaw_matrix
from planner_core.scene import MeshObstacle, Scene

from . import palette as P
from .editing import position_of, resolve, yaw_to_wxyz
from .geometry import box_edges, floor_grid, mesh_feature_edges, obstacle_box_edges
from .palette import rgb_tuple as _t
from .palette import solid_colors
from .retained import Batch
from .scene_labels import draw_labels, draw_triad
from .selection import TASK_PICK_RADIUS

GRID = (P.GRID_CELL, P.GRID_SECTION)  # the floor grid: every 0.5 m, every 1 m

if TYPE_CHECKING:
    import viser


PickCallback = Callable[[str, Any], None]
"""``(edit name, client)``: a click on a drawn item (``SceneLayers.on_pick``)."""


CLICK_LAYERS = ("obstacles", "tasks", "start_end")
"""The layers whose items take clicks."""


@dataclass
class _Clicks:
    """The clickable nodes by path: the item each stands for, its handle, the handles whose click
    callback is registered, and the selection (which takes none)."""

    names: dict[str, str] = field(default_factory=dict)
    handles: dict[str, Any] = field(default_factory=dict)
    bound: dict[str, Any] = field(default_factory=dict)
    selected: str | None = None


class SceneLayers:
    """The scene's ``draw_*`` methods of ``layers.LayerDrawer``. The obstacles, tasks, start and
    end are clickable: a click calls ``on_pick(edit name, client)``."""

    api: viser.SceneApi
    on_pick: PickCallback | None = None
    # (digest, scale) -> scaled vertices, faces, feature edges of a mesh obstacle
    _mesh_shapes: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]]

    def layer(self, key: str) -> Batch:
        raise NotImplementedError

    def draw_scene(
        self, scene: Scene, highlight_obstacle: str | None = None, highlight_task: int | None = None
    ) -> None:
        self._draw_room(scene)
        self._draw_obstacles(scene, highlight_obstacle)
        self._draw_tasks(scene, highlight_task)
        self._draw_start_end(scene)
        with self.layer("labels") as L:
            draw_labels(L, scene)

    def _clicks(self) -> _Clicks:
        c = self.__dict__.get("_click_state")
        if c is None:
            c = self.__dict__["_click_state"] = _Clicks()
        return c

    def _clickable(self, handle: Any, name: str) -> None:
        """A click on the node ``handle`` picks ``name`` (looked up at click time: a node kept
        across edits may stand for another item by then), unless ``name`` is the selection."""
        c = self._clicks()
        c.names[handle.name], c.handles[handle.name] = name, handle
        self._bind_click(c, handle.name)

    def set_selected(self, name: str | None) -> None:
        """The selection's own node takes no clicks, so that its gizmo (inside it, drawn over it)
        gets the mouse; the others take them. Called by the render thread with each gizmo sync."""
        c = self._clicks()
        c.selected = name
        nodes = getattr(self, "_nodes", {})
        alive = {
            n.handle.name: n.handle for key in CLICK_LAYERS for n in nodes.get(key, {}).values()
        }
        for path in list(c.handles):
            if alive.get(path) is not c.handles[path]:  # removed with its layer's batch
                for d in (c.names, c.handles, c.bound):
                    d.pop(path, None)
            else:
                self._bind_click(c, path)

    def _bind_click(self, c: _Clicks, path: str) -> None:
        h = c.handles[path]
        wanted, bound = c.names[path] != c.selected, path in c.bound and c.bound[path] is h
        if wanted and not bound:
            h.on_click(lambda event, path=path: self._clicked(path, event))
            c.bound[path] = h
        elif not wanted and bound:
            h.remove_click_callback("all")
            del c.bound[path]

    def _clicked(self, path: str, event: Any) -> None:
        name = self._clicks().names.get(path)
        if self.on_pick is not None and name is not None:
            self.on_pick(name, event.client)

    def _draw_room(self, scene: Scene) -> None:
        lo, hi = np.array(scene.bounds.min), np.array(scene.bounds.max)
        with self.layer("room") as L:
            e = box_edges(lo, hi)
            L.lines("edges", e, solid_colors(len(e), P.ROOM_EDGES), thickness=0.012)
            # lines, not viser's grid: its shader covers the floor's pixels in every frame, about
            # 100 ms of a software-WebGL frame at 1280 x 800
            for name, segs, color in zip(("grid", "grid_sections"), floor_grid(lo, hi), GRID):
                if len(segs):
                    L.lines(
                        name,
                        segs + [0.0, 0.0, 1e-3],
                        solid_colors(len(segs), color),
                        thickness=1.0,
                        thickness_units="screen",
                    )
            draw_triad(L, lo)

    def _draw_obstacles(self, scene: Scene, highlight: str | None) -> None:
        with self.layer("obstacles") as L:
            for i, o in enumerate(scene.obstacles):
                key = f"o{i}"
                bad = o.name == highlight
                color = P.FAILURE if bad else P.OBSTACLE.get(o.kind, P.OBSTACLE["obstacle"])
                opacity = 0.55 if (o.kind == "screen" and not bad) else None
                # box edges are drawn in the world, a mesh's in its frame (said every time: the
                # node may have been a mesh's)
                pose: dict[str, Any] = {"position": (0.0, 0.0, 0.0), "wxyz": (1.0, 0.0, 0.0, 0.0)}
                if isinstance(o, MeshObstacle):
                    e, pose = self._draw_mesh_obstacle(L, key, o, color, opacity)
                else:
                    h = L.box(
                        key,
                        color=_t(color),
                        dimensions=tuple(float(x) for x in o.size),
                        position=tuple(o.center),
                        wxyz=yaw_to_wxyz(o.yaw),
                        opacity=opacity,
                        cast_shadow=False,
                        receive_shadow=False,
                    )
                    e = obstacle_box_edges(o)
                    self._clickable(h, o.name)
                L.lines(
                    key + "_edges",
                    e,
                    solid_colors(len(e), P.FAILURE if bad else P.dim(color, -0.35)),
                    thickness=0.02 if bad else 0.006,
                    **pose,
                )

    def _draw_mesh_obstacle(
        self, L: Batch, key: str, o: MeshObstacle, color, opacity: float | None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """The mesh itself, in its own frame placed at ``position`` and turned by ``yaw`` (a drag
        sends only the new pose); returns its feature edges [m, its frame] to outline it, and that
        pose."""
        assert o.geometry is not None  # a validated scene has read every mesh
        ck = (o.geometry.digest, tuple(o.scale3))
        if ck not in self._mesh_shapes:  # scaled vertices, faces and edges, once per mesh
            v = o.geometry.vertices * o.scale3
            self._mesh_shapes[ck] = (v, o.geometry.faces, mesh_feature_edges(v, o.geometry.faces))
        v, f, edges = self._mesh_shapes[ck]
        pose = {"position": tuple(o.position), "wxyz": yaw_to_wxyz(o.yaw)}
        h = L.mesh(
            key,
            v,
            f,
            color=_t(color),
            opacity=opacity,
            flat_shading=True,
            side="double",  # an open (surface-only) mesh is seen from both sides
            cast_shadow=False,
            receive_shadow=False,
            **pose,
        )
        self._clickable(h, o.name)
        return edges, pose

    def _draw_tasks(self, scene: Scene, highlight: int | None) -> None:
        with self.layer("tasks") as L:
            for i, t in enumerate(scene.tasks):
                key = f"task{i}"
                p = np.array(t.position, float)
                if t.kind == "pick":
                    h = L.box(
                        key + "_pick",
                        color=_t(P.OBJECT),
                        dimensions=(0.1, 0.06, 0.06),
                        position=tuple(p),
                        wxyz=yaw_to_wxyz(t.yaw),
                        cast_shadow=False,
                    )
                else:
                    h = L.box(
                        key + "_place",
                        color=_t(P.TARGET),
                        dimensions=(0.16, 0.12, 0.012),
                        position=tuple(p - [0, 0, 0.03]),
                        wxyz=yaw_to_wxyz(t.yaw),
                        opacity=0.8,
                        cast_shadow=False,
                    )
                self._clickable(h, f"task-{i}")
                d = np.array([math.cos(t.yaw), math.sin(t.yaw), 0.0])
                tip = p + 0.3 * d
                side = np.array([-d[1], d[0], 0.0])
                arrow = np.array(
                    [
                        [p, tip],
                        [tip, tip - 0.07 * d + 0.04 * side],
                        [tip, tip - 0.07 * d - 0.04 * side],
                    ]
                )
                L.lines(key + "_yaw", arrow, solid_colors(3, P.YAW_ARROW), thickness=0.012)
                if highlight == i:
                    L.sphere(
                        key + "_bad",
                        radius=0.14,
                        color=_t(P.FAILURE),
                        position=tuple(p),
                        wireframe=True,
                    )

    def _draw_start_end(self, scene: Scene) -> None:
        with self.layer("start_end") as L:
            h = L.sphere(
                "start",
                radius=0.07,
                color=_t(P.START),
                position=tuple(scene.start),
                cast_shadow=False,
            )
            self._clickable(h, "start")
            h = L.sphere(
                "end", radius=0.09, color=_t(P.END), wireframe=True, position=tuple(scene.end)
            )
            self._clickable(h, "end")


class Highlight:
    """The selection's outline (``palette.SELECTION``) under ``root``: the box of a selected
    obstacle grown by ``GROW`` [m], a cube about a selected task, start or end. ``draw`` is the
    gizmos' ``on_sync`` (the render thread); it tells ``layers`` the selection too
    (``SceneLayers.set_selected``)."""

    GROW = 0.03

    def __init__(
        self, api: viser.SceneApi, root: str = "/gizmos/selection", layers: Any | None = None
    ):
        self.api, self.root, self.layers = api, root, layers
        self._nodes: dict[str, dict] = {"selection": {}}
        api.add_frame(root, show_axes=False)

    def node_names(self) -> list[str]:
        return sorted(self._nodes["selection"])

    def draw(self, scene: Scene, name: str | None) -> None:
        if self.layers is not None:
            self.layers.set_selected(name)
        with Batch(self.api, self._nodes, "selection", self.root) as L:
            if name is None:
                return
            edges = selection_edges(scene, name, self.GROW)
            L.lines("outline", edges, solid_colors(len(edges), P.SELECTION), thickness=0.025)


def selection_edges(scene: Scene, name: str, grow: float) -> np.ndarray:
    """The outline's edges (12, 2, 3) [m] of the item ``name`` of ``scene``."""
    t = resolve(scene, name)
    if t.kind == "obstacle":
        assert t.index is not None  # an obstacle has one
        o = scene.obstacles[t.index]
        h = 0.5 * np.asarray(o.size, float) + grow
        return box_edges(-h, h) @ yaw_matrix(o.yaw).T + np.asarray(o.center, float)
    h = np.full(3, TASK_PICK_RADIUS)
    p = position_of(scene, name)
    return box_edges(p - h, p + h)
