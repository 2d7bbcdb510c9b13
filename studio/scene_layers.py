"""The scene's layers: the room (bounds, ground grid, axes triad), the obstacles (boxes and
meshes, outlined; the one a failure names in red), the tasks (object or target with its yaw
arrow), the start and end, and the labels. ``SceneLayers`` is a part of ``layers.LayerDrawer``;
every ``_draw_*`` replaces its layer's content (``retained.Batch``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from planner_core.scene import MeshObstacle, Scene

from . import palette as P
from .editing import yaw_to_wxyz
from .geometry import box_edges, mesh_feature_edges, obstacle_box_edges
from .palette import rgb_tuple as _t
from .palette import solid_colors
from .retained import Batch
from .scene_labels import draw_labels, draw_triad

if TYPE_CHECKING:
    import viser


class SceneLayers:
    """The scene's ``draw_*`` methods of ``layers.LayerDrawer``."""

    api: viser.SceneApi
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

    def _draw_room(self, scene: Scene) -> None:
        lo, hi = np.array(scene.bounds.min), np.array(scene.bounds.max)
        with self.layer("room") as L:
            e = box_edges(lo, hi)
            L.lines("edges", e, solid_colors(len(e), P.ROOM_EDGES), thickness=0.012)
            key = (tuple(lo), tuple(hi))
            L.raw(
                f"grid_{abs(hash(key))}",
                "grid",
                lambda path: self.api.add_grid(
                    path,
                    width=float(hi[0] - lo[0]),
                    height=float(hi[1] - lo[1]),
                    plane="xy",
                    cell_size=0.5,
                    section_size=1.0,
                    cell_color=_t(P.GRID_CELL),
                    section_color=_t(P.GRID_SECTION),
                    shadow_opacity=0.0,
                    position=((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2] + 1e-3),
                ),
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
                    L.box(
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
        L.mesh(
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
        return edges, pose

    def _draw_tasks(self, scene: Scene, highlight: int | None) -> None:
        with self.layer("tasks") as L:
            for i, t in enumerate(scene.tasks):
                key = f"task{i}"
                p = np.array(t.position, float)
                if t.kind == "pick":
                    L.box(
                        key + "_pick",
                        color=_t(P.OBJECT),
                        dimensions=(0.1, 0.06, 0.06),
                        position=tuple(p),
                        wxyz=yaw_to_wxyz(t.yaw),
                        cast_shadow=False,
                    )
                else:
                    L.box(
                        key + "_place",
                        color=_t(P.TARGET),
                        dimensions=(0.16, 0.12, 0.012),
                        position=tuple(p - [0, 0, 0.03]),
                        wxyz=yaw_to_wxyz(t.yaw),
                        opacity=0.8,
                        cast_shadow=False,
                    )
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
            L.sphere(
                "start",
                radius=0.07,
                color=_t(P.START),
                position=tuple(scene.start),
                cast_shadow=False,
            )
            L.sphere("end", radius=0.09, color=_t(P.END), wireframe=True, position=tuple(scene.end))
