"""Export a plan for a log viewer: an MCAP file (Foxglove; the ROS 2 bag format) of the robot's
poses over time and the scene around it.

Every message is JSON (message encoding ``json``) of a Foxglove message type, its schema that
type's JSON Schema (schema encoding ``jsonschema``, named ``foxglove.<Type>``: ``SCHEMAS``), so that
Foxglove draws it natively. Frame ``world``: the plan's world frame, z up; metres, radians in the
quaternions (``x, y, z, w``). Time: the plan's time ``t`` [s] as ``round(t * 1e9)`` nanoseconds from
0 (not the Unix epoch), for the log time, the publish time and every ``timestamp`` field. The
channels (``TOPICS``, docs/plan-format.md, "The MCAP export"):

- ``/base/pose``, ``/ee/pose`` (``PoseInFrame``), one per sample: the base at ``base_position``
  with the flatness attitude ``R_B`` of ``frames.flatness_attitude`` (yaw only when the plan has
  no ``base_acceleration``); the end effector at ``ee_position`` with the same attitude (a Delta
  arm's platform stays parallel to its base).
- ``/tf`` (``FrameTransforms``), one per sample: ``world -> base`` and ``base -> ee``
  (``R_B^T (p_E - p_B)``), so that panels can follow either frame.
- ``/paths/base``, ``/paths/ee`` (``PosesInFrame``), one at t = 0: every sampled pose, the whole
  flown path of each.
- ``/scene/obstacles`` (``SceneUpdate``), at t = 0: one entity per obstacle, id
  ``obstacle/<name>``: a box as a cube, a mesh as a triangle list (its file read again, where the
  plan's scene says: ``mesh_dir``, else the plan file's folder), and its name.
- ``/scene/astar`` (``SceneUpdate``), at t = 0: the pruned A* polylines, one line strip per leg.
- ``/scene/corridor`` (``SceneUpdate``): each corridor span as a triangle mesh of ``A x <= b``
  (``Polytope.mesh``), published at its ``t_start`` with a lifetime of ``t_end - t_start``: only
  the polyhedron the base is held in is shown. ``/scene/corridor_all``: every span at t = 0, for
  good. Ids ``corridor/<index>``.
"""

from __future__ import annotations

import io
import json
import logging
import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import __version__
from .errors import SceneError
from .frames import flatness_attitude, yaw_matrices
from .plan import PLAN_FORMAT

log = logging.getLogger(__name__)

FRAME = "world"
BASE_FRAME, EE_FRAME = "base", "ee"
_NS = 1_000_000_000


# --------------------------------------------------------------------------- the Foxglove schemas
# JSON Schemas of the Foxglove message types used here, field for field as Foxglove defines them
# (docs.foxglove.dev, "Message schemas"); the viewer recognises a type by the schema's name.


def _obj(title: str, props: dict[str, Any]) -> dict[str, Any]:
    return {"title": title, "type": "object", "properties": props, "required": list(props)}


def _arr(items: dict[str, Any]) -> dict[str, Any]:
    return {"type": "array", "items": items}


def _enum(title: str, *names: str) -> dict[str, Any]:
    return {"title": title, "oneOf": [{"title": n, "const": i} for i, n in enumerate(names)]}


