"""Drawing: scenes, plans and the robot into named viser subtrees, one subtree per layer.

Every ``draw_*`` method of ``LayerDrawer`` is a function of its arguments only: it replaces the
whole content of its layer (nodes it drew before and does not draw now are removed). Visibility
is a property of the layer's root frame, so a toggle never redraws. The caller (the studio's
render thread) wraps the calls in ``server.atomic()`` and flushes once.

Node names (the layers' roots):

- ``/scene/room`` (with the axes triad at its corner), ``/scene/obstacles``, ``/scene/tasks``,
  ``/scene/start_end``, ``/scene/labels`` (the names of obstacles, tasks, start and end)
- ``/plan/path``, ``/plan/corridor`` (its cells' edges), ``/plan/corridor_faces``,
  ``/plan/manipulation``, ``/plan/approach`` (hover and depart points, the ways in and out),
  ``/plan/approach_tubes``, ``/plan/base``, ``/plan/ee``,
  ``/plan/collision``, ``/plan/no_avoidance``, ``/plan/ghost`` (the plan drawn before, faint),
  ``/plan/failure``
- ``/robot/vehicle`` (body, rotor disk, arm, gripper), ``/robot/collision_model`` (the verifier's
  model now: the flying sphere, or the rotor disk and the shape polyhedron near a task)

Defaults: ``DEFAULT_TOGGLES``, and per scene ``default_toggles(scene)`` (the no-avoidance
comparison is on when the scene's description mentions ``--no-avoidance``).

The failure, the violations and the robot are drawn here; the scene's layers in
``scene_layers.py`` (``SceneLayers``), the plan's in ``plan_layers.py`` (``PlanLayers``); nodes
are kept and updated in place by ``retained.py``. The pure geometry (box edges, disk and cylinder
meshes, arrows) is in ``geometry.py``; colours in ``palette.py``.

Line segments always carry per-vertex colours (N, 2, 3) uint8 (a node that switches between one
colour and per-vertex colours draws grey in viser 1.1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from planner_core.errors import Failure
from planner_core.plan import Plan
from planner_core.scene import Scene

from . import palette as P
from .geometry import cylinder_mesh, disk_mesh
from .palette import rgb_tuple as _t
from .palette import shade, solid_colors
from .plan_layers import PlanLayers
from .retained import Batch, MeshCache, _Node
from .robot import CollisionModel, RobotPose, rotation_to_wxyz
from .scene_layers import SceneLayers

if TYPE_CHECKING:
    import viser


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
    LayerSpec(
        "corridor_faces",
        "Corridor faces (translucent; slow without a GPU)",
        "/plan/corridor_faces",
        default=False,
    ),
    LayerSpec("manipulation", "Manipulation polyhedra", "/plan/manipulation"),
    LayerSpec("approach", "Approach: hover points and directions", "/plan/approach"),
    LayerSpec(
        "approach_tubes", "Approach tubes (straight ways in and out)", "/plan/approach_tubes"
    ),
    LayerSpec("base", "Base trajectory", "/plan/base"),
    LayerSpec("ee", "End-effector trajectory", "/plan/ee"),
    LayerSpec("collision_model", "Collision model (now)", "/robot/collision_model"),
    LayerSpec("collision", "Collision stretches and mirror points", "/plan/collision"),
    LayerSpec("no_avoidance", "No-avoidance trajectory", "/plan/no_avoidance", default=False),
    LayerSpec("ghost", "Previous plan (ghost)", "/plan/ghost"),
    LayerSpec("robot", "Robot (body, rotor disk, arm, gripper)", "/robot/vehicle"),
    LayerSpec("violations", "Verifier violations (red markers)", "/plan/violations"),
)
LAYER_KEYS = tuple(s.key for s in LAYERS)
LABELS = LayerSpec("labels", "Labels", "/scene/labels")
"""The names of the obstacles, tasks, start and end in the 3D view: a layer of its own, toggled
like the others but kept out of ``LAYERS`` (the drawing layers of a plan)."""
DEFAULT_TOGGLES = {s.key: s.default for s in LAYERS}
FAILURE_ROOT = "/plan/failure"
NO_AVOIDANCE_HINT = "--no-avoidance"
"""A scene whose description mentions this shows the no-avoidance comparison by default."""


def default_toggles(scene: Scene) -> dict[str, bool]:
    """The layers shown by default for ``scene``: ``DEFAULT_TOGGLES``, with the no-avoidance
    comparison on when the scene's description mentions ``--no-avoidance`` (the scene invites the
    reader to compare, e.g. the paper's example 1)."""
    out = dict(DEFAULT_TOGGLES)
    if NO_AVOIDANCE_HINT in (getattr(scene, "description", "") or ""):
        out["no_avoidance"] = True
    return out


