"""The scene: what a person edits and the planner reads (JSON, ``aerial-pnp/scene@1``).

World frame z-up, metres; yaw in degrees in the file (``yaw_deg``), radians in code (``.yaw``).
Loading never raises a traceback at the user: every problem becomes one ``SceneError`` naming
the file, the field path (``tasks[1].position``) and what is wrong. Every size that drives the
planner's memory or time is bounded (``limits.py``, docs/scene-format.md "Limits"), so that nothing
this module accepts can end in an internal error; yaws are normalised into (-180, 180].

An obstacle is a box (``Obstacle``) or a mesh file (``MeshObstacle``). A mesh is read while the
scene is validated (``meshes.read_mesh``), its reference resolved against the scene's mesh folder
(``mesh_dir``, by default the scene file's folder); its geometry travels with the scene (pickled
to the studio's planning process) and its ``digest`` is part of what ``model_dump_json`` says of
it. The planner's stages see ``Scene.planning_boxes()``: the boxes, and each mesh replaced by its
conservative cover of boxes (``meshes.cover``), each named after the mesh; ``obstacles`` stays the
user's list.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Annotated, Any, Final, Iterable, Literal, cast

import numpy as np
from numpy.typing import NDArray
from pydantic import (
    AfterValidator,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Discriminator,
    Field,
    PrivateAttr,
    Tag,
    ValidationError,
    ValidationInfo,
    WithJsonSchema,
    model_validator,
)
from pydantic.json_schema import SkipJsonSchema

from . import limits, meshes
from .errors import FieldProblem, SceneError
from .jsonfile import check_decoded, field_key, printable, read_json
from .limits import MAX_GRID_CELLS
from .output import atomic_write_text
from .params import Params

SCENE_FORMAT: Final = "aerial-pnp/scene@1"
__all__ = [
    "MAX_GRID_CELLS",
    "SCENE_FORMAT",
    "Scene",
    "Task",
    "Obstacle",
    "MeshObstacle",
    "Bounds",
    "atomic_write_text",
    "load_scene",
    "mesh_path",
    "parse_scene",
    "save_scene",
    "scene_json_schema",
    "scene_to_dict",
    "normalise_yaw_deg",
    "SceneError",  # re-exported: the verifier imports it from here (its import whitelist)
]


def normalise_yaw_deg(yaw: float) -> float:
    """``yaw`` [deg] as the same direction in (-180, 180] (exact: ``fmod`` loses nothing)."""
    r = math.fmod(yaw, 360.0)
    if r > 180.0:
        r -= 360.0
    elif r <= -180.0:
        r += 360.0
    return r + 0.0  # no -0.0 in the files


# Strict: a string where a number belongs is an error, not a silent conversion.
Coordinate = Annotated[
    float,
    Field(strict=True, allow_inf_nan=False, ge=-limits.MAX_COORDINATE, le=limits.MAX_COORDINATE),
]
Vec3 = tuple[Coordinate, Coordinate, Coordinate]
Edge = Annotated[float, Field(strict=True, gt=0.0, le=limits.MAX_SIZE, allow_inf_nan=False)]
YawDeg = Annotated[
    float,
    Field(strict=True, allow_inf_nan=False, ge=-limits.MAX_YAW_DEG, le=limits.MAX_YAW_DEG),
    AfterValidator(normalise_yaw_deg),
]
"""A yaw [deg] as people write it (at most ten turns), kept normalised into (-180, 180]."""
# Names and titles are printed on one line: no control characters (a newline would split a message).
Name = Annotated[
    str, Field(min_length=1, max_length=limits.MAX_NAME_CHARS, pattern=r"^[^\x00-\x1f\x7f]*$")
]
Title = Annotated[str, Field(max_length=limits.MAX_TITLE_CHARS, pattern=r"^[^\x00-\x1f\x7f]*$")]
PathText = Annotated[
    str, Field(min_length=1, max_length=limits.MAX_PATH_CHARS, pattern=r"^[^\x00-\x1f\x7f]*$")
]


def _scale(value: Any) -> float | tuple[float, float, float]:
    """A mesh's ``scale`` as given: one factor or three (per axis), each a number in
    (0, MAX_MESH_SCALE]."""
    many = isinstance(value, (list, tuple))
    items = list(value) if many else [value]
    ok = (not many or len(items) == 3) and all(
        isinstance(x, (int, float))
        and not isinstance(x, bool)
        and math.isfinite(x)
        and 0.0 < x <= limits.MAX_MESH_SCALE
        for x in items
    )
    if not ok:
        raise FieldProblem(
            "",
            f"must be a number or three numbers, each more than 0 and at most "
            f"{limits.MAX_MESH_SCALE:,.0f} (got {_shown(value)})",
        )
    return (float(items[0]), float(items[1]), float(items[2])) if many else float(value)


_FACTOR_SCHEMA = {"type": "number", "exclusiveMinimum": 0, "maximum": limits.MAX_MESH_SCALE}
Scale = Annotated[
    float | tuple[float, float, float],
    BeforeValidator(_scale),
    WithJsonSchema(
        {
            "anyOf": [
                _FACTOR_SCHEMA,
                {"type": "array", "items": _FACTOR_SCHEMA, "minItems": 3, "maxItems": 3},
            ]
        }
    ),
]
ObstacleKind = Literal["obstacle", "screen", "support"]


class _Model(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid")


class Bounds(_Model):
    """The room: an axis-aligned box [m]; the robot's centre stays inside it."""

    min: Vec3
    max: Vec3

    @model_validator(mode="after")
    def _ordered(self) -> "Bounds":
        for i, axis in enumerate("xyz"):
            if not self.min[i] < self.max[i]:
                raise FieldProblem(
                    f"max[{i}]", f"{axis}: max {self.max[i]} must exceed min {self.min[i]}"
                )
        return self

    def contains(self, p: tuple[float, float, float]) -> bool:
        return all(self.min[i] <= p[i] <= self.max[i] for i in range(3))