_NUM, _BOOL, _STR = {"type": "number"}, {"type": "boolean"}, {"type": "string"}
_UINT = {"type": "integer", "minimum": 0}
_NSEC = {"type": "integer", "minimum": 0, "maximum": _NS - 1}
_TIME = {"title": "time", "type": "object", "properties": {"sec": _UINT, "nsec": _NSEC}}
_DURATION = {
    "title": "duration",
    "type": "object",
    "properties": {"sec": {"type": "integer"}, "nsec": _NSEC},
}
_XYZ = {"x": _NUM, "y": _NUM, "z": _NUM}
_VECTOR3, _POINT3 = _obj("foxglove.Vector3", _XYZ), _obj("foxglove.Point3", _XYZ)
_QUATERNION = _obj("foxglove.Quaternion", {**_XYZ, "w": _NUM})
_POSE = _obj("foxglove.Pose", {"position": _VECTOR3, "orientation": _QUATERNION})
_COLOR = _obj("foxglove.Color", {"r": _NUM, "g": _NUM, "b": _NUM, "a": _NUM})
_SCENE_ENTITY = _obj(
    "foxglove.SceneEntity",
    {
        "timestamp": _TIME,
        "frame_id": _STR,
        "id": _STR,
        "lifetime": _DURATION,
        "frame_locked": _BOOL,
        "metadata": _arr(_obj("foxglove.KeyValuePair", {"key": _STR, "value": _STR})),
        "arrows": _arr(
            _obj(
                "foxglove.ArrowPrimitive",
                {
                    "pose": _POSE,
                    "shaft_length": _NUM,
                    "shaft_diameter": _NUM,
                    "head_length": _NUM,
                    "head_diameter": _NUM,
                    "color": _COLOR,
                },
            )
        ),
        "cubes": _arr(
            _obj("foxglove.CubePrimitive", {"pose": _POSE, "size": _VECTOR3, "color": _COLOR})
        ),
        "spheres": _arr(
            _obj("foxglove.SpherePrimitive", {"pose": _POSE, "size": _VECTOR3, "color": _COLOR})
        ),
        "cylinders": _arr(
            _obj(
                "foxglove.CylinderPrimitive",
                {
                    "pose": _POSE,
                    "size": _VECTOR3,
                    "bottom_scale": _NUM,
                    "top_scale": _NUM,
                    "color": _COLOR,
                },
            )
        ),
        "lines": _arr(
            _obj(
                "foxglove.LinePrimitive",
                {
                    "type": _enum("foxglove.LineType", "LINE_STRIP", "LINE_LOOP", "LINE_LIST"),
                    "pose": _POSE,
                    "thickness": _NUM,
                    "scale_invariant": _BOOL,
                    "points": _arr(_POINT3),
                    "color": _COLOR,
                    "colors": _arr(_COLOR),
                    "indices": _arr(_UINT),
                },
            )
        ),
        "triangles": _arr(
            _obj(
                "foxglove.TriangleListPrimitive",
                {
                    "pose": _POSE,
                    "points": _arr(_POINT3),
                    "color": _COLOR,
                    "colors": _arr(_COLOR),
                    "indices": _arr(_UINT),
                },
            )
        ),
        "texts": _arr(
            _obj(
                "foxglove.TextPrimitive",
                {
                    "pose": _POSE,
                    "billboard": _BOOL,
                    "font_size": _NUM,
                    "scale_invariant": _BOOL,
                    "color": _COLOR,
                    "text": _STR,
                },
            )
        ),
        "models": _arr(
            _obj(
                "foxglove.ModelPrimitive",
                {
                    "pose": _POSE,
                    "scale": _VECTOR3,
                    "color": _COLOR,
                    "override_color": _BOOL,
                    "url": _STR,
                    "media_type": _STR,
                    "data": {"type": "string", "contentEncoding": "base64"},
                },
            )
        ),
    },
)
_FRAME_TRANSFORM = _obj(
    "foxglove.FrameTransform",
    {
        "timestamp": _TIME,
        "parent_frame_id": _STR,
        "child_frame_id": _STR,
        "translation": _VECTOR3,
        "rotation": _QUATERNION,
    },
)
SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.PoseInFrame": _obj(
        "foxglove.PoseInFrame", {"timestamp": _TIME, "frame_id": _STR, "pose": _POSE}
    ),
    "foxglove.PosesInFrame": _obj(
        "foxglove.PosesInFrame", {"timestamp": _TIME, "frame_id": _STR, "poses": _arr(_POSE)}
    ),
    "foxglove.FrameTransforms": _obj(
        "foxglove.FrameTransforms", {"transforms": _arr(_FRAME_TRANSFORM)}
    ),
    "foxglove.SceneUpdate": _obj(
        "foxglove.SceneUpdate",
        {
            "deletions": _arr(
                _obj(
                    "foxglove.SceneEntityDeletion",
                    {
                        "timestamp": _TIME,
                        "type": _enum("foxglove.SceneEntityDeletionType", "MATCHING_ID", "ALL"),
                        "id": _STR,
                    },
                )
            ),
            "entities": _arr(_SCENE_ENTITY),
        },
    ),
}
TOPICS = {
    "/base/pose": "foxglove.PoseInFrame",
    "/ee/pose": "foxglove.PoseInFrame",
    "/tf": "foxglove.FrameTransforms",
    "/paths/base": "foxglove.PosesInFrame",
    "/paths/ee": "foxglove.PosesInFrame",
    "/scene/obstacles": "foxglove.SceneUpdate",
    "/scene/astar": "foxglove.SceneUpdate",
    "/scene/corridor": "foxglove.SceneUpdate",
    "/scene/corridor_all": "foxglove.SceneUpdate",
}
"""Topic -> schema name, in the order the channels are registered."""

