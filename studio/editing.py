"""Edits of a scene: every edit builds a *new* ``Scene`` from ``scene_to_dict(scene)`` and validates
it again with ``parse_scene``, so an invalid edit raises ``SceneError`` and the caller keeps the
scene it had. Also the transform gizmos that turn drags into edits; the undo history is
``history.History`` (importable from here too).

Edit targets are named as on the command line (``--edit NAME=x,y,z``):

- ``start``, ``end``: the robot's start and end positions [m];
- ``task-N``: the N-th task of the scene, counted from 0 (its ``position``, the object or target);
- any obstacle's ``name``: the obstacle's ``center`` [m].

The three reserved words win over an obstacle of the same name.
"""

from __future__ import annotations

import math
import re
import threading
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from planner_core.errors import SceneError
from planner_core.scene import Scene, normalise_yaw_deg, parse_scene, scene_to_dict

from . import room
from .history import History as History  # re-exported: the studio imports it from here

EDIT_SOURCE = "<edit>"
DEFAULT_OBSTACLE_SIZE = (0.4, 0.4, 0.4)


class EditError(ValueError):
    """An edit that names nothing in the scene, or whose numbers cannot be read."""


@dataclass(frozen=True)
class Target:
    """What an edit name refers to: ``kind`` in start/end/task/obstacle, ``index`` for the last
    two."""

    name: str
    kind: str
    index: int | None = None

    @property
    def has_yaw(self) -> bool:
        return self.kind in ("task", "obstacle")


_TASK_RE = re.compile(r"^task-(\d+)$")


def edit_names(scene: Scene) -> list[str]:
    """Every name an edit may use, in drawing order."""
    return (
        ["start", "end"]
        + [f"task-{i}" for i in range(len(scene.tasks))]
        + [o.name for o in scene.obstacles]
    )


def resolve(scene: Scene, name: str) -> Target:
    """The target of ``name`` in ``scene``; ``EditError`` listing the valid names otherwise."""
    if name in ("start", "end"):
        return Target(name, name)
    m = _TASK_RE.match(name)
    if m:
        i = int(m.group(1))
        if i < len(scene.tasks):
            return Target(name, "task", i)
        raise EditError(
            f"no task {name!r}: the scene has {len(scene.tasks)} task(s)"
            + (f" (task-0 .. task-{len(scene.tasks) - 1})" if scene.tasks else "")
        )
    for i, o in enumerate(scene.obstacles):
        if o.name == name:
            return Target(name, "obstacle", i)
    raise EditError(f"unknown name {name!r}; valid names: {', '.join(edit_names(scene))}")


def position_of(scene: Scene, name: str) -> np.ndarray:
    """The current position [m] of the edit target ``name``."""
    t = resolve(scene, name)
    if t.kind == "start":
        return np.array(scene.start, float)
    if t.kind == "end":
        return np.array(scene.end, float)
    assert t.index is not None  # a task or an obstacle has one
    p = scene.tasks[t.index].position if t.kind == "task" else scene.obstacles[t.index].center
    return np.array(p, float)


def yaw_deg_of(scene: Scene, name: str) -> float:
    t = resolve(scene, name)
    if t.index is None:  # start and end have no yaw
        return 0.0
    items = scene.tasks if t.kind == "task" else scene.obstacles
    return float(items[t.index].yaw_deg)


def _vec3(xyz: Sequence[float] | np.ndarray, what: str) -> list[float]:
    try:
        v = [float(x) for x in xyz]
    except (TypeError, ValueError):
        raise EditError(f"{what} must be three numbers, got {xyz!r}") from None
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise EditError(f"{what} must be three finite numbers, got {xyz!r}")
    return v


def _reparse(d: dict[str, Any]) -> Scene:
    return parse_scene(d, EDIT_SOURCE)