class Task(_Model):
    """A pick or a place: the end-effector reaches ``position`` [m] with the base at yaw ``yaw_deg``."""  # noqa: E501 (one line: the JSON Schema's description)

    kind: Literal["pick", "place"]
    position: Vec3
    yaw_deg: YawDeg = 0.0
    yaw_tolerance_deg: Annotated[
        float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=180.0)
    ] = 0.0
    """How far the base's yaw may differ from ``yaw_deg`` at this task [deg] (0: exactly; the
    base-helps step may turn the base within it when the arm alone cannot clear an obstacle)."""
    name: Name | None = None

    @property
    def yaw(self) -> float:
        """Task yaw psi_O [rad]."""
        return math.radians(self.yaw_deg)

    @property
    def yaw_tolerance(self) -> float:
        """Yaw tolerance [rad]."""
        return math.radians(self.yaw_tolerance_deg)


class Obstacle(_Model):
    """A box obstacle: ``center`` [m], full edge lengths ``size`` [m], rotated by ``yaw_deg`` about z."""  # noqa: E501 (one line: the JSON Schema's description)

    name: Name
    center: Vec3
    size: tuple[Edge, Edge, Edge]
    yaw_deg: YawDeg = 0.0
    kind: ObstacleKind = "obstacle"

    @property
    def yaw(self) -> float:
        return math.radians(self.yaw_deg)


