"""The scene: what a person edits and the planner reads (JSON, ``aerial-pnp/scene@1``).

World frame z-up, metres; yaw in degrees in the file (``yaw_deg``), radians in code (``.yaw``).
Loading never raises a traceback at the user: every problem becomes one ``SceneError`` naming
the file, the field path (``tasks[1].position``) and what is wrong. Every size that drives the
planner's memory or time is bounded (``limits.py``, docs/scene-format.md "Limits"), so that nothing
this module accepts can end in an internal error; yaws are normalised into (-180, 180].
"""

from __future__ import annotations

import json
import math
import os
from typing import Annotated, Any, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, model_validator

from . import limits
from .errors import FieldProblem, SceneError
from .jsonfile import check_decoded, field_key, printable, read_json
from .limits import MAX_GRID_CELLS
from .output import atomic_write_text
from .params import Params

SCENE_FORMAT = "aerial-pnp/scene@1"
__all__ = ["MAX_GRID_CELLS", "SCENE_FORMAT", "Scene", "Task", "Obstacle", "Bounds", "atomic_write_text",
           "load_scene", "parse_scene", "save_scene", "scene_json_schema", "scene_to_dict", "normalise_yaw_deg"]


def normalise_yaw_deg(yaw: float) -> float:
    """``yaw`` [deg] as the same direction in (-180, 180] (exact: ``fmod`` loses nothing)."""
    r = math.fmod(yaw, 360.0)
    if r > 180.0:
        r -= 360.0
    elif r <= -180.0:
        r += 360.0
    return r + 0.0  # no -0.0 in the files


# Strict: a string where a number belongs is an error, not a silent conversion.
Coordinate = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-limits.MAX_COORDINATE,
                                    le=limits.MAX_COORDINATE)]
Vec3 = tuple[Coordinate, Coordinate, Coordinate]
Edge = Annotated[float, Field(strict=True, gt=0.0, le=limits.MAX_SIZE, allow_inf_nan=False)]
YawDeg = Annotated[float, Field(strict=True, allow_inf_nan=False, ge=-limits.MAX_YAW_DEG, le=limits.MAX_YAW_DEG),
                   AfterValidator(normalise_yaw_deg)]
"""A yaw [deg] as people write it (at most ten turns), kept normalised into (-180, 180]."""
# Names and titles are printed on one line: no control characters (a newline would split a message).
Name = Annotated[str, Field(min_length=1, max_length=limits.MAX_NAME_CHARS, pattern=r"^[^\x00-\x1f\x7f]*$")]
Title = Annotated[str, Field(max_length=limits.MAX_TITLE_CHARS, pattern=r"^[^\x00-\x1f\x7f]*$")]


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
                raise FieldProblem(f"max[{i}]", f"{axis}: max {self.max[i]} must exceed min {self.min[i]}")
        return self

    def contains(self, p: tuple[float, float, float]) -> bool:
        return all(self.min[i] <= p[i] <= self.max[i] for i in range(3))


class Task(_Model):
    """A pick or a place: the end-effector reaches ``position`` [m] with the base at yaw ``yaw_deg``."""

    kind: Literal["pick", "place"]
    position: Vec3
    yaw_deg: YawDeg = 0.0
    yaw_tolerance_deg: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=180.0)] = 0.0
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
    """A box obstacle: ``center`` [m], full edge lengths ``size`` [m], rotated by ``yaw_deg`` about z."""

    name: Name
    center: Vec3
    size: tuple[Edge, Edge, Edge]
    yaw_deg: YawDeg = 0.0
    kind: Literal["obstacle", "screen", "support"] = "obstacle"

    @property
    def yaw(self) -> float:
        return math.radians(self.yaw_deg)