OBSTACLE_COLORS = {
    "obstacle": (0.55, 0.57, 0.62, 0.9),
    "screen": (0.45, 0.62, 0.85, 0.5),
    "support": (0.60, 0.47, 0.33, 0.9),
}
CORRIDOR_COLORS = {
    "moving": (0.20, 0.55, 0.95, 0.18),
    "approach": (0.95, 0.60, 0.15, 0.22),
    "manipulation": (0.25, 0.80, 0.35, 0.25),
}
_OTHER_COLOR = (0.7, 0.7, 0.7, 0.3)


# --------------------------------------------------------------------------- message pieces


def stamp(t: float) -> int:
    """Plan time ``t`` [s] as nanoseconds from 0."""
    return int(round(t * _NS))


def _time(ns: int) -> dict[str, int]:
    return {"sec": ns // _NS, "nsec": ns % _NS}


_Vector = Sequence[float] | NDArray[np.float64]
"""A point, vector or quaternion: a sequence of numbers or an array."""


def _xyz(p: _Vector) -> dict[str, float]:
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}


def _quat(q: _Vector) -> dict[str, float]:
    return {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])}


def _pose(p: _Vector, q: _Vector = (0.0, 0.0, 0.0, 1.0)) -> dict[str, Any]:
    return {"position": _xyz(p), "orientation": _quat(q)}


def _color(c: Sequence[float]) -> dict[str, float]:
    return dict(zip("rgba", map(float, c)))


def _yaw_quat(yaw: np.ndarray) -> np.ndarray:
    """Quaternions ``(n, 4)`` (``x, y, z, w``) of rotations about z by ``yaw`` [rad]."""
    yaw = np.asarray(yaw, float)
    z = np.zeros_like(yaw)
    return np.column_stack([z, z, np.sin(yaw / 2), np.cos(yaw / 2)])


def _entity(
    ns: int,
    eid: str,
    lifetime_ns: int = 0,
    metadata: dict[str, str] | None = None,
    **primitives: list[dict[str, Any]],
) -> dict[str, Any]:
    """A ``SceneEntity`` in ``world``, every primitive list present (empty unless given)."""
    e: dict[str, Any] = {
        "timestamp": _time(ns),
        "frame_id": FRAME,
        "id": eid,
        "lifetime": _time(lifetime_ns),
        "frame_locked": False,
        "metadata": [{"key": k, "value": v} for k, v in (metadata or {}).items()],
    }
    for kind in (
        "arrows",
        "cubes",
        "spheres",
        "cylinders",
        "lines",
        "triangles",
        "texts",
        "models",
    ):
        e[kind] = primitives.pop(kind, [])
    if primitives:
        raise TypeError(f"unknown primitives {sorted(primitives)}")
    return e


# --------------------------------------------------------------------------- reading the plan


def _array(source: str, where: str, value: Any, n: int | None, width: int | None) -> np.ndarray:
    """``value`` as finite floats of shape ``(n,)`` (``width`` None) or ``(n, width)``."""
    if value is None:
        raise SceneError(source, where, "missing")
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SceneError(source, where, "not an array of numbers") from None
    shape_ok = (
        a.ndim == (1 if width is None else 2)
        and (width is None or a.shape[1] == width)
        and (n is None or a.shape[0] == n)
    )
    if not shape_ok:
        want = f"({n if n is not None else 'n'}{'' if width is None else f', {width}'})"
        raise SceneError(source, where, f"shape {a.shape}, expected {want}")
    if not np.all(np.isfinite(a)):
        raise SceneError(source, where, "has a value that is not a finite number")
    return a