class MeshObstacle(_Model):
    """A mesh obstacle: the file ``mesh`` (STL, OBJ, PLY, GLB; relative to the scene's mesh folder),
    its own frame placed at ``position`` [m] and turned by ``yaw_deg`` about z, scaled first by
    ``scale`` (one factor, or one per axis of the file's frame). ``solid``: the mesh is closed and
    its inside is an obstacle (the default; the file must be watertight); ``false``: only its
    surface is. ``digest``: SHA-256 of the geometry read (``meshes.geometry_digest``); given in a
    file, the mesh must still be that one. ``geometry`` is the mesh read (never written)."""

    model_config = ConfigDict(frozen=True, extra="forbid", arbitrary_types_allowed=True)

    name: Name
    mesh: PathText
    position: Vec3
    yaw_deg: YawDeg = 0.0
    scale: Scale = 1.0
    solid: Annotated[bool, Field(strict=True)] = True
    kind: ObstacleKind = "obstacle"
    digest: Annotated[str, Field(pattern=r"^[0-9a-f]{64}$")] | None = None
    geometry: SkipJsonSchema[meshes.MeshGeometry | None] = Field(
        default=None, exclude=True, repr=False
    )

    @model_validator(mode="after")
    def _extent(self) -> "MeshObstacle":
        if self.geometry is not None:
            reach = float(np.abs(self.geometry.vertices * self.scale3).max())
            if reach > limits.MAX_SIZE:
                raise FieldProblem(
                    "scale",
                    f"the scaled mesh reaches {reach:,.0f} m from its position, beyond the "
                    f"limit of {limits.MAX_SIZE:,.0f} m",
                )
        return self

    @property
    def yaw(self) -> float:
        return math.radians(self.yaw_deg)

    @property
    def scale3(self) -> NDArray[np.float64]:
        """The scale per axis of the file's frame (3,)."""
        return np.broadcast_to(np.asarray(self.scale, float), (3,)).copy()

    def _bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        if self.geometry is None:
            raise ValueError(
                f"mesh obstacle {self.name!r}: its mesh was not read "
                "(build scenes with parse_scene)"
            )
        V = self.geometry.vertices * self.scale3
        return V.min(axis=0), V.max(axis=0)

    @property
    def center(self) -> tuple[float, float, float]:
        """The centre [m] of the scaled mesh's bounding box in its own (yawed) frame: with ``size``
        and ``yaw``, the box that holds the mesh, for code that wants a box (a drawing)."""
        lo, hi = self._bounds()
        c = 0.5 * (lo + hi)
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        p = self.position
        return (p[0] + cy * c[0] - sy * c[1], p[1] + sy * c[0] + cy * c[1], p[2] + c[2])

    @property
    def size(self) -> tuple[float, float, float]:
        """The edges [m] of that bounding box (the mesh frame's axes, turned by ``yaw``)."""
        lo, hi = self._bounds()
        d = hi - lo
        return (float(d[0]), float(d[1]), float(d[2]))

    def world_vertices(self) -> NDArray[np.float64]:
        """(n, 3) [m]: the mesh's vertices in the world, ``position + R_z(yaw) (scale * v)``."""
        self._bounds()
        assert self.geometry is not None  # _bounds raised otherwise
        return meshes.world_vertices(self.geometry, self.position, self.yaw, self.scale3)


def _obstacle_tag(v: Any) -> str:
    """Which obstacle model a value is: a mesh when it names a ``mesh`` file."""
    if isinstance(v, dict):
        return _MESH_TAG if "mesh" in v else _BOX_TAG
    return _MESH_TAG if isinstance(v, MeshObstacle) else _BOX_TAG


_BOX_TAG, _MESH_TAG = "box-obstacle", "mesh-obstacle"
AnyObstacle = Annotated[
    Annotated[Obstacle, Tag(_BOX_TAG)] | Annotated[MeshObstacle, Tag(_MESH_TAG)],
    Discriminator(_obstacle_tag),
]


def _resolve(folder: str, ref: str) -> str:
    """The absolute, normalised path of the mesh reference ``ref`` in the mesh folder ``folder``."""
    return os.path.abspath(os.path.join(folder, os.path.expanduser(ref)))


def _mesh_folder(base_dir: str | os.PathLike[str], mesh_dir: str | None) -> str:
    """The absolute folder of a scene's relative mesh references: ``mesh_dir`` (relative to
    ``base_dir``, the scene file's folder), or ``base_dir`` itself when the scene gives none."""
    base = os.fspath(base_dir)
    return os.path.abspath(os.path.join(base, os.path.expanduser(mesh_dir)) if mesh_dir else base)


def mesh_path(ref: str, mesh_dir: str | None, base_dir: str | os.PathLike[str]) -> str:
    """The absolute path of a scene's mesh reference ``ref`` (``_mesh_folder``)."""
    return _resolve(_mesh_folder(base_dir, mesh_dir), ref)


def _read_meshes(data: dict[str, Any], base_dir: str) -> dict[str, Any]:
    """``data`` with every mesh obstacle's ``geometry`` and ``digest`` (read, checked) and the
    absolute ``mesh_dir`` (when a reference is relative, or ``mesh_dir`` was given). What is not of
    the right type is left alone: the fields' own validation names it."""
    obstacles = data.get("obstacles")
    given = data.get("mesh_dir")
    if not isinstance(obstacles, (list, tuple)) or not (given is None or isinstance(given, str)):
        return data
    folder = _mesh_folder(base_dir, given)
    out, relative = [], False
    for i, o in enumerate(obstacles):
        raw = (
            o.model_dump(exclude={"geometry"}, exclude_unset=True)
            if isinstance(o, MeshObstacle)
            else o
        )
        ref = raw.get("mesh") if isinstance(raw, dict) else None
        if isinstance(o, MeshObstacle) and o.geometry is not None:
            relative |= not os.path.isabs(os.path.expanduser(o.mesh))
        elif isinstance(ref, str) and 0 < len(ref) <= limits.MAX_PATH_CHARS and ref.isprintable():
            relative |= not os.path.isabs(os.path.expanduser(ref))
            o = {**raw, **_read_one(i, raw, folder)}
        out.append(o)
    d = {**data, "obstacles": out}
    if relative or given:
        d["mesh_dir"] = folder
    return d