class LayerDrawer(SceneLayers, PlanLayers):
    """Retained drawing into ``scene_api`` (``server.scene``); see the module docstring."""

    def __init__(self, scene_api: viser.SceneApi) -> None:
        self.api = scene_api
        self.roots: dict[str, Any] = {}
        self._nodes: dict[str, dict[str, _Node]] = {}
        self._meshes = MeshCache()
        # (digest, scale) -> scaled vertices, faces, feature edges of a mesh obstacle
        self._mesh_shapes: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        for top in ("/scene", "/plan", "/robot"):
            self.api.add_frame(top, show_axes=False)
        for spec in LAYERS + (LABELS,):
            self.roots[spec.key] = self.api.add_frame(
                spec.root, show_axes=False, visible=spec.default
            )
            self._nodes[spec.key] = {}
        self.roots["failure"] = self.api.add_frame(FAILURE_ROOT, show_axes=False)
        self._nodes["failure"] = {}
        self.plan_listeners: list[Callable[[Plan | None], None]] = []
        """Called with each plan drawn (None when cleared), e.g. the legend's speed bars."""

    # ------------------------------------------------------------------ plumbing
    def set_visible(self, key: str, visible: bool) -> None:
        self.roots[key].visible = bool(visible)

    def _root_path(self, key: str) -> str:
        return (
            FAILURE_ROOT
            if key == "failure"
            else next(s.root for s in LAYERS + (LABELS,) if s.key == key)
        )

    def layer(self, key: str) -> Batch:
        return Batch(self.api, self._nodes, key, self._root_path(key))

    def node_names(self, key: str) -> list[str]:
        return sorted(self._nodes[key])

    def handle(self, key: str, name: str) -> Any:
        n = self._nodes[key].get(name)
        return n.handle if n is not None else None

    # ------------------------------------------------------------------ plan
    def draw_plan(self, plan: Plan, dimmed: bool = False, speed_as_color: bool = True) -> None:
        """``PlanLayers.draw_plan``, then the plan listeners."""
        super().draw_plan(plan, dimmed, speed_as_color)
        for fn in self.plan_listeners:
            fn(plan)

    def clear_plan(self) -> None:
        super().clear_plan()
        for fn in self.plan_listeners:
            fn(None)

    def draw_failure(self, failure: Failure | None, scene: Scene) -> None:
        """The offending point of a failed plan (the obstacle and task are highlighted by
        draw_scene)."""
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
            L.sphere(
                "point",
                radius=0.08,
                color=_t(P.FAILURE),
                position=p,
                opacity=0.85,
                cast_shadow=False,
            )
            L.label(
                "label",
                f"failed: {failure.stage}",
                position=(p[0], p[1], p[2] + 0.15),
                anchor="bottom-center",
            )

    # ------------------------------------------------------------------ robot
    def draw_violations(self, points) -> None:
        """A red marker and the check's name where each failed verifier check happened
        (``points``: ``(name, position, t)`` from ``plots.violation_points``)."""
        with self.layer("violations") as L:
            for k, (name, p, t) in enumerate(points):
                L.sphere(
                    f"m{k}", radius=0.09, color=_t(P.FAILURE), position=tuple(float(x) for x in p)
                )
                L.label(
                    f"l{k}",
                    f"{name} at t = {t:.2f} s",
                    position=tuple(float(x) for x in p + [0, 0, 0.2]),
                )

    def draw_robot(self, pose: RobotPose | None, dimmed: bool = False) -> None:
        """The robot at one instant (body and rotor disk move as one frame; the arm is redrawn)."""
        c = shade(dimmed)
        with self.layer("robot") as L:
            if pose is None:
                return
            L.frame("body", position=tuple(pose.position), wxyz=tuple(rotation_to_wxyz(pose.R)))
            arms = np.array(
                [[[-0.17, -0.17, 0.0], [0.17, 0.17, 0.0]], [[-0.17, 0.17, 0.0], [0.17, -0.17, 0.0]]]
            )
            L.box(
                "body/hull", color=_t(c(P.BODY)), dimensions=(0.16, 0.16, 0.06), cast_shadow=False
            )
            L.lines("body/arms", arms, solid_colors(2, c(P.BODY)), thickness=0.02)
            v, f = disk_mesh(pose.rotor_radius, 0.04)
            L.mesh(
                "body/disk",
                v,
                f,
                color=_t(c(P.ROTOR_DISK)),
                opacity=0.3 * (0.6 if dimmed else 1.0),
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
            links = np.concatenate(
                [pose.base_plate, pose.upper_links, pose.lower_links, pose.platform, pose.gripper]
            )
            cols = np.concatenate(
                [
                    solid_colors(len(pose.base_plate), c(P.ARM_UPPER)),
                    solid_colors(len(pose.upper_links), c(P.ARM_UPPER)),
                    solid_colors(
                        len(pose.lower_links), c(P.ARM_LOWER) if pose.ik_ok else c(P.FAILURE)
                    ),
                    solid_colors(len(pose.platform), c(P.ARM_UPPER)),
                    solid_colors(
                        len(pose.gripper),
                        c(P.GRIPPER_CLOSED if pose.phase == "gripping" else P.GRIPPER),
                    ),
                ]
            )
            L.lines("links", links, cols, thickness=0.012)

    def draw_collision_model(self, model: CollisionModel | None, dimmed: bool = False) -> None:
        """The robot as the verifier checks it now (``robot.collision_model``): the translucent
        sphere of radius ``r_S`` about the base while flying; near a task the rotor disk (a
        cylinder ``r_S`` x ``rotor_thickness`` centred on the base, tilted with the flatness
        attitude) and the shape polyhedron. Crossing ``t_approach`` or ``t_depart`` swaps the
        nodes."""
        c = shade(dimmed)
        op = P.DIM_OPACITY if dimmed else 1.0
        with self.layer("collision_model") as L:
            if model is None:
                return
            centre = tuple(float(x) for x in model.center)
            if model.kind == "sphere":
                L.sphere(
                    "sphere",
                    radius=float(model.radius),
                    color=_t(c(P.SHAPE)),
                    position=centre,
                    opacity=P.SPHERE_OPACITY * op,
                    cast_shadow=False,
                    receive_shadow=False,
                )
                return
            v, f = cylinder_mesh(model.radius, model.thickness)
            L.mesh(
                "disk",
                v,
                f,
                color=_t(c(P.SHAPE)),
                opacity=P.SHAPE_OPACITY * op,
                position=centre,
                wxyz=tuple(float(x) for x in rotation_to_wxyz(model.R)),
                flat_shading=True,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
            assert model.shape_vertices is not None and model.shape_faces is not None  # "shape"
            L.mesh(
                "polyhedron",
                model.shape_vertices,
                model.shape_faces,
                color=_t(c(P.SHAPE)),
                opacity=P.SHAPE_OPACITY * op,
                flat_shading=True,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )
