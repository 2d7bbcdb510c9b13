"""Recorded plans: a plan file (``aerial-pnp/plan@1``, docs/plan-format.md) shown as it was
planned. ``aerial-pnp studio --plan PLAN.json`` and *Open plan from computer...* read one here.

A file is read by the verifier's reader (``planner_core.verify.read_plan_file``: the format, the
types and shapes of its samples, manipulations and corridor, and the scene it embeds, validated
as a scene file is), after a first look that names the common mistakes (not JSON, a scene file,
a newer plan format, a refused run that holds no scene). The result is a ``RecordedPlan``: a
``Plan`` whose fields are the file's, plus where it came from, so that the studio draws it as it
draws a planned one and the status can say it is recorded. Nothing here draws or plans.
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np

from planner_core.errors import Failure, SceneError
from planner_core.jsonfile import decode_json, read_text
from planner_core.limits import MAX_PLAN_BYTES
from planner_core.plan import (
    MANIPULATION_ARRAYS,
    PLAN_FORMAT,
    CorridorSpan,
    Manipulation,
    Phase,
    Plan,
    Samples,
    Verification,
)
from planner_core.scene import SCENE_FORMAT
from planner_core.trajectory import PiecewiseBezier

from .files import NO_FILE

READ_ONLY_NOTE = "(read-only until you edit)"


@dataclass(frozen=True)
class RecordedPlan(Plan):
    """A ``Plan`` read from a plan file: ``source`` is the file's name. Its ``to_dict()`` is the
    file's content (the plan file format has no field for where a plan came from)."""

    source: str = ""


def status_note(plan: Plan | None) -> str | None:
    """``recorded plan from FILE (read-only until you edit)`` while ``plan`` is a recorded one."""
    if isinstance(plan, RecordedPlan):
        return f"recorded plan from {plan.source} {READ_ONLY_NOTE}"
    return None


def status_line(line: str, plan: Plan | None) -> str:
    """The status line ``line`` of ``plan``, after the recorded plan's note when it is one."""
    note = status_note(plan)
    return f"{note}; {line}" if note else line


# ----------------------------------------------------------------------------- reading
def read_plan(path: str | os.PathLike[str]) -> RecordedPlan:
    """The plan of the plan file at ``path``; ``SceneError`` naming the file, the field and what
    is wrong otherwise."""
    source = os.fspath(path)
    text = read_text(path, MAX_PLAN_BYTES, "plan")
    d = decode_json(text, source, MAX_PLAN_BYTES, "plan")
    check_plan_dict(d, source)
    return _recorded(d, path, source, Path(path).name)


def parse_plan_upload(name: str, content: bytes) -> RecordedPlan:
    """The plan of an uploaded plan file's bytes; ``SceneError`` naming the upload otherwise."""
    source = f"<upload {name}>"
    d = decode_json(content, source, MAX_PLAN_BYTES, "plan")
    check_plan_dict(d, source)
    with tempfile.TemporaryDirectory(prefix="aerial-pnp-plan-") as folder:
        tmp = Path(folder) / "upload.plan.json"
        tmp.write_bytes(content)  # the verifier's reader reads files
        try:
            return _recorded(d, tmp, source, Path(name).name or "upload")
        except SceneError as e:  # name the upload, not the temporary file
            raise SceneError(source, e.location, e.problem.replace(str(tmp), source)) from None


def check_plan_dict(d: Any, source: str) -> None:
    """Refuse, with a message saying what the file is instead, anything but a plan file of this
    format that holds a scene."""
    if not isinstance(d, dict):
        raise SceneError(source, "", f"not a plan file: a JSON {type(d).__name__}, not an object")
    fmt = d.get("format")
    if fmt == SCENE_FORMAT or (fmt is None and "bounds" in d):
        raise SceneError(
            source,
            "format",
            "this is a scene file, not a plan file: open it with Open from computer... "
            "(a plan file is what Download plan (JSON) or `aerial-pnp plan --out` writes)",
        )
    if isinstance(fmt, str) and fmt.startswith("aerial-pnp/plan@") and fmt != PLAN_FORMAT:
        raise SceneError(
            source,
            "format",
            f"{fmt!r} is a plan format this studio does not read (it reads {PLAN_FORMAT!r}); "
            "plan the scene again with this version",
        )
    if fmt != PLAN_FORMAT:
        raise SceneError(source, "format", f"{fmt!r}: not a plan file ({PLAN_FORMAT!r})")
    if d.get("scene") is None:
        f = d.get("failure")
        failure: dict[str, Any] = f if isinstance(f, dict) else {}
        why = f" (the run refused its scene: {failure['reason']})" if "reason" in failure else ""
        raise SceneError(source, "scene", f"the plan holds no scene, nothing to show{why}")


def _recorded(
    d: dict[str, Any], path: str | os.PathLike[str], source: str, name: str
) -> RecordedPlan:
    from planner_core.verify import read_plan_file

    checked = read_plan_file(path)  # PlanFileError (a SceneError) for a malformed file
    try:
        return plan_from_dict(d, checked.scene, name, checked.params)
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise SceneError(source, "", f"the plan cannot be shown: {e}") from None