def _read_one(i: int, o: dict[str, Any], folder: str) -> dict[str, Any]:
    """The ``geometry`` and ``digest`` of obstacle ``i`` (a dict with a ``mesh`` string)."""
    path = _resolve(folder, o["mesh"])
    try:
        g = meshes.read_mesh(path)
    except meshes.MeshError as e:
        raise FieldProblem(f"obstacles[{i}].mesh", f"{path}: {e.problem}") from None
    if o.get("solid", True) is True and not g.closed:
        raise FieldProblem(
            f"obstacles[{i}].mesh",
            f"{path}: {meshes.closed_problem(g)}; a solid obstacle needs an "
            'inside: close the mesh, or give "solid": false to make only its surface an obstacle',
        )
    if "digest" in o and o["digest"] != g.digest:
        raise FieldProblem(
            f"obstacles[{i}].digest",
            f"{path} holds another mesh than the digest {_shown(o['digest'])} "
            f"(it is {g.digest[:16]}...): the file changed since this scene or plan was written",
        )
    return {"geometry": g, "digest": g.digest}


class Scene(_Model):
    """A whole planning problem. ``end`` defaults to ``start``; ``params`` overrides ``Params`` fields."""  # noqa: E501 (one line: the JSON Schema's description)

    format: Literal["aerial-pnp/scene@1"] = SCENE_FORMAT
    title: Title = ""
    description: Annotated[str, Field(max_length=limits.MAX_DESCRIPTION_CHARS)] = ""
    bounds: Bounds
    resolution: Annotated[
        float, Field(strict=True, ge=limits.MIN_RESOLUTION, le=1.0, allow_inf_nan=False)
    ] = 0.1
    start: Vec3
    end: Vec3
    tasks: Annotated[tuple[Task, ...], Field(max_length=limits.MAX_TASKS)] = ()
    obstacles: Annotated[tuple[AnyObstacle, ...], Field(max_length=limits.MAX_OBSTACLES)] = ()
    mesh_dir: PathText | None = None
    """The folder [absolute once loaded] that relative mesh references are resolved against: given
    in a file, relative to the file's folder; by default the file's folder itself."""
    params: dict[str, Any] = Field(default_factory=dict)
    _boxes: tuple[tuple[Obstacle | MeshObstacle, ...], float, tuple[Obstacle, ...]] | None = (
        PrivateAttr(default=None)
    )
    """(obstacles, resolution, planning boxes): kept with what they were made of, so that a
    ``model_copy(update=...)`` with other obstacles makes its own."""

    @model_validator(mode="before")
    @classmethod
    def _default_end(cls, data: Any, info: ValidationInfo) -> Any:
        if isinstance(data, dict) and data.get("end") is None and "start" in data:
            data = {**data, "end": data["start"]}
        if isinstance(data, dict):
            base = (info.context or {}).get("base_dir") or os.getcwd()
            data = _read_meshes(data, os.fspath(base))
        return data

    @model_validator(mode="after")
    def _semantics(self) -> "Scene":
        b = self.bounds
        for loc, p in (
            [("start", self.start), ("end", self.end)]
            + [(f"tasks[{i}].position", t.position) for i, t in enumerate(self.tasks)]
            + [
                (f"obstacles[{i}].position", o.position)
                if isinstance(o, MeshObstacle)
                else (f"obstacles[{i}].center", o.center)
                for i, o in enumerate(self.obstacles)
            ]
        ):
            if not b.contains(p):
                raise FieldProblem(
                    loc, f"{_fmt(p)} is outside bounds {_fmt(b.min)} .. {_fmt(b.max)}"
                )
        cells = self.grid_cells()
        if cells > MAX_GRID_CELLS:
            raise FieldProblem(
                "resolution",
                f"a grid of {cells:,} cells at {self.resolution} m exceeds the cap of "
                f"{MAX_GRID_CELLS:,}; "
                "use a coarser resolution or smaller bounds",
            )
        seen: dict[str, int] = {}
        for i, o in enumerate(self.obstacles):
            if o.name in seen:
                raise FieldProblem(
                    f"obstacles[{i}].name",
                    f"duplicate name {o.name!r} (also obstacles[{seen[o.name]}])",
                )
            seen[o.name] = i
        self._affordable()
        return self

    def _cover(self) -> tuple[Obstacle, ...]:
        """Every box obstacle, and each mesh obstacle's cover boxes in its place (named after it,
        turned by its yaw), within the mesh limits (docs/scene-format.md, "Limits")."""
        if not any(isinstance(o, MeshObstacle) for o in self.obstacles):
            return cast("tuple[Obstacle, ...]", self.obstacles)  # no mesh: boxes only
        budget = _CoverBudget(self.resolution)
        out: list[Obstacle] = []
        for i, o in enumerate(self.obstacles):
            if not isinstance(o, MeshObstacle):
                out.append(o)
                continue
            if o.geometry is None:
                raise FieldProblem(
                    f"obstacles[{i}].mesh", "the mesh was not read (a scene is made by parse_scene)"
                )
            budget.charge(i, o.geometry, o.scale3)
            out += _placed_cover(i, o, o.geometry, self.resolution, len(out))
        return tuple(out)

    def planning_boxes(self) -> tuple[Obstacle, ...]:
        """The boxes the planner's stages see: ``obstacles`` with each mesh obstacle replaced by
        its conservative cover of boxes (``meshes.cover``; named after the mesh, so that every
        message names it). ``obstacles`` itself when the scene has no mesh."""
        kept = self._boxes
        if kept is None or kept[0] is not self.obstacles or kept[1] != self.resolution:
            kept = self._boxes = (self.obstacles, self.resolution, self._cover())
        return kept[2]

    def _affordable(self) -> None:
        """What the planner's memory and time grow with, beyond the per-field limits: the covers of
        the meshes, the points on the boxes' faces and the plan's length (docs/scene-format.md,
        "Limits")."""
        boxes = self.planning_boxes()
        _check_surface_points(self, boxes)
        try:
            params = Params(**self.params)
        except ValidationError as e:
            loc, problem = _first_error(e)
            raise FieldProblem(f"params.{loc}" if loc else "params", problem) from None
        except TypeError as e:  # params that is not a mapping of names
            raise FieldProblem("params", str(e)) from None
        _check_duration(self, params, len(boxes))

    def grid_cells(self) -> int:
        n = [
            max(1.0, math.ceil((self.bounds.max[i] - self.bounds.min[i]) / self.resolution - 1e-9))
            for i in range(3)
        ]
        return math.prod(int(k) for k in n)

    def planner_params(self, base: Params | None = None) -> Params:
        """The scene's parameter overrides applied on ``base`` (default: the paper's values)."""
        base = base or Params()
        if not self.params:
            return base
        # Validate the merged whole: model_copy(update=...) would let unconverted values through.
        return Params.model_validate({**base.model_dump(), **self.params})

    def obstacle(self, name: str) -> Obstacle | MeshObstacle:
        for o in self.obstacles:
            if o.name == name:
                return o
        raise KeyError(name)


