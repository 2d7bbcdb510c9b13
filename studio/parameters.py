"""The planner parameters as the studio's panel shows them: one spec per ``Params`` field (its
kind, unit and help text read from the field's description), grouped as in the paper, and the
edits of a scene's ``params`` overrides.

An edit builds a new scene dict and validates it with ``parse_scene`` (``studio.editing``), so an
invalid value raises ``SceneError`` naming ``params.<field>`` and the current scene stays. A value
equal to the paper's default is stored as no override at all (the scene file stays minimal).
"""

from __future__ import annotations

import math
import re
import typing
from dataclasses import dataclass
from typing import Any

from planner_core.errors import SceneError
from planner_core.params import PAPER_PARAMS, Params
from planner_core.scene import Scene, scene_to_dict

from .editing import EDIT_SOURCE, EditError, _reparse

GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Limits", ("base_v_max", "base_a_max", "ee_v_max", "ee_a_max")),
    (
        "Robot and collision loop",
        ("r_S", "l_C", "l_S", "alpha", "collision_max_iterations", "collision_sample_dt"),
    ),
    ("Manipulation", ("t_grip", "grasp_cone_deg", "tau_C")),
    (
        "Near a task",
        (
            "rotor_thickness",
            "approach_order",
            "approach_elevation_deg",
            "hover_distance_max",
            "approach_tube_halfwidth",
            "base_helps_candidates",
        ),
    ),
    ("Workspace", ("workspace", "tilt_max_deg")),
    (
        "Trajectories",
        (
            "base_degree",
            "ee_degree",
            "base_qp_solver",
            "speed_fraction",
            "time_retries",
            "time_growth",
        ),
    ),
    ("Corridor", ("corridor_overlap_radius", "corridor_local_box")),
    ("Verification", ("sample_dt", "gravity")),
)


@dataclass(frozen=True)
class Range:
    """A parameter's documented range, read from its ``Params`` field (``ge``/``gt``,
    ``le``/``lt``); None where it has no bound."""

    lo: float | None = None
    lo_open: bool = False  # ``gt``: the bound itself is outside
    hi: float | None = None
    hi_open: bool = False

    def contains(self, v: float) -> bool:
        return (self.lo is None or (v > self.lo if self.lo_open else v >= self.lo)) and (
            self.hi is None or (v < self.hi if self.hi_open else v <= self.hi)
        )

    def words(self, unit: str = "") -> str:
        """``above 0 and at most 5 m``, ``from 0.05 to 20 m/s``, ... (empty without bounds)."""
        u = f" {unit}" if unit else ""
        if self.lo is not None and self.hi is not None and not self.lo_open and not self.hi_open:
            return f"from {self.lo:g} to {self.hi:g}{u}"
        parts = []
        if self.lo is not None:
            parts.append(f"{'above' if self.lo_open else 'at least'} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'below' if self.hi_open else 'at most'} {self.hi:g}")
        return " and ".join(parts) + (u if parts else "")


def range_of(name: str) -> Range:
    """The range ``Params`` states for field ``name`` (the one place the limits are written)."""
    r: dict[str, Any] = {}
    for m in Params.model_fields[name].metadata:
        for attr, key, open_ in (
            ("ge", "lo", False),
            ("gt", "lo", True),
            ("le", "hi", False),
            ("lt", "hi", True),
        ):
            v = getattr(m, attr, None)
            if v is not None:
                r[key], r[f"{key}_open"] = float(v), open_
    return Range(**r)