def _yaw(yaw_deg: Any, name: str) -> float:
    """A typed or dragged yaw [deg] as the same direction in (-180, 180] (-1e6 is 80)."""
    try:
        y = float(yaw_deg)
    except (TypeError, ValueError):
        raise EditError(
            f"the yaw of {name!r} must be a number of degrees, got {yaw_deg!r}"
        ) from None
    if not math.isfinite(y):
        raise EditError(f"the yaw of {name!r} must be a finite number of degrees")
    return round(normalise_yaw_deg(y), 6)


def move(
    scene: Scene, name: str, xyz: Sequence[float] | np.ndarray, yaw_deg: float | None = None
) -> Scene:
    """``scene`` with ``name`` moved to ``xyz`` [m] (and turned to ``yaw_deg`` where it has a yaw).

    Raises ``EditError`` for an unknown name or bad numbers, ``SceneError`` when the edited scene
    does not validate (e.g. the point leaves the room)."""
    t = resolve(scene, name)
    p = _vec3(xyz, f"the position of {name!r}")
    d = scene_to_dict(scene)
    if t.kind in ("start", "end"):
        d[t.kind] = p
    elif t.kind == "task":
        d["tasks"][t.index]["position"] = p
    elif "mesh" not in d["obstacles"][t.index]:
        d["obstacles"][t.index]["center"] = p
    if yaw_deg is not None and t.has_yaw:
        key = "tasks" if t.kind == "task" else "obstacles"
        d[key][t.index]["yaw_deg"] = _yaw(yaw_deg, name)
    if t.kind != "obstacle":
        return _reparse(d)
    assert t.index is not None  # an obstacle has one
    new = _place_mesh(d, t.index, p) if "mesh" in d["obstacles"][t.index] else _reparse(d)
    return room.check_in_room(scene, new, name, "center", EDIT_SOURCE)


def _place_mesh(d: dict[str, Any], i: int, p: list[float]) -> Scene:
    """A mesh obstacle stands where its file's frame is (``position``); its gizmo, at the centre of
    its bounding box. The frame is shifted so that this centre lands on ``p`` [m]."""
    c = np.array(_reparse(d).obstacles[i].center)
    d["obstacles"][i]["position"] = [
        float(x) for x in np.round(np.array(d["obstacles"][i]["position"]) + p - c, 9)
    ]
    return _reparse(d)


def resize(scene: Scene, name: str, size: Sequence[float]) -> Scene:
    """``scene`` with obstacle ``name`` given full edge lengths ``size`` [m]."""
    t = resolve(scene, name)
    if t.kind != "obstacle":
        raise EditError(f"{name!r} is not an obstacle; only obstacles have a size")
    d = scene_to_dict(scene)
    if "mesh" in d["obstacles"][t.index]:
        raise EditError(
            f'{name!r} is a mesh obstacle: its size is its mesh\'s times its scale; change "scale" '
            "in the scene file"
        )
    d["obstacles"][t.index]["size"] = _vec3(size, f"the size of {name!r}")
    return room.check_in_room(scene, _reparse(d), name, "size", EDIT_SOURCE)


def set_yaw(scene: Scene, name: str, yaw_deg: float) -> Scene:
    t = resolve(scene, name)
    if not t.has_yaw:
        raise EditError(f"{name!r} has no yaw")
    return move(scene, name, position_of(scene, name), yaw_deg)


def _fresh_name(scene: Scene, stem: str) -> str:
    taken = {o.name for o in scene.obstacles}
    stem = re.sub(r"-\d+$", "", stem) or "obstacle"
    k = 1
    while f"{stem}-{k}" in taken:
        k += 1
    return f"{stem}-{k}"


def add_obstacle(
    scene: Scene,
    center: Sequence[float] | None = None,
    size: Sequence[float] = DEFAULT_OBSTACLE_SIZE,
    kind: str = "obstacle",
) -> tuple[Scene, str]:
    """``scene`` with a new box obstacle (at the room's centre unless ``center`` is given) and its
    name."""
    lo, hi = np.array(scene.bounds.min), np.array(scene.bounds.max)
    c = (
        _vec3(center, "the centre")
        if center is not None
        else [float(x) for x in np.round((lo + hi) / 2, 3)]
    )
    name = _fresh_name(scene, "box")
    d = scene_to_dict(scene)
    d["obstacles"].append(
        {"name": name, "center": c, "size": _vec3(size, "the size"), "yaw_deg": 0.0, "kind": kind}
    )
    return room.check_in_room(scene, _reparse(d), name, "size", EDIT_SOURCE), name


