"""The ``Plan``: the immutable result of ``pipeline.plan``, with every intermediate the views draw,
and its file format ``aerial-pnp/plan@1`` (documented in docs/plan-format.md).

Immutable means it: every array a plan holds is read-only, and its accounts (the verifier's
``Verification`` and its ``Check`` entries, the grid's and the arm's statistics, the base choice)
are read-only mappings (``Record``), so a plan cannot say "ok" while its verification says
otherwise. ``Phase`` names the phases of the samples.
"""

from __future__ import annotations

import enum
import json
import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, NoReturn, Self

import numpy as np
from numpy.typing import NDArray

from .errors import Failure, SceneError
from .output import atomic_write_text
from .params import Params
from .scene import Scene, scene_to_dict
from .trajectory import PiecewiseBezier

PLAN_FORMAT = "aerial-pnp/plan@1"


class Phase(str, enum.Enum):
    """What the robot does at a sample. The samples hold the first four; a view may split flying
    into approaching and departing (the straight tubes near a task). A ``str``: it compares equal
    to its value and is written as it."""

    FLYING = "flying"
    REACHING = "reaching"
    GRIPPING = "gripping"
    RETRACTING = "retracting"
    APPROACHING = "approaching"
    DEPARTING = "departing"

    def __str__(self) -> str:
        return self.value


def _frozen_value(x: Any) -> Any:
    if isinstance(x, Record):
        return x
    if isinstance(x, dict):
        return Record(x)
    if isinstance(x, np.ndarray):
        return _read_only(x)
    if isinstance(x, list):
        return [_frozen_value(v) for v in x]
    if isinstance(x, tuple):
        return tuple(_frozen_value(v) for v in x)
    return x


def _read_only(a: np.ndarray | None) -> np.ndarray | None:
    if a is not None and a.flags.writeable:
        a.setflags(write=False)
    return a


class Record(dict[str, Any]):
    """A read-only dict whose keys are also attributes (``r["ok"]`` is ``r.ok``): nested dicts
    become records, arrays read-only. A dict everywhere one is expected (``isinstance``, JSON,
    ``{**r}``); only changing it raises ``TypeError``. ``to_dict`` gives a plain, mutable copy."""

    __slots__ = ()

    def __init__(self, items: Mapping[str, Any] | Iterable[tuple[str, Any]] = ()) -> None:
        super().__init__({k: _frozen_value(v) for k, v in dict(items).items()})

    def _read_only(self, *args: Any, **kwargs: Any) -> NoReturn:
        raise TypeError(f"{type(self).__name__} is read-only (a plan's accounts do not change)")

    __setitem__ = __delitem__ = __ior__ = _read_only
    clear = pop = popitem = setdefault = update = _read_only

    def __getattr__(self, key: str) -> Any:
        try:
            return self[key]
        except KeyError:
            raise AttributeError(f"{type(self).__name__} has no {key!r}") from None

    def __setattr__(self, key: str, value: Any) -> None:
        raise AttributeError(f"{type(self).__name__} is read-only")

    def __reduce__(self) -> tuple[type[Record], tuple[dict[str, Any]]]:
        return type(self), (self.to_dict(),)

    def __copy__(self) -> Self:
        return self

    def __deepcopy__(self, memo: dict[int, Any]) -> Self:
        return self

    def __repr__(self) -> str:
        return f"{type(self).__name__}({dict.__repr__(self)})"

    def to_dict(self) -> dict[str, Any]:
        """A plain, mutable copy (nested records too)."""

        def thaw(x: Any) -> Any:
            if isinstance(x, Record):
                return {k: thaw(v) for k, v in x.items()}
            if isinstance(x, list):
                return [thaw(v) for v in x]
            return x

        thawed: dict[str, Any] = thaw(self)
        return thawed


class Check(Record):
    """One check of the verifier: ``ok``, ``detail`` (words), and what it measured."""

    __slots__ = ()


class Verification(Record):
    """The independent verifier's account (``verify.verify``): ``ok`` and one ``Check`` per
    name in ``checks``, with the clearances and the models it used."""

    __slots__ = ()

    def __init__(self, items: Mapping[str, Any] | Iterable[tuple[str, Any]] = ()) -> None:
        items = dict(items)
        items["checks"] = Record(
            {
                k: v if isinstance(v, Check) else Check(v)
                for k, v in dict(items.get("checks") or {}).items()
            }
        )
        super().__init__(items)

    @property
    def failed(self) -> list[str]:
        """The names of the checks that failed."""
        return [k for k, c in self["checks"].items() if not c["ok"]]


def _freeze_fields(obj: Any, names: tuple[str, ...]) -> None:
    """Make the fields ``names`` of a frozen dataclass read-only (arrays) or records (dicts)."""
    for name in names:
        object.__setattr__(obj, name, _frozen_value(getattr(obj, name)))