def _samples(d: dict[str, Any], source: str) -> dict[str, np.ndarray]:
    """The samples the export needs, checked: ``t`` [s] (from >= 0, increasing), ``base_position``,
    ``ee_position`` [m], ``base_yaw`` [rad], ``R_B`` (n, 3, 3)."""
    s = d.get("samples")
    if not isinstance(s, dict):
        raise SceneError(source, "samples", "the plan has no samples to export")
    t = _array(source, "samples.t", s["t"], None, None)
    if len(t) < 1 or t[0] < 0 or np.any(np.diff(t) <= 0):
        raise SceneError(source, "samples.t", "sample times must start at 0 or later and increase")
    n = len(t)
    out = {
        "t": t,
        "base_position": _array(source, "samples.base_position", s["base_position"], n, 3),
        "base_yaw": _array(source, "samples.base_yaw", s["base_yaw"], n, None),
        "ee_position": _array(source, "samples.ee_position", s["ee_position"], n, 3),
    }
    if s.get("base_acceleration") is not None:
        acc = _array(source, "samples.base_acceleration", s["base_acceleration"], n, 3)
        out["R_B"] = flatness_attitude(acc, out["base_yaw"], _gravity(d))
    else:  # another planner's plan without accelerations: the yaw is all that is known
        out["R_B"] = yaw_matrices(out["base_yaw"])
    return out


def _gravity(d: dict[str, Any]) -> float:
    """The plan's ``params.gravity`` [m/s^2] where it states a usable one, else the default."""
    g = (d.get("params") or {}).get("gravity") if isinstance(d.get("params"), dict) else None
    if isinstance(g, (int, float)) and not isinstance(g, bool) and math.isfinite(g) and g > 0:
        return float(g)
    from .params import Params

    return Params().gravity


def _quaternions(R: np.ndarray) -> np.ndarray:
    """``(n, 4)`` quaternions ``x, y, z, w`` (``w >= 0``) of rotation matrices ``(n, 3, 3)``."""
    from scipy.spatial.transform import Rotation

    q = Rotation.from_matrix(R).as_quat()
    return np.where(q[:, 3:4] < 0, -q, q)


# --------------------------------------------------------------------------- the messages


def _label(at: Any, name: str) -> dict[str, Any]:
    """A white billboard label ``name`` at the point ``at`` [m]."""
    return {
        "pose": _pose(at),
        "billboard": True,
        "font_size": 14.0,
        "scale_invariant": True,
        "color": _color((1, 1, 1, 1)),
        "text": name,
    }


def _triangles(points: np.ndarray, faces: np.ndarray, color: Any) -> dict[str, Any]:
    """A triangle list of the world ``points`` (n, 3) [m] and ``faces`` (m, 3), in one colour."""
    return {
        "pose": _pose((0, 0, 0)),
        "points": [_xyz(p) for p in points],
        "color": _color(color),
        "colors": [],
        "indices": faces.reshape(-1).tolist(),
    }


def _mesh_entity(
    scene: dict[str, Any], i: int, o: dict[str, Any], source: str
) -> dict[str, Any] | None:
    """The entity of a mesh obstacle: its triangles in the world and a label; ``None`` (with a
    warning) when its file cannot be read, holds another mesh than the plan's, or its pose is not
    numbers."""
    from .meshes import world_vertices

    fields = _mesh_fields(scene, o, source)
    if fields is None:
        log.warning(
            "%s: scene.obstacles[%d]: not a mesh obstacle (name, mesh, position, yaw_deg, scale): "
            "not exported",
            source,
            i,
        )
        return None
    path, position, yaw, name, kind, scale = fields
    g = _read_plan_mesh(source, i, o, path)
    if g is None:
        return None
    W = world_vertices(g, position, yaw, scale)
    label = [
        0.5 * (W[:, 0].min() + W[:, 0].max()),
        0.5 * (W[:, 1].min() + W[:, 1].max()),
        W[:, 2].max() + 0.1,
    ]
    return _entity(
        0,
        f"obstacle/{name}",
        metadata={"name": name, "kind": str(kind), "mesh": str(o["mesh"])},
        triangles=[_triangles(W, g.faces, OBSTACLE_COLORS.get(kind, _OTHER_COLOR))],
        texts=[_label(label, name)],
    )


