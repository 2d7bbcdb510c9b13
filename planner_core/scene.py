"""The scene: what a person edits and the planner reads (JSON, ``aerial-pnp/scene@1``).

World frame z-up, metres; yaw in degrees in the file (``yaw_deg``), radians in code (``.yaw``).
Loading never raises a traceback at the user: every problem becomes one ``SceneError`` naming
the file, the field path (``tasks[1].position``) and what is wrong.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import SceneError
from .params import Params

SCENE_FORMAT = "aerial-pnp/scene@1"
MAX_GRID_CELLS = 4_000_000
"""Cap on the occupancy grid's cell count (about 4 MB of booleans per layer): a finer grid is
refused at load time instead of exhausting memory in the planner."""

# Strict: a string where a number belongs is an error, not a silent conversion.
Finite = Annotated[float, Field(strict=True, allow_inf_nan=False)]
Vec3 = tuple[Finite, Finite, Finite]
Positive = Annotated[float, Field(strict=True, gt=0.0, allow_inf_nan=False)]


class _LocatedError(ValueError):
    """A semantic error raised in a model validator that knows its field path."""

    def __init__(self, location: str, problem: str):
        self.location, self.problem = location, problem
        super().__init__(f"{location}: {problem}")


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
                raise _LocatedError(f"max[{i}]", f"{axis}: max {self.max[i]} must exceed min {self.min[i]}")
        return self

    def contains(self, p: tuple[float, float, float]) -> bool:
        return all(self.min[i] <= p[i] <= self.max[i] for i in range(3))


class Task(_Model):
    """A pick or a place: the end-effector reaches ``position`` [m] with the base at yaw ``yaw_deg``."""

    kind: Literal["pick", "place"]
    position: Vec3
    yaw_deg: Finite = 0.0
    yaw_tolerance_deg: Annotated[float, Field(strict=True, allow_inf_nan=False, ge=0.0, le=180.0)] = 0.0
    """How far the base's yaw may differ from ``yaw_deg`` at this task [deg] (0: exactly; the
    base-helps step may turn the base within it when the arm alone cannot clear an obstacle)."""
    name: str | None = None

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

    name: str = Field(min_length=1)
    center: Vec3
    size: tuple[Positive, Positive, Positive]
    yaw_deg: Finite = 0.0
    kind: Literal["obstacle", "screen", "support"] = "obstacle"

    @property
    def yaw(self) -> float:
        return math.radians(self.yaw_deg)


class Scene(_Model):
    """A whole planning problem. ``end`` defaults to ``start``; ``params`` overrides ``Params`` fields."""

    format: Literal["aerial-pnp/scene@1"] = SCENE_FORMAT
    title: str = ""
    description: str = ""
    bounds: Bounds
    resolution: Annotated[float, Field(strict=True, gt=0.0, le=1.0, allow_inf_nan=False)] = 0.1
    start: Vec3
    end: Vec3
    tasks: tuple[Task, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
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
                raise _LocatedError(loc, f"{_fmt(p)} is outside bounds {_fmt(b.min)} .. {_fmt(b.max)}")
        cells = self.grid_cells()
        if cells > MAX_GRID_CELLS:
            raise _LocatedError(
                "resolution",
                f"a grid of {cells:,} cells at {self.resolution} m exceeds the cap of {MAX_GRID_CELLS:,}; "
                "use a coarser resolution or smaller bounds")
        seen: dict[str, int] = {}
        for i, o in enumerate(self.obstacles):
            if o.name in seen:
                raise _LocatedError(f"obstacles[{i}].name", f"duplicate name {o.name!r} (also obstacles[{seen[o.name]}])")
            seen[o.name] = i
        try:
            Params(**self.params)
        except ValidationError as e:
            loc, problem = _first_error(e)
            raise _LocatedError(f"params.{loc}" if loc else "params", problem) from None
        except TypeError as e:  # params that is not a mapping of names
            raise _LocatedError("params", str(e)) from None
        return self

    def grid_cells(self) -> int:
        return math.prod(max(1, math.ceil((self.bounds.max[i] - self.bounds.min[i]) / self.resolution - 1e-9))
                         for i in range(3))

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
            out += ("." if out else "") + str(part)
    return out


def _first_error(e: ValidationError) -> tuple[str, str]:
    """The first error of a pydantic ValidationError as (field path, problem in words)."""
    errs = e.errors()
    err = errs[0]
    ctx_err = (err.get("ctx") or {}).get("error")
    more = f" (and {len(errs) - 1} more problem{'s' if len(errs) > 2 else ''})" if len(errs) > 1 else ""
    if isinstance(ctx_err, _LocatedError):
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
    elif "input" in err and err["type"] not in ("missing",):
        shown = repr(err["input"])
        msg = f"{msg} (got {shown[:60]})"
    return loc, msg + more


def parse_scene(data: Any, source: str = "<scene>") -> Scene:
    """Validate a decoded JSON object into a ``Scene``; raise ``SceneError`` naming the field."""
    if not isinstance(data, dict):
        raise SceneError(source, "", f"a scene must be a JSON object, got {type(data).__name__}")
    fmt = data.get("format", SCENE_FORMAT)
    if fmt != SCENE_FORMAT:
        raise SceneError(source, "format", f"unsupported format {fmt!r}; expected {SCENE_FORMAT!r}")
    try:
        return Scene.model_validate(data)
    except ValidationError as e:
        loc, problem = _first_error(e)
        raise SceneError(source, loc, problem) from None


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a scene file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise SceneError(str(path), "", f"cannot read file: {e.strerror or e}") from None
    except UnicodeDecodeError:
        raise SceneError(str(path), "", "not UTF-8 text (a scene file is JSON)") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise SceneError(str(path), "", f"not valid JSON: {e.msg} at line {e.lineno} column {e.colno}") from None
    return parse_scene(data, str(path))


def scene_to_dict(scene: Scene) -> dict[str, Any]:
    d = scene.model_dump(mode="json")
    for t in d.get("tasks", []):  # an optional field at its default stays out of the file people edit
        if t.get("yaw_tolerance_deg") == 0.0:
            del t["yaw_tolerance_deg"]
    return d


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically: a temporary file in the same folder, fsync, rename.
    A crash half-way leaves the old file intact (and at worst a stray temporary file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise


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