@dataclass
class _CoverBudget:
    """What the mesh obstacles seen so far take of the mesh limits at ``resolution`` [m]: their
    triangles, and the triangle-cell tests of the covers made (one per mesh and scale: a cover
    already made is kept by ``meshes.cover`` and costs nothing again)."""

    resolution: float
    faces: int = 0
    tests: int = 0
    seen: set[tuple[str, tuple[float, ...]]] = field(default_factory=set)

    def charge(self, i: int, geometry: meshes.MeshGeometry, scale: NDArray[np.float64]) -> None:
        """Add obstacle ``i``'s mesh; a ``FieldProblem`` at ``obstacles[i].mesh`` past a limit."""
        h = self.resolution
        self.faces += len(geometry.faces)
        if self.faces > limits.MAX_SCENE_MESH_FACES:
            raise FieldProblem(
                f"obstacles[{i}].mesh",
                f"the mesh obstacles have {self.faces:,} triangles together, "
                f"beyond the limit of {limits.MAX_SCENE_MESH_FACES:,}",
            )
        _, n = meshes.lattice(geometry, scale, h)
        cells = int(np.prod(n))
        if cells > MAX_GRID_CELLS:
            raise FieldProblem(
                f"obstacles[{i}].mesh",
                f"covering the mesh at {h:g} m takes a lattice of {cells:,} cells, beyond the cap "
                f"of {MAX_GRID_CELLS:,}; use a coarser resolution or a smaller scale",
            )
        key = (geometry.digest, tuple(scale))
        if key in self.seen:
            return
        self.seen.add(key)
        self.tests += meshes.cover_tests(geometry, scale, h)
        if self.tests > limits.MAX_COVER_TESTS:
            raise FieldProblem(
                f"obstacles[{i}].mesh",
                f"covering the meshes at {h:g} m takes {self.tests:,} triangle-cell tests, "
                f"beyond the limit of {limits.MAX_COVER_TESTS:,}; use a coarser resolution or "
                "simpler meshes",
            )