class Scene(_Model):
    """A whole planning problem. ``end`` defaults to ``start``; ``params`` overrides ``Params`` fields."""

    format: Literal["aerial-pnp/scene@1"] = SCENE_FORMAT
    title: Title = ""
    description: Annotated[str, Field(max_length=limits.MAX_DESCRIPTION_CHARS)] = ""
    bounds: Bounds
    resolution: Annotated[float, Field(strict=True, ge=limits.MIN_RESOLUTION, le=1.0, allow_inf_nan=False)] = 0.1
    start: Vec3
    end: Vec3
    tasks: Annotated[tuple[Task, ...], Field(max_length=limits.MAX_TASKS)] = ()
    obstacles: Annotated[tuple[Obstacle, ...], Field(max_length=limits.MAX_OBSTACLES)] = ()
    params: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="before")
    @classmethod
    def _default_end(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("end") is None and "start" in data:
            data = {**data, "end": data["start"]}
        return data

    @model_validator(mode="after")
    def _semantics(self) -> "Scene":
        b = self.bounds
        for loc, p in [("start", self.start), ("end", self.end)] + [
            (f"tasks[{i}].position", t.position) for i, t in enumerate(self.tasks)
        ] + [(f"obstacles[{i}].center", o.center) for i, o in enumerate(self.obstacles)]:
            if not b.contains(p):
                raise FieldProblem(loc, f"{_fmt(p)} is outside bounds {_fmt(b.min)} .. {_fmt(b.max)}")
        cells = self.grid_cells()
        if cells > MAX_GRID_CELLS:
            raise FieldProblem(
                "resolution",
                f"a grid of {cells:,} cells at {self.resolution} m exceeds the cap of {MAX_GRID_CELLS:,}; "
                "use a coarser resolution or smaller bounds")
        seen: dict[str, int] = {}
        for i, o in enumerate(self.obstacles):
            if o.name in seen:
                raise FieldProblem(f"obstacles[{i}].name", f"duplicate name {o.name!r} (also obstacles[{seen[o.name]}])")
            seen[o.name] = i
        self._affordable()
        return self

    def _affordable(self) -> None:
        """What the planner's memory and time grow with, beyond the per-field limits: the points on
        the obstacles' faces and the plan's length (docs/scene-format.md, "Limits")."""
        points, worst = 0, (0, -1)
        spacing = limits.CORRIDOR_POINT_SPACING * self.resolution
        for i, o in enumerate(self.obstacles):
            n = [max(2, math.ceil(s / spacing) + 1) for s in o.size]  # as grid.surface_points lays them
            k = 2 * (n[0] * n[1] + n[1] * n[2] + n[0] * n[2])
            points += k
            worst = max(worst, (k, i))
        if points > limits.MAX_SURFACE_POINTS:
            k, i = worst
            raise FieldProblem(
                f"obstacles[{i}].size",
                f"the obstacles' faces make {points:,} corridor points at resolution {self.resolution:g} m "
                f"({k:,} of them on this box), beyond the limit of {limits.MAX_SURFACE_POINTS:,}; use smaller "
                "boxes (only what lies in the room matters) or a coarser resolution")
        try:
            params = Params(**self.params)
        except ValidationError as e:
            loc, problem = _first_error(e)
            raise FieldProblem(f"params.{loc}" if loc else "params", problem) from None
        except TypeError as e:  # params that is not a mapping of names
            raise FieldProblem("params", str(e)) from None
        # A lower bound of the plan's duration: the straight tour at full speed (less the base's
        # distance from each object), and each task's grip, reach and retract.
        stops = [self.start] + [t.position for t in self.tasks] + [self.end]
        tour = sum(max(0.0, math.dist(a, b) - limits.MAX_GRASP_DISTANCE * ((i > 0) + (i < len(stops) - 2)))
                   for i, (a, b) in enumerate(zip(stops, stops[1:])))
        fly = tour / params.base_v_max
        work = len(self.tasks) * (params.t_grip + 2.0 * params.reach_time(0.0))
        longest = min(limits.MAX_PLAN_DURATION, limits.MAX_PLAN_SAMPLES * params.sample_dt)
        pairs = (fly + work) / params.sample_dt * len(self.obstacles)
        if fly + work <= longest and pairs > limits.MAX_SAMPLE_OBSTACLE_PAIRS:
            raise FieldProblem(
                "obstacles", f"{len(self.obstacles):,} obstacles against the at least {(fly + work) / params.sample_dt:,.0f} "
                f"samples of the plan make {pairs:,.0f} sample-obstacle pairs for the verifier, beyond the limit of "
                f"{limits.MAX_SAMPLE_OBSTACLE_PAIRS:,}; use fewer obstacles (or fewer or shorter tasks)")
        if fly + work > longest:
            where = "params.base_v_max" if fly >= work else ("params.t_grip" if "t_grip" in self.params else "tasks")
            raise FieldProblem(
                where, f"the plan would last at least {fly + work:,.0f} s ({tour:,.0f} m of straight flight at "
                f"{params.base_v_max:g} m/s, {len(self.tasks)} tasks of at least "
                f"{params.t_grip + 2.0 * params.reach_time(0.0):.2f} s each), beyond the limit of {longest:,.0f} s "
                f"({limits.MAX_PLAN_DURATION:,.0f} s and {limits.MAX_PLAN_SAMPLES:,} samples of "
                f"{params.sample_dt:g} s)")

    def grid_cells(self) -> int:
        n = [max(1.0, math.ceil((self.bounds.max[i] - self.bounds.min[i]) / self.resolution - 1e-9)) for i in range(3)]
        return math.prod(int(k) for k in n)

    def planner_params(self, base: Params | None = None) -> Params:
        """The scene's parameter overrides applied on ``base`` (default: the paper's values)."""
        base = base or Params()
        if not self.params:
            return base
        # Validate the merged whole: model_copy(update=...) would let unconverted values through.
        return Params.model_validate({**base.model_dump(), **self.params})

    def obstacle(self, name: str) -> Obstacle:
        for o in self.obstacles:
            if o.name == name:
                return o
        raise KeyError(name)


def _shown(value: Any) -> str:
    """A user's value in a message: at most 60 characters of its ``repr``."""
    if isinstance(value, str):
        return printable(value)
    r = repr(value)
    return r if len(r) <= 60 else r[:57] + "..."


def _fmt(p) -> str:
    return "[" + ", ".join(f"{float(x):.3g}" for x in p) + "]"


def _loc_str(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("function-after[_semantics()]", "function-before[_default_end()]"):
            continue
        else:
            out += ("." if out else "") + field_key(part)
    return out


def _first_error(e: ValidationError) -> tuple[str, str]:
    """The first error of a pydantic ValidationError as (field path, problem in words)."""
    errs = e.errors()
    err = errs[0]
    ctx_err = (err.get("ctx") or {}).get("error")
    more = f" (and {len(errs) - 1} more problem{'s' if len(errs) > 2 else ''})" if len(errs) > 1 else ""
    if isinstance(ctx_err, FieldProblem):
        prefix = _loc_str(tuple(err["loc"]))
        loc = f"{prefix}.{ctx_err.location}" if prefix else ctx_err.location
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


def parse_scene(data: Any, source: str = "<scene>") -> Scene:
    """Validate a decoded JSON object into a ``Scene``; raise ``SceneError`` naming the field.

    The limits of ``limits.py`` come first (the counts before anything is validated, so that a
    file of 200,000 obstacles is refused at once), then the fields, then what they cost together."""
    if not isinstance(data, dict):
        raise SceneError(source, "", f"a scene must be a JSON object, got {type(data).__name__}")
    fmt = data.get("format", SCENE_FORMAT)
    if fmt != SCENE_FORMAT:
        raise SceneError(source, "format", f"unsupported format {_shown(fmt)}; expected {SCENE_FORMAT!r}")
    for key, cap in (("obstacles", limits.MAX_OBSTACLES), ("tasks", limits.MAX_TASKS)):
        v = data.get(key)
        if isinstance(v, (list, tuple)) and len(v) > cap:
            raise SceneError(source, key, f"{len(v):,} {key} is beyond the limit of {cap:,}")
    check_decoded(data, source, max_items=limits.MAX_ITEMS)
    try:
        return Scene.model_validate(data)
    except ValidationError as e:
        loc, problem = _first_error(e)
        raise SceneError(source, loc, problem) from None


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a scene file (at most ``limits.MAX_SCENE_BYTES``, a regular file)."""
    data = read_json(path, limits.MAX_SCENE_BYTES, "scene", check=False)  # parse_scene checks the rest
    return parse_scene(data, str(path))


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    d = scene.model_dump(mode="json")
    for t in d.get("tasks", []):  # an optional field at its default stays out of the file people edit
        if t.get("yaw_tolerance_deg") == 0.0:
            del t["yaw_tolerance_deg"]
    return d


def save_scene(scene: Scene, path: str | os.PathLike) -> None:
    """Save a scene as indented JSON, atomically."""
    atomic_write_text(path, json.dumps(scene_to_dict(scene), indent=2) + "\n")


def scene_json_schema() -> dict[str, Any]:
    schema = Scene.model_json_schema()
    schema["$id"] = SCENE_FORMAT
    # ``end`` may be left out: it defaults to ``start``.
    schema["required"] = [r for r in schema.get("required", []) if r != "end"]
    schema["properties"]["params"]["description"] = "Overrides of planner parameters: " + ", ".join(Params.model_fields)
    return schema