def _mesh_fields(
    scene: dict[str, Any], o: dict[str, Any], source: str
) -> tuple[str, np.ndarray, float, str, Any, np.ndarray] | None:
    """A mesh obstacle's file path (resolved as the scene does, against ``mesh_dir`` and the plan
    file's folder), position [m], yaw [rad], name, kind and scale (3,); ``None`` if one is not
    of its kind."""
    from .scene import mesh_path

    try:
        mesh_dir = scene.get("mesh_dir") if isinstance(scene.get("mesh_dir"), str) else None
        base = (
            os.path.dirname(os.path.abspath(source)) if not source.startswith("<") else os.getcwd()
        )
        path = mesh_path(str(o["mesh"]), mesh_dir, base)
        position = np.asarray(o["position"], float)
        yaw, name, kind = (
            math.radians(float(o.get("yaw_deg", 0.0))),
            str(o["name"]),
            o.get("kind", "obstacle"),
        )
        scale = np.broadcast_to(np.asarray(o.get("scale", 1.0), float), (3,))
        if position.shape != (3,) or not (np.all(np.isfinite(position)) and np.all(scale > 0)):
            raise ValueError
    except (KeyError, TypeError, ValueError):
        return None
    return path, position, yaw, name, kind, scale


def _read_plan_mesh(source: str, i: int, o: dict[str, Any], path: str) -> Any:
    """The mesh at ``path`` if it reads and is the plan's (its ``digest``, when given, agrees);
    else ``None``, with a warning."""
    from .meshes import MeshError, read_mesh

    try:
        g = read_mesh(path)
    except MeshError as e:
        log.warning("%s: scene.obstacles[%d]: %s: %s: not exported", source, i, path, e.problem)
        return None
    if o.get("digest") not in (None, g.digest):
        log.warning(
            "%s: scene.obstacles[%d]: %s holds another mesh than the plan's (its digest differs): "
            "not exported",
            source,
            i,
            path,
        )
        return None
    return g


def _obstacle_entities(d: dict[str, Any], source: str) -> list[dict[str, Any]]:
    """One entity per obstacle of the plan's scene: a box as a cube, a mesh as its triangles
    (``_mesh_entity``), each with a label; what is neither is skipped with a warning."""
    scene_value = d.get("scene")
    scene: dict[str, Any] = scene_value if isinstance(scene_value, dict) else {}
    out: list[dict[str, Any]] = []
    for i, o in enumerate(scene.get("obstacles") or []):
        if isinstance(o, dict) and "mesh" in o:
            e = _mesh_entity(scene, i, o, source)
        else:
            e = _box_entity(i, o, source)
        if e is not None:
            out.append(e)
    return out


def _box_entity(i: int, o: Any, source: str) -> dict[str, Any] | None:
    """The entity of a box obstacle: a cube turned by its yaw about z and a label 0.1 m above
    its top; ``None`` (with a warning) when it is not a box."""
    try:
        center, size = np.asarray(o["center"], float), np.asarray(o["size"], float)
        yaw, name, kind = (
            math.radians(float(o.get("yaw_deg", 0.0))),
            str(o["name"]),
            o.get("kind", "obstacle"),
        )
        if center.shape != (3,) or size.shape != (3,):
            raise ValueError
    except (KeyError, TypeError, ValueError):
        log.warning(
            "%s: scene.obstacles[%d]: not a box (name, center, size, yaw_deg): not exported",
            source,
            i,
        )
        return None
    q = _yaw_quat(np.array([yaw]))[0]
    label = center + [0.0, 0.0, size[2] / 2 + 0.1]
    return _entity(
        0,
        f"obstacle/{name}",
        metadata={"name": name, "kind": str(kind)},
        cubes=[
            {
                "pose": _pose(center, q),
                "size": _xyz(size),
                "color": _color(OBSTACLE_COLORS.get(kind, _OTHER_COLOR)),
            }
        ],
        texts=[_label(label, name)],
    )