def _placed_cover(
    i: int, o: MeshObstacle, geometry: meshes.MeshGeometry, resolution: float, before: int
) -> list[Obstacle]:
    """Mesh obstacle ``i``'s cover boxes in the world: turned by its yaw about z, moved to its
    position, named after it; a ``FieldProblem`` if with the ``before`` boxes already made they
    pass ``MAX_COVER_BOXES`` (one cap: the cover is kept)."""
    c = meshes.cover(geometry, o.scale3, resolution, o.solid)
    if len(c.centers) > limits.MAX_COVER_BOXES - before:
        raise FieldProblem(
            f"obstacles[{i}].mesh",
            f"the obstacles and the boxes that cover the meshes at {resolution:g} m are more "
            f"than {limits.MAX_COVER_BOXES:,}; use a coarser resolution or simpler meshes",
        )
    cy, sy = math.cos(o.yaw), math.sin(o.yaw)
    p = np.asarray(o.position, float)
    world = p + np.stack(
        [
            cy * c.centers[:, 0] - sy * c.centers[:, 1],
            sy * c.centers[:, 0] + cy * c.centers[:, 1],
            c.centers[:, 2],
        ],
        axis=1,
    )
    # Built without validation: the numbers are the cover's, the limits were checked before.
    return [
        Obstacle.model_construct(
            name=o.name,
            center=(float(w[0]), float(w[1]), float(w[2])),
            size=(float(e[0]), float(e[1]), float(e[2])),
            yaw_deg=o.yaw_deg,
            kind=o.kind,
        )
        for w, e in zip(world, c.sizes)
    ]


def _check_surface_points(scene: Scene, boxes: tuple[Obstacle, ...]) -> None:
    """The corridor points on the faces of the planning ``boxes`` (as ``grid.surface_points`` lays
    them, ``CORRIDOR_POINT_SPACING`` cells apart) within ``MAX_SURFACE_POINTS``; the
    ``FieldProblem`` names the obstacle with the most."""
    points, worst = 0, (0, -1)
    spacing = limits.CORRIDOR_POINT_SPACING * scene.resolution
    index = _obstacle_index(scene.obstacles, boxes)
    for i, o in enumerate(boxes):
        n = [max(2, math.ceil(s / spacing) + 1) for s in o.size]
        k = 2 * (n[0] * n[1] + n[1] * n[2] + n[0] * n[2])
        points += k
        worst = max(worst, (k, index[i]))
    if points > limits.MAX_SURFACE_POINTS:
        k, i = worst
        raise FieldProblem(
            f"obstacles[{i}].size"
            if isinstance(scene.obstacles[i], Obstacle)
            else f"obstacles[{i}].mesh",
            f"the obstacles' faces make {points:,} corridor points at resolution "
            f"{scene.resolution:g} m ({k:,} of them on this box), beyond the limit of "
            f"{limits.MAX_SURFACE_POINTS:,}; use smaller boxes (only what lies in the room "
            "matters) or a coarser resolution",
        )