# ----------------------------------------------------------------------------- the Plan
def plan_from_dict(d: dict[str, Any], scene, source: str, params=None) -> RecordedPlan:
    """The ``RecordedPlan`` of a plan file's content ``d`` (already checked) on ``scene`` (the
    one it embeds, parsed), ``params`` the scene's planner parameters (default: from it)."""
    stated = dict(d.get("params") or {})
    curve = d.get("base_trajectory")
    return RecordedPlan(
        status=str(d["status"]),
        failure=_failure(d.get("failure")),
        scene=scene,
        params=params if params is not None else scene.planner_params(),
        timings_ms={str(k): float(v) for k, v in (d.get("timings_ms") or {}).items()},
        w_min=_array(stated.get("w_min")),
        w_max=_array(stated.get("w_max")),
        grid_stats=dict(d.get("grid") or {}),
        waypoints=_array(d.get("waypoints")) if d.get("waypoints") else None,
        paths=tuple(np.asarray(q, float) for q in d.get("paths") or ()),
        corridor=tuple(_span(c) for c in d.get("corridor") or ()),
        manipulations=tuple(_manipulation(m) for m in d.get("manipulations") or ()),
        base=None
        if curve is None
        else PiecewiseBezier(
            np.asarray(curve["knots"], float), np.asarray(curve["control_points"], float)
        ),
        samples=_samples(d.get("samples")),
        verification=Verification(d["verification"]) if d.get("verification") else None,
        quality=d.get("quality"),
        no_avoidance=bool(d.get("no_avoidance", False)),
        source=source,
    )


def _array(x: Any) -> np.ndarray | None:
    return None if x is None else np.asarray(x, float)


def _failure(f: Any) -> Failure | None:
    if not f:
        return None
    p = f.get("point")
    point = None if p is None else (float(p[0]), float(p[1]), float(p[2]))
    return Failure(
        str(f["stage"]),
        str(f["reason"]),
        obstacle=f.get("obstacle"),
        task=f.get("task"),
        point=point,
        details=dict(f.get("details") or {}),
    )


def _span(c: dict[str, Any]) -> CorridorSpan:
    return CorridorSpan(
        np.asarray(c["A"], float),
        np.asarray(c["b"], float),
        float(c["t_start"]),
        float(c["t_end"]),
        str(c["kind"]),
        int(c["leg"]),
        c.get("task"),
    )


def _manipulation(m: dict[str, Any]) -> Manipulation:
    known = {f.name for f in dataclasses.fields(Manipulation)} - {"ee_stats"}
    fields = {k: v for k, v in m.items() if k in known}  # a newer writer's extra keys left out
    for k in MANIPULATION_ARRAYS:
        fields[k] = _array(fields.get(k))
    fields["colliding_obstacles"] = tuple(fields.get("colliding_obstacles") or ())
    fields["mirror_points"] = tuple(tuple(p) for p in fields.get("mirror_points") or ())
    fields["collision_stretches"] = tuple(fields.get("collision_stretches") or ())
    return Manipulation(**fields, ee_stats=dict(m.get("ee") or {}))


def _samples(s: dict[str, Any] | None) -> Samples | None:
    if s is None:
        return None

    def arr(key: str) -> np.ndarray | None:
        v = s.get(key)
        if v is None:
            return None
        if key == "joint_angles":  # NaN where the IK had no solution, written as null
            return np.array([[np.nan if x is None else x for x in row] for row in v], float)
        return np.asarray(v, float)

    return Samples(
        dt=float(s["dt"]),
        t=np.asarray(s["t"], float),
        base_position=np.asarray(s["base_position"], float),
        base_velocity=np.asarray(s["base_velocity"], float),
        base_acceleration=np.asarray(s["base_acceleration"], float),
        base_yaw=np.asarray(s["base_yaw"], float),
        ee_position=arr("ee_position"),
        ee_velocity=arr("ee_velocity"),
        ee_acceleration=arr("ee_acceleration"),
        joint_angles=arr("joint_angles"),
        phase=tuple(Phase(p) for p in s.get("phase") or ()),
    )


# ----------------------------------------------------------------------------- opening
class Opener:
    """Opens recorded plans into the working session (``Session.open_recorded``): ``show(plan)``
    delivers one to the renderer (the server's ``Planning.show``). A file that cannot be read is
    refused with its message (``Session.refuse_file``) and changes nothing."""

    def __init__(
        self,
        session: Any,
        show: Callable[[RecordedPlan], object],
        opened: RecordedPlan | None = None,
    ):
        self._session, self._show = session, show
        self.opened = opened  # the last one opened (``aerial-pnp studio --plan``: that one)

    def open(self, plan: RecordedPlan) -> None:
        self.opened = plan
        self._session.open_recorded(plan.scene, lambda: self._show(plan))

    def open_file(self, path: str | os.PathLike[str]) -> bool:
        return self._read(lambda: read_plan(path))

    def open_upload(self, name: str, content: bytes) -> bool:
        return self._read(lambda: parse_plan_upload(name, content))

    def _read(self, read: Callable[[], RecordedPlan]) -> bool:
        try:
            plan = read()
        except SceneError as e:
            self._session.refuse_file(e)
            return False
        self.open(plan)
        return True

    def file_label(self) -> str:
        """The File list's entry while the working scene is the recorded plan's, with no file of
        its own: ``(plan NAME)``; else ``files.NO_FILE``."""
        p, s = self.opened, self._session
        if p is not None and s.scene is p.scene and s.scene_path is None:
            return f"(plan {p.source})"
        return NO_FILE