def _astar_entities(d: dict[str, Any], source: str) -> list[dict[str, Any]]:
    """The pruned A* polyline of each leg, as a line strip."""
    paths = d.get("paths") or []
    if not isinstance(paths, list):
        raise SceneError(source, "paths", "not a list of polylines")
    out: list[dict[str, Any]] = []
    for i, leg in enumerate(paths):
        pts = _array(source, f"paths[{i}]", leg, None, 3)
        out.append(
            _entity(
                0,
                f"astar/{i}",
                metadata={"leg": str(i)},
                lines=[
                    {
                        "type": 0,
                        "pose": _pose((0, 0, 0)),
                        "thickness": 0.02,
                        "scale_invariant": False,
                        "points": [_xyz(p) for p in pts],
                        "color": _color((1.0, 0.85, 0.1, 1.0)),
                        "colors": [],
                        "indices": [],
                    }
                ],
            )
        )
    return out


def _corridor_entities(
    d: dict[str, Any], source: str, smp: dict[str, np.ndarray]
) -> list[tuple[int, dict[str, Any]]]:
    """``(t_start [ns], entity)`` for each corridor span: its mesh and its window as lifetime."""
    from .polytope import Polytope

    spans = d.get("corridor") or []
    if not isinstance(spans, list):
        raise SceneError(source, "corridor", "not a list of spans")
    out: list[tuple[int, dict[str, Any]]] = []
    for i, c in enumerate(spans):
        where = f"corridor[{i}]"
        if not isinstance(c, dict):
            raise SceneError(source, where, "not an object")
        A = _array(source, f"{where}.A", c.get("A"), None, 3)
        b = _array(source, f"{where}.b", c.get("b"), len(A), None)
        t0, t1 = _window(source, where, c)
        # The base samples of the span's window lie in it (the verifier checks so): their mean is a
        # free interior point for qhull, which saves the Chebyshev LP.
        inside = smp["base_position"][(smp["t"] >= t0) & (smp["t"] <= t1)]
        try:
            v, faces = Polytope(A, b).mesh(inside.mean(axis=0) if len(inside) else None)
        except ValueError as e:
            log.warning("%s: %s: not exported (%s)", source, where, e)
            continue
        kind = str(c.get("kind", ""))
        meta = {"kind": kind, "t_start": f"{t0:.6f}", "t_end": f"{t1:.6f}"}
        meta.update({k: str(c[k]) for k in ("leg", "task") if c.get(k) is not None})
        ns0 = stamp(t0)
        # lifetime 0 would mean "for good": a span of no duration still lasts 1 ns
        triangles = _triangles(v, faces, CORRIDOR_COLORS.get(kind, _OTHER_COLOR))
        entity = _entity(ns0, f"corridor/{i}", max(stamp(t1) - ns0, 1), meta, triangles=[triangles])
        out.append((ns0, entity))
    return out


def _window(source: str, where: str, c: dict[str, Any]) -> tuple[float, float]:
    """A corridor span's window ``(t_start, t_end)`` [s]: finite numbers, ``0 <= t_start <=
    t_end``, else ``SceneError`` at ``where``."""
    try:
        t0, t1 = float(c["t_start"]), float(c["t_end"])
    except (KeyError, TypeError, ValueError):
        raise SceneError(source, where, "t_start and t_end must be numbers") from None
    if not (math.isfinite(t0) and math.isfinite(t1) and 0 <= t0 <= t1):
        raise SceneError(source, where, f"window [{t0}, {t1}] s: finite, from 0 or later, in order")
    return t0, t1


def mcap_messages(
    d: dict[str, Any], source: str = "<plan>"
) -> list[tuple[str, int, dict[str, Any]]]:
    """``(topic, time [ns], message)`` of a plan file's decoded JSON, in time order (``TOPICS``)."""
    smp = _samples(d, source)
    q = _quaternions(smp["R_B"])
    pb, pe = smp["base_position"], smp["ee_position"]
    msgs: list[tuple[str, int, dict[str, Any]]] = [
        ("/paths/base", 0, _path_message(pb, q)),
        ("/paths/ee", 0, _path_message(pe, q)),
        ("/scene/obstacles", 0, {"deletions": [], "entities": _obstacle_entities(d, source)}),
        ("/scene/astar", 0, {"deletions": [], "entities": _astar_entities(d, source)}),
    ]
    corridor = _corridor_entities(d, source, smp)
    forever = [{**e, "timestamp": _time(0), "lifetime": _time(0)} for _, e in corridor]
    msgs.append(("/scene/corridor_all", 0, {"deletions": [], "entities": forever}))
    msgs += [("/scene/corridor", t, {"deletions": [], "entities": [e]}) for t, e in corridor]
    msgs += _sample_messages(smp, q)
    msgs.sort(key=lambda m: m[1])  # stable: at equal times the order above
    return msgs