def remove_obstacle(scene: Scene, name: str) -> Scene:
    t = resolve(scene, name)
    if t.kind != "obstacle":
        raise EditError(f"{name!r} is not an obstacle; only obstacles can be removed")
    d = scene_to_dict(scene)
    del d["obstacles"][t.index]
    return _reparse(d)


def duplicate_obstacle(
    scene: Scene, name: str, offset: Sequence[float] | None = None
) -> tuple[Scene, str]:
    """``scene`` with a copy of obstacle ``name`` shifted by ``offset`` [m] (default: one edge
    length along x, else -x, y or -y: the first where the whole copy stays in the room), and the
    copy's name."""
    t = resolve(scene, name)
    if t.kind != "obstacle":
        raise EditError(f"{name!r} is not an obstacle; only obstacles can be duplicated")
    assert t.index is not None  # an obstacle has one
    o = scene.obstacles[t.index]
    if offset is None:
        sx, sy = max(o.size[0], 0.1) + 0.1, max(o.size[1], 0.1) + 0.1
        shifts: list[tuple[float, ...]] = [
            (sx, 0.0, 0.0),
            (-sx, 0.0, 0.0),
            (0.0, sy, 0.0),
            (0.0, -sy, 0.0),
        ]
    else:
        shifts = [tuple(_vec3(offset, "the offset"))]
    new = _fresh_name(scene, o.name)
    first: SceneError | None = None
    for shift in shifts:
        d = scene_to_dict(scene)
        src = d["obstacles"][t.index]
        key = "position" if "mesh" in src else "center"  # a mesh moves with its frame
        c = np.round(np.array(src[key]) + shift, 6)
        d["obstacles"].insert(t.index + 1, {**src, "name": new, key: [float(x) for x in c]})
        try:
            return room.check_in_room(scene, _reparse(d), new, "center", EDIT_SOURCE), new
        except SceneError as e:
            first = first or e
    raise first  # type: ignore[misc]


def parse_edit_arg(text: str) -> tuple[str, tuple[float, float, float]]:
    """``"NAME=x,y,z"`` -> ``(NAME, (x, y, z))``; ``EditError`` in words otherwise."""
    if "=" not in text:
        raise EditError(f"edit {text!r} must look like NAME=x,y,z")
    name, _, rest = text.rpartition("=")
    name = name.strip()
    if not name:
        raise EditError(f"edit {text!r} has no name before '='")
    parts = [p.strip() for p in rest.split(",")]
    if len(parts) != 3:
        raise EditError(f"edit {text!r}: expected three numbers x,y,z after '=', got {len(parts)}")
    try:
        xyz = tuple(float(p) for p in parts)
    except ValueError:
        raise EditError(f"edit {text!r}: {rest!r} are not three numbers") from None
    if not all(math.isfinite(x) for x in xyz):
        raise EditError(f"edit {text!r}: the numbers must be finite")
    return name, xyz  # type: ignore[return-value]


# ----------------------------------------------------------------------------- gizmos
def yaw_to_wxyz(yaw: float) -> tuple[float, float, float, float]:
    return (math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0))


def wxyz_to_yaw(wxyz: Sequence[float]) -> float:
    """Yaw [rad] of a quaternion ``wxyz`` (the heading of its rotated x axis in the xy plane)."""
    w, x, y, z = (float(v) for v in wxyz)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _node_key(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]", "_", name)


GizmoCallback = Callable[[str, str, np.ndarray, float | None, Any], None]
"""``(edit name, phase "start"/"update"/"end", position [m], yaw [deg] or None, client)``."""


