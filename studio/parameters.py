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

from planner_core.params import PAPER_PARAMS, Params
from planner_core.scene import Scene, scene_to_dict

from .editing import EditError, _reparse

GROUPS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("Limits", ("base_v_max", "base_a_max", "ee_v_max", "ee_a_max")),
    ("Robot and collision loop", ("r_S", "l_C", "l_S", "alpha", "collision_max_iterations", "collision_sample_dt")),
    ("Manipulation", ("t_grip", "grasp_cone_deg", "tau_C")),
    ("Near a task", ("rotor_thickness", "approach_elevation_deg", "hover_distance_max", "approach_tube_halfwidth",
                     "base_helps_candidates")),
    ("Workspace", ("workspace", "tilt_max_deg")),
    ("Trajectories", ("base_degree", "ee_degree", "base_qp_solver", "speed_fraction", "time_retries",
                      "time_growth")),
    ("Corridor", ("corridor_overlap_radius", "corridor_local_box")),
    ("Verification", ("sample_dt", "gravity")),
)


@dataclass(frozen=True)
class ParamSpec:
    name: str
    kind: str  # "float" | "int" | "choice" | "vec3"
    unit: str  # "" when dimensionless
    help: str
    default: Any
    options: tuple[str, ...] = ()
    step: float = 0.01

    @property
    def label(self) -> str:
        return f"{self.name} [{self.unit}]" if self.unit else self.name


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
    order = [n for _, names in GROUPS for n in names] + [n for n in fields if not any(n in g for _, g in GROUPS)]
    out = []
    for name in order:
        f = fields[name]
        ann = f.annotation
        desc = f.description or ""
        default = getattr(PAPER_PARAMS, name)
        if typing.get_origin(ann) is typing.Literal:
            out.append(ParamSpec(name, "choice", "", desc, default, tuple(typing.get_args(ann))))
        elif ann is int:
            out.append(ParamSpec(name, "int", unit_of(desc), desc, default, step=1))
        elif ann is float:
            out.append(ParamSpec(name, "float", unit_of(desc), desc, default, step=_step(default)))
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
        return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value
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


def set_param(scene: Scene, name: str, value: Any) -> Scene:
    """``scene`` with parameter ``name`` set to ``value`` (the paper's value: no override)."""
    s = spec(name)
    v = _coerce(s, value)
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
    return {n: (tuple(getattr(p, n)) if isinstance(getattr(p, n), tuple) else getattr(p, n))
            for n in Params.model_fields}