def _path_message(p: np.ndarray, q: np.ndarray) -> dict[str, Any]:
    """A whole path at time 0: the poses of positions ``p`` (n, 3) [m] and rotations ``q``
    (n, 4) ``xyzw``."""
    return {"timestamp": _time(0), "frame_id": FRAME, "poses": [_pose(a, r) for a, r in zip(p, q)]}


def _sample_messages(
    smp: dict[str, np.ndarray], q: np.ndarray
) -> list[tuple[str, int, dict[str, Any]]]:
    """Per sample: the base's and the EE's pose in the world, and the transforms world -> base
    -> EE (the EE in the base frame: ``R_B^T (p_E - p_B)``, its rotation the identity)."""
    pb, pe = smp["base_position"], smp["ee_position"]
    rel = np.einsum("nji,nj->ni", smp["R_B"], pe - pb)  # R_B^T (p_E - p_B)
    msgs: list[tuple[str, int, dict[str, Any]]] = []
    for k, t in enumerate(stamp(t) for t in smp["t"]):
        stamp_k = _time(t)
        msgs.append(
            ("/base/pose", t, {"timestamp": stamp_k, "frame_id": FRAME, "pose": _pose(pb[k], q[k])})
        )
        msgs.append(
            ("/ee/pose", t, {"timestamp": stamp_k, "frame_id": FRAME, "pose": _pose(pe[k], q[k])})
        )
        base = {
            "timestamp": stamp_k,
            "parent_frame_id": FRAME,
            "child_frame_id": BASE_FRAME,
            "translation": _xyz(pb[k]),
            "rotation": _quat(q[k]),
        }
        ee = {
            "timestamp": stamp_k,
            "parent_frame_id": BASE_FRAME,
            "child_frame_id": EE_FRAME,
            "translation": _xyz(rel[k]),
            "rotation": _quat((0.0, 0.0, 0.0, 1.0)),
        }
        msgs.append(("/tf", t, {"transforms": [base, ee]}))
    return msgs


def mcap_bytes(d: dict[str, Any], source: str = "<plan>") -> tuple[bytes, int]:
    """The MCAP file of a plan file's decoded JSON (zstd chunks, with a summary and indexes), and
    its message count. Metadata record ``aerial-pnp``: the exporter, the plan's status, frame and
    time."""
    from mcap.writer import Writer

    msgs = mcap_messages(d, source)
    buf = io.BytesIO()
    w = Writer(buf)
    w.start(profile="", library=f"aerial-pnp {__version__}")
    schema_ids = {
        name: w.register_schema(name=name, encoding="jsonschema", data=json.dumps(s).encode())
        for name, s in SCHEMAS.items()
    }
    channels = {
        topic: w.register_channel(topic=topic, message_encoding="json", schema_id=schema_ids[name])
        for topic, name in TOPICS.items()
    }
    w.add_metadata(
        "aerial-pnp",
        {
            "exporter": f"aerial-pnp {__version__}",
            "plan_format": str(d.get("format", PLAN_FORMAT)),
            "status": str(d.get("status")),
            "source": source,
            "frame": f"{FRAME}: z up; metres; quaternions x, y, z, w",
            "time": "plan time t [s] as round(t * 1e9) ns from 0 (not the Unix epoch)",
        },
    )
    for seq, (topic, t, m) in enumerate(msgs):
        w.add_message(
            channels[topic],
            log_time=t,
            publish_time=t,
            sequence=seq,
            data=json.dumps(m, separators=(",", ":"), allow_nan=False).encode(),
        )
    w.finish()  # type: ignore[no-untyped-call]  # mcap leaves ``Writer.finish`` unannotated
    return buf.getvalue(), len(msgs)