def _check_duration(scene: Scene, params: Params, n_boxes: int) -> None:
    """A lower bound of the plan's duration [s] within ``MAX_PLAN_DURATION`` and
    ``MAX_PLAN_SAMPLES``, and its samples against the ``n_boxes`` planning boxes within
    ``MAX_SAMPLE_OBSTACLE_PAIRS``. The bound: the straight tour at ``base_v_max`` (less
    ``MAX_GRASP_DISTANCE`` at each end at an object) and each task's grip, reach and retract."""
    stops = [scene.start] + [t.position for t in scene.tasks] + [scene.end]
    tour = sum(
        max(0.0, math.dist(a, b) - limits.MAX_GRASP_DISTANCE * ((i > 0) + (i < len(stops) - 2)))
        for i, (a, b) in enumerate(zip(stops, stops[1:]))
    )
    fly = tour / params.base_v_max
    task_s = params.t_grip + 2.0 * params.reach_time(0.0)
    work = len(scene.tasks) * task_s
    longest = min(limits.MAX_PLAN_DURATION, limits.MAX_PLAN_SAMPLES * params.sample_dt)
    samples = (fly + work) / params.sample_dt
    pairs = samples * n_boxes  # a mesh counts as its cover's boxes
    if fly + work <= longest and pairs > limits.MAX_SAMPLE_OBSTACLE_PAIRS:
        raise FieldProblem(
            "obstacles",
            f"{n_boxes:,} obstacle boxes against the at least {samples:,.0f} samples of the plan "
            f"make {pairs:,.0f} sample-obstacle pairs for the verifier, beyond the limit of "
            f"{limits.MAX_SAMPLE_OBSTACLE_PAIRS:,}; use fewer obstacles (or fewer or shorter "
            "tasks)",
        )
    if fly + work > longest:
        where = (
            "params.base_v_max"
            if fly >= work
            else ("params.t_grip" if "t_grip" in scene.params else "tasks")
        )
        raise FieldProblem(
            where,
            f"the plan would last at least {fly + work:,.0f} s ({tour:,.0f} m of straight flight "
            f"at {params.base_v_max:g} m/s, {len(scene.tasks)} tasks of at least {task_s:.2f} s "
            f"each), beyond the limit of {longest:,.0f} s ({limits.MAX_PLAN_DURATION:,.0f} s and "
            f"{limits.MAX_PLAN_SAMPLES:,} samples of {params.sample_dt:g} s)",
        )


def _obstacle_index(
    obstacles: tuple[Obstacle | MeshObstacle, ...], boxes: tuple[Obstacle, ...]
) -> list[int]:
    """For each of ``boxes`` (``Scene.planning_boxes``) the index of the obstacle it stands for."""
    if boxes is obstacles:
        return list(range(len(obstacles)))
    names = {o.name: i for i, o in enumerate(obstacles)}
    return [names[b.name] for b in boxes]


def _shown(value: Any) -> str:
    """A user's value in a message: at most 60 characters of its ``repr``."""
    if isinstance(value, str):
        return printable(value)
    r = repr(value)
    return r if len(r) <= 60 else r[:57] + "..."


def _fmt(p: Iterable[float]) -> str:
    return "[" + ", ".join(f"{float(x):.3g}" for x in p) + "]"