def json_safe(x: Any) -> Any:
    """``x`` with every non-finite float as ``None`` and numpy values as Python ones: a plan file
    is standard JSON (an unbounded clearance, without obstacles, is ``null``)."""
    if isinstance(x, float):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    if isinstance(x, np.ndarray):
        return json_safe(x.tolist())
    if isinstance(x, np.generic):
        return json_safe(x.item())
    return x


def _list(a: NDArray[np.float64] | None) -> list[float] | None:
    return None if a is None else [float(x) for x in a]


@dataclass(frozen=True)
class CorridorSpan:
    """One corridor polyhedron ``A p <= b`` [m] and the time span its segment covers [s]."""

    A: np.ndarray
    b: np.ndarray
    t_start: float
    t_end: float
    kind: str  # "moving" | "manipulation"
    leg: int
    task: int | None = None

    def __post_init__(self) -> None:
        _freeze_fields(self, ("A", "b"))

    def to_dict(self) -> dict[str, Any]:
        return {
            "A": self.A.tolist(),
            "b": self.b.tolist(),
            "t_start": self.t_start,
            "t_end": self.t_end,
            "kind": self.kind,
            "leg": self.leg,
            "task": self.task,
        }


MANIPULATION_ARRAYS: tuple[str, ...] = (
    "position",
    "base_position",
    "hover_point",
    "depart_point",
    "approach_direction",
    "depart_direction",
)
"""The fields of a ``Manipulation`` that are 3-vectors [m or unit] (frozen numpy arrays)."""


@dataclass(frozen=True)
class Manipulation:
    """One pick or place: the timing of reach ``[t_B, t_G]``, grip ``[t_G, t_G + t_grip]`` and
    retract ``[t_G + t_grip, t_retracted]`` [s], and the collision loop's outcome for the arm.

    Near the task the robot is its real shape (rotor disk plus shape polyhedron) over
    ``[t_approach, t_depart]`` [s]: the base leaves the hover point ``hover_point`` [m] at
    ``t_approach`` and flies straight to ``base_position`` (from the direction
    ``approach_direction``, a unit vector pointing from ``base_position`` towards the hover point),
    and after the retract flies straight out to ``depart_point`` along ``depart_direction``, reached
    at ``t_depart``. Outside that window it is the flying sphere. ``base_choice`` records which
    base position, approach and yaw were chosen, and why."""

    index: int
    kind: str
    position: np.ndarray
    yaw: float
    base_position: np.ndarray
    t_B: float
    t_G: float
    t_grip: float
    t_retracted: float
    t_approach: float | None = None
    t_depart: float | None = None
    hover_point: np.ndarray | None = None
    depart_point: np.ndarray | None = None
    approach_direction: np.ndarray | None = None
    depart_direction: np.ndarray | None = None
    base_choice: dict[str, Any] = field(default_factory=dict)
    t_cone_reach: float | None = None
    """From here to ``t_G`` [s] the EE stays in the grasp cone
    (None: ``t_B + tau_C (t_G - t_B)``)."""
    t_cone_retract: float | None = None
    """From ``t_G + t_grip`` to here [s] the EE stays in the grasp cone on the way out."""
    collision_iterations: int = 0
    collision_free: bool | None = None
    collision_length_m: float = 0.0
    colliding_obstacles: tuple[str, ...] = ()
    mirror_points: tuple[tuple[float, float, float], ...] = ()
    collision_stretches: tuple[dict[str, Any], ...] = ()
    """What still collides in the final trajectory: obstacle, t_start, t_end [s], length_m, T_L,
    T_R."""
    ee_stats: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        _freeze_fields(
            self,
            MANIPULATION_ARRAYS + ("base_choice", "collision_stretches", "ee_stats"),
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "kind": self.kind,
            "position": self.position.tolist(),
            "yaw": self.yaw,
            "base_position": self.base_position.tolist(),
            "t_B": self.t_B,
            "t_G": self.t_G,
            "t_grip": self.t_grip,
            "t_retracted": self.t_retracted,
            "t_approach": self.t_approach,
            "t_depart": self.t_depart,
            "hover_point": _list(self.hover_point),
            "depart_point": _list(self.depart_point),
            "approach_direction": _list(self.approach_direction),
            "depart_direction": _list(self.depart_direction),
            "base_choice": self.base_choice,
            "t_cone_reach": self.t_cone_reach,
            "t_cone_retract": self.t_cone_retract,
            "collision_iterations": self.collision_iterations,
            "collision_free": self.collision_free,
            "collision_length_m": self.collision_length_m,
            "colliding_obstacles": list(self.colliding_obstacles),
            "mirror_points": [list(p) for p in self.mirror_points],
            "collision_stretches": list(self.collision_stretches),
            "ee": self.ee_stats,
        }


SAMPLE_KEYS = (
    "t",
    "base_position",
    "base_velocity",
    "base_acceleration",
    "base_yaw",
    "ee_position",
    "ee_velocity",
    "ee_acceleration",
    "joint_angles",
)