class Gizmos:
    """The transform gizmo of the selected target (``selected(scene)``: an edit name or None;
    without it, one per target), in step with the scene; ``on_sync(scene, name)`` draws what goes
    with it (the highlight, under ``ROOT``: *Edit gizmos* hides both). ``scale`` [m], or a function
    of the scene.

    A gizmo drag calls ``on_drag(name, phase, position, yaw_deg, client)``; the studio turns it
    into an edit. Gizmos being dragged are never moved from Python (that would fight the mouse)."""

    ROOT = "/gizmos"

    def __init__(
        self,
        scene_api,
        on_drag: GizmoCallback,
        scale: float | Callable[[Scene], float] = 0.3,
        selected: Callable[[Scene], str | None] | None = None,
        on_sync: Callable[[Scene, str | None], None] | None = None,
    ):
        self._api = scene_api
        self._on_drag = on_drag
        self._scale = scale
        self._selected, self.on_sync = selected, on_sync
        self._handles: dict[str, Any] = {}  # edit name -> handle
        self._made: dict[str, tuple[bool, float]] = {}  # edit name -> (has a yaw, scale)
        self.dragging: set[str] = set()
        self._lock = threading.RLock()
        self.root = scene_api.add_frame(self.ROOT, show_axes=False)

    def handle(self, name: str):
        return self._handles.get(name)

    def names(self) -> list[str]:
        return sorted(self._handles)

    def sync(self, scene: Scene, force: bool = False) -> None:
        """Create, move or remove gizmos so that the selection (or every target) has one."""
        with self._lock:
            sel = self._selected(scene) if self._selected is not None else None
            wanted = edit_names(scene) if self._selected is None else [sel] if sel else []
            for name in list(self._handles):
                if name not in wanted:
                    self._handles.pop(name).remove()
                    self._made.pop(name, None)
                    self.dragging.discard(name)
            for name in wanted:
                self._sync_one(scene, name, force)
            if self.on_sync is not None:
                self.on_sync(scene, sel)

    def _sync_one(self, scene: Scene, name: str, force: bool) -> None:
        t = resolve(scene, name)
        pos = position_of(scene, name)
        wxyz = yaw_to_wxyz(math.radians(yaw_deg_of(scene, name)))
        scale = self._scale(scene) if callable(self._scale) else self._scale
        h = self._handles.get(name)
        if h is None or (self._made.get(name) != (t.has_yaw, scale) and name not in self.dragging):
            if h is not None:
                h.remove()
            self._handles[name] = self._make(name, t, pos, wxyz, scale)
            self._made[name] = (t.has_yaw, scale)
        elif force or name not in self.dragging:
            if not np.allclose(h.position, pos, atol=1e-9):
                h.position = pos
            if t.has_yaw and not np.allclose(h.wxyz, wxyz, atol=1e-9):
                h.wxyz = wxyz

    def _make(self, name: str, t: Target, pos: np.ndarray, wxyz, scale: float) -> Any:
        # Translation on all axes; yaw only (rotation about z) where the target has one.
        h = self._api.add_transform_controls(
            f"{self.ROOT}/{_node_key(name)}",
            scale=scale,
            disable_rotations=not t.has_yaw,
            depth_test=False,
            line_width=3.0,
            rotation_limits=((0.0, 0.0), (0.0, 0.0), (-1000.0, 1000.0)),
            position=pos,
            wxyz=wxyz if t.has_yaw else (1.0, 0.0, 0.0, 0.0),
        )

        @h.on_update
        def _(event, name=name, yawable=t.has_yaw) -> None:
            g = event.target
            yaw = math.degrees(wxyz_to_yaw(g.wxyz)) if yawable else None
            if event.phase == "start":
                self.dragging.add(name)
            try:
                self._on_drag(name, event.phase, np.array(g.position, float), yaw, event.client)
            finally:
                if event.phase == "end":
                    self.dragging.discard(name)

        return h

    def set_visible(self, visible: bool) -> None:
        self.root.visible = visible