@dataclass(frozen=True)
class ParamSpec:
    name: str
    kind: str  # "float" | "int" | "choice" | "vec3"
    unit: str  # "" when dimensionless
    help: str
    default: Any
    options: tuple[str, ...] = ()
    step: float = 0.01
    range: Range = Range()

    @property
    def label(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name

    @property
    def hint(self) -> str:
        """The hover hint: the field's description and its range."""
        words = self.range.words(self.unit)
        return f"{self.help} (range: {words})" if words else self.help


_UNIT_RE = re.compile(r"\[([^\[\]]+)\]\s*$")


def unit_of(description: str) -> str:
    """The unit written in brackets at the end of a field description (``[m/s]``), or ``""``."""
    m = _UNIT_RE.search(description or "")
    return m.group(1) if m else ""


def _step(default: float) -> float:
    if default == 0:
        return 0.01
    return 10.0 ** (math.floor(math.log10(abs(default))) - 2)


def param_specs() -> list[ParamSpec]:
    """Every ``Params`` field, in the order of ``GROUPS`` (fields not grouped come last)."""
    fields = Params.model_fields
    order = [n for _, names in GROUPS for n in names] + [
        n for n in fields if not any(n in g for _, g in GROUPS)
    ]
    out = []
    for name in order:
        f = fields[name]
        ann = f.annotation
        desc = f.description or ""
        default = getattr(PAPER_PARAMS, name)
        if typing.get_origin(ann) is typing.Literal:
            out.append(ParamSpec(name, "choice", "", desc, default, tuple(typing.get_args(ann))))
        elif ann is int:
            out.append(
                ParamSpec(name, "int", unit_of(desc), desc, default, step=1, range=range_of(name))
            )
        elif ann is float:
            out.append(
                ParamSpec(
                    name,
                    "float",
                    unit_of(desc),
                    desc,
                    default,
                    step=_step(default),
                    range=range_of(name),
                )
            )
        else:  # a vector field (none today; the panel keeps a three-number editor for one)
            out.append(ParamSpec(name, "vec3", "", desc, tuple(default), step=0.05))
    return out


def spec(name: str) -> ParamSpec:
    for s in param_specs():
        if s.name == name:
            return s
    raise EditError(f"unknown parameter {name!r}; parameters: {', '.join(Params.model_fields)}")


def _coerce(s: ParamSpec, value: Any) -> Any:
    """The JSON value of a GUI value: ints stay ints (a float 7.0 from a number box becomes 7)."""
    if s.kind == "int":
        if isinstance(value, float) and value.is_integer():
            return int(value)
        return value
    if s.kind == "float":
        return (
            float(value)
            if isinstance(value, (int, float)) and not isinstance(value, bool)
            else value
        )
    if s.kind == "vec3":
        try:
            return [float(x) for x in value]
        except (TypeError, ValueError):
            raise EditError(f"{s.name} must be three numbers, got {value!r}") from None
    return value


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool):
        return math.isclose(float(a), float(b), rel_tol=1e-12, abs_tol=1e-15)
    return a == b


def check_range(s: ParamSpec, v: Any) -> None:
    """``SceneError`` at ``params.<name>`` naming the value with its unit and the documented range
    when a number lies outside it (the scene's own check would say only "less than or equal to")."""
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return  # not a number at all: the scene's validation names the type
    if not s.range.contains(float(v)):
        unit = f" {s.unit}" if s.unit else ""
        raise SceneError(
            EDIT_SOURCE,
            f"params.{s.name}",
            f"{v:g}{unit} is outside its range, {s.range.words(s.unit)}",
        )


def set_param(scene: Scene, name: str, value: Any) -> Scene:
    """``scene`` with parameter ``name`` set to ``value`` (the paper's value: no override).
    ``SceneError`` naming ``params.<name>`` for a value out of range or one the scene refuses."""
    s = spec(name)
    v = _coerce(s, value)
    check_range(s, v)
    d = scene_to_dict(scene)
    params = dict(d.get("params") or {})
    if _equal(v, s.default):
        params.pop(name, None)
    else:
        params[name] = v
    d["params"] = params
    return _reparse(d)


def reset_params(scene: Scene) -> Scene:
    """``scene`` with no parameter override: the paper's values."""
    d = scene_to_dict(scene)
    d["params"] = {}
    return _reparse(d)


def values(scene: Scene) -> dict[str, Any]:
    """Every parameter's value in ``scene`` (its overrides on the paper's values)."""
    p = scene.planner_params()
    return {
        n: (tuple(getattr(p, n)) if isinstance(getattr(p, n), tuple) else getattr(p, n))
        for n in Params.model_fields
    }