@dataclass(frozen=True)
class Samples:
    """The plan sampled every ``dt`` [s]: positions [m], velocities [m/s], accelerations [m/s^2],
    yaw [rad], joint angles [rad] (one triple per sample; NaN where the IK has no solution),
    and the phase of each sample (``Phase``: flying, reaching, gripping, retracting)."""

    dt: float
    t: np.ndarray
    base_position: np.ndarray
    base_velocity: np.ndarray
    base_acceleration: np.ndarray
    base_yaw: np.ndarray
    ee_position: np.ndarray | None = None
    ee_velocity: np.ndarray | None = None
    ee_acceleration: np.ndarray | None = None
    joint_angles: np.ndarray | None = None
    phase: tuple[Phase, ...] = ()

    def __post_init__(self) -> None:
        _freeze_fields(self, SAMPLE_KEYS)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"dt": self.dt}
        for k in SAMPLE_KEYS:
            v: NDArray[Any] | None = getattr(self, k)
            if v is not None:
                d[k] = (
                    # numpy's stubs take no None (the object scalar) as a branch of ``where``
                    np.where(np.isfinite(v), np.round(v, 7), None).tolist()  # type: ignore[call-overload]
                    if k == "joint_angles"
                    else np.round(v, 7).tolist()
                )
        d["phase"] = [getattr(p, "value", p) for p in self.phase]
        return d


@dataclass(frozen=True)
class Plan:
    """Everything ``plan(scene)`` produced. ``status`` is "ok" only when the verifier passed."""

    status: str
    failure: Failure | None
    scene: Scene
    params: Params
    timings_ms: dict[str, float]
    w_min: np.ndarray | None = None
    w_max: np.ndarray | None = None
    grid_stats: dict[str, Any] = field(default_factory=dict)
    waypoints: np.ndarray | None = None
    paths: tuple[np.ndarray, ...] = ()
    corridor: tuple[CorridorSpan, ...] = ()
    manipulations: tuple[Manipulation, ...] = ()
    base: PiecewiseBezier | None = None
    ee_pieces: tuple[tuple[float, float, PiecewiseBezier], ...] = ()
    samples: Samples | None = None
    verification: Verification | None = None
    quality: dict[str, Any] | None = None
    """Flight time against the time-optimal bound and the limits used
    (``quality.flight_quality``)."""
    no_avoidance: bool = False

    def __post_init__(self) -> None:
        _freeze_fields(self, ("w_min", "w_max", "grid_stats", "waypoints", "paths", "quality"))
        if self.verification is not None and not isinstance(self.verification, Verification):
            object.__setattr__(self, "verification", Verification(self.verification))

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def duration(self) -> float:
        return self.base.t_end if self.base is not None else 0.0

    def to_dict(self) -> dict[str, Any]:
        p = self.params.model_dump(mode="json")
        if self.w_min is not None:
            assert self.w_max is not None  # set together (``pipeline``)
            p["w_min"], p["w_max"] = self.w_min.tolist(), self.w_max.tolist()
        d: dict[str, Any] = json_safe(
            {
                "format": PLAN_FORMAT,
                "status": self.status,
                "failure": self.failure.to_dict() if self.failure else None,
                "timings_ms": {k: round(v, 3) for k, v in self.timings_ms.items()},
                "params": p,
                "scene": scene_to_dict(self.scene),
                "grid": self.grid_stats,
                "waypoints": self.waypoints.tolist() if self.waypoints is not None else [],
                "paths": [q.tolist() for q in self.paths],
                "manipulations": [m.to_dict() for m in self.manipulations],
                "corridor": [c.to_dict() for c in self.corridor],
                "base_trajectory": None
                if self.base is None
                else {"knots": self.base.knots.tolist(), "control_points": self.base.ctrl.tolist()},
                "samples": self.samples.to_dict() if self.samples is not None else None,
                "verification": self.verification,
                "quality": self.quality,
                "no_avoidance": self.no_avoidance,
            }
        )
        return d

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the plan file atomically (``output.atomic_write_text``)."""
        atomic_write_text(path, plan_json(self.to_dict()))


def plan_json(d: dict[str, Any]) -> str:
    """A plan's dict as the text of its file."""
    return json.dumps(d, allow_nan=False) + "\n"


def refused_plan_dict(error: SceneError, no_avoidance: bool = False) -> dict[str, Any]:
    """The plan file of a run that refused its scene (exit code 2): status "failed" at stage
    "scene", the problem in words and in ``details`` (file, field, problem); nothing planned, so
    ``scene`` and ``params`` are ``null`` and the lists empty. Written over ``--out`` so that an
    older plan there never looks current."""
    failure = Failure(
        "scene",
        str(error),
        details={"file": error.source, "field": error.location, "problem": error.problem},
    )
    d: dict[str, Any] = json_safe(
        {
            "format": PLAN_FORMAT,
            "status": "failed",
            "failure": failure.to_dict(),
            "timings_ms": {},
            "params": None,
            "scene": None,
            "grid": {},
            "waypoints": [],
            "paths": [],
            "manipulations": [],
            "corridor": [],
            "base_trajectory": None,
            "samples": None,
            "verification": None,
            "quality": None,
            "no_avoidance": no_avoidance,
        }
    )
    return d