def _loc_str(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in (
            "function-after[_semantics()]",
            "function-before[_default_end()]",
            "function-after[_extent()]",
            _BOX_TAG,
            _MESH_TAG,
        ):
            continue
        else:
            out += ("." if out else "") + field_key(part)
    return out


def _first_error(e: ValidationError) -> tuple[str, str]:
    """The first error of a pydantic ValidationError as (field path, problem in words)."""
    errs = e.errors()
    err = errs[0]
    ctx_err = (err.get("ctx") or {}).get("error")
    more = (
        f" (and {len(errs) - 1} more problem{'s' if len(errs) > 2 else ''})"
        if len(errs) > 1
        else ""
    )
    if isinstance(ctx_err, FieldProblem):
        prefix = _loc_str(tuple(err["loc"]))
        loc = (
            (f"{prefix}.{ctx_err.location}" if ctx_err.location else prefix)
            if prefix
            else ctx_err.location
        )
        return loc, ctx_err.problem + more
    loc = _loc_str(tuple(err["loc"]))
    msg = err["msg"].replace("a valid tuple", "a JSON array")  # tuples are Python's business
    if err["type"] == "missing":
        msg = "required field is missing"
    elif err["type"] == "extra_forbidden":
        msg = "unknown field"
    elif err["type"] == "finite_number":
        msg = "must be a finite number (got NaN or infinity)"
    elif err["type"] == "string_pattern_mismatch":
        msg = f"must not hold control characters such as a newline (got {printable(err['input'])})"
    elif "input" in err and err["type"] not in ("missing",):
        msg = f"{msg} (got {_shown(err['input'])})"
    return loc, msg + more


def parse_scene(
    data: Any, source: str = "<scene>", base_dir: str | os.PathLike[str] | None = None
) -> Scene:
    """Validate a decoded JSON object into a ``Scene``; raise ``SceneError`` naming the field.

    The limits of ``limits.py`` come first (the counts before anything is validated, so that a
    file of 200,000 obstacles is refused at once), then the meshes (read from ``mesh_dir``,
    relative to ``base_dir``, by default the current folder), the fields, then what they cost
    together."""
    if not isinstance(data, dict):
        raise SceneError(source, "", f"a scene must be a JSON object, got {type(data).__name__}")
    fmt = data.get("format", SCENE_FORMAT)
    if fmt != SCENE_FORMAT:
        raise SceneError(
            source, "format", f"unsupported format {_shown(fmt)}; expected {SCENE_FORMAT!r}"
        )
    for key, cap in (("obstacles", limits.MAX_OBSTACLES), ("tasks", limits.MAX_TASKS)):
        v = data.get(key)
        if isinstance(v, (list, tuple)) and len(v) > cap:
            raise SceneError(source, key, f"{len(v):,} {key} is beyond the limit of {cap:,}")
    check_decoded(data, source, max_items=limits.MAX_ITEMS)
    try:
        return Scene.model_validate(
            data, context={"base_dir": os.fspath(base_dir) if base_dir else os.getcwd()}
        )
    except ValidationError as e:
        loc, problem = _first_error(e)
        raise SceneError(source, loc, problem) from None


def load_scene(path: str | os.PathLike[str]) -> Scene:
    """Read and validate a scene file (at most ``limits.MAX_SCENE_BYTES``, a regular file)."""
    data = read_json(
        path, limits.MAX_SCENE_BYTES, "scene", check=False
    )  # parse_scene checks the rest
    return parse_scene(data, str(path), os.path.dirname(os.path.abspath(path)))


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    """The scene as JSON data that validates again anywhere on this machine: mesh references as
    given, with the absolute ``mesh_dir`` they are resolved in and each mesh's ``digest`` (the
    plan file embeds this; a studio edit validates it again). ``save_scene`` writes it for a
    file."""
    d = scene.model_dump(mode="json")
    for t in d.get(
        "tasks", []
    ):  # an optional field at its default stays out of the file people edit
        if t.get("yaw_tolerance_deg") == 0.0:
            del t["yaw_tolerance_deg"]
    for i, o in enumerate(scene.obstacles):
        if isinstance(
            o, MeshObstacle
        ):  # the fields given, as given (a scale of one number stays one)
            d["obstacles"][i] = {
                **o.model_dump(mode="json", exclude_unset=True),
                "digest": o.digest,
            }
    if d.get("mesh_dir") is None:
        d.pop("mesh_dir", None)
    return d


def save_scene(scene: Scene, path: str | os.PathLike[str]) -> None:
    """Save a scene as indented JSON, atomically. Mesh references are written as given; ``mesh_dir``
    only when the meshes' folder is not the file's own (then relative to it), and no ``digest``: a
    scene file follows its mesh files."""
    d = scene_to_dict(scene)
    for o in d["obstacles"]:
        if "mesh" in o:
            del o["digest"]
    if d.get("mesh_dir"):
        folder = os.path.dirname(os.path.abspath(path))
        if os.path.normcase(d["mesh_dir"]) == os.path.normcase(folder):
            del d["mesh_dir"]
        else:
            try:
                d["mesh_dir"] = os.path.relpath(d["mesh_dir"], folder)
            except ValueError:  # another drive (Windows): stays absolute
                pass
    atomic_write_text(path, json.dumps(d, indent=2) + "\n")


def scene_json_schema() -> dict[str, Any]:
    schema = Scene.model_json_schema()
    schema["$id"] = SCENE_FORMAT
    # ``end`` may be left out: it defaults to ``start``.
    schema["required"] = [r for r in schema.get("required", []) if r != "end"]
    schema["properties"]["params"]["description"] = "Overrides of planner parameters: " + ", ".join(
        Params.model_fields
    )
    schema["properties"]["mesh_dir"]["description"] = (
        "The folder relative mesh references are resolved in "
        "(relative to the scene file's folder; default: that folder)"
    )
    return schema
