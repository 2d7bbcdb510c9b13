"""Camera presets and the camera that follows the robot: poses computed from the scene, the
robot and the selection, written into viser's per-browser cameras.

A pose is ``position`` and ``look_at`` [m] in the world (z up); viser's orbit controls turn about
``look_at``, so every pose puts it on what the person wants to look at. Fitting a box of half
width ``w`` and half height ``h`` [m] into a view of vertical field of view ``fov`` [rad] and
aspect ``a`` (width / height) takes the distance ``d = margin * max(h, w / a) / tan(fov / 2)``.

Zoom towards the cursor: viser 1.1.1's client builds its ``<CameraControls>`` without
camera-controls' ``dollyToCursor`` and no message or URL parameter sets it, so the wheel always
zooms towards ``look_at``; *Focus selection* and *Follow robot* move ``look_at`` instead.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable

import numpy as np

from planner_core.plan import Plan
from planner_core.scene import Scene

from .robot import robot_pose
from .stage import default_camera

PRESETS = ("Top", "Side", "Iso")
FOV = math.radians(75.0)
"""viser's default vertical field of view, for a browser that has not said its own."""
ASPECT = 16.0 / 10.0
MARGIN = 1.15
"""Room around what is fitted into the view (fraction of its size)."""
FOLLOW_DISTANCE_M = 2.5
"""Following starts at most this far from the robot [m]; then the person's zoom is kept."""
FOLLOW_EVERY_S = 1.0 / 15.0
"""While playing, the followed cameras move at most this often [s] (each move is a message)."""
UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class CameraPose:
    position: np.ndarray  # [m]
    look_at: np.ndarray  # [m]


def fit_distance(half_w: float, half_h: float, fov: float = FOV, aspect: float = ASPECT) -> float:
    """Distance [m] at which a face of half extents ``half_w`` x ``half_h`` [m] fills the view."""
    return MARGIN * max(half_h, half_w / max(aspect, 1e-6)) / math.tan(0.5 * fov)


def preset(scene: Scene, name: str, fov: float = FOV, aspect: float = ASPECT) -> CameraPose:
    """The preset ``name`` of ``PRESETS`` for ``scene``'s room: *Top* looks down on the floor's
    centre from above the ceiling (x to the right, y up the screen), *Side* looks along +y at the
    room's centre from beyond its -y wall, *Iso* is the studio's opening three-quarter view."""
    lo, hi = np.array(scene.bounds.min, float), np.array(scene.bounds.max, float)
    c, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    if name == "Top":
        look = np.array([c[0], c[1], lo[2]])
        d = fit_distance(half[0], half[1], fov, aspect)
        # a hair south of straight down: the orbit controls keep +z up and x to the right
        return CameraPose(np.array([c[0], c[1] - 1e-3 * d, hi[2] + d]), look)
    if name == "Side":
        d = fit_distance(half[0], half[2], fov, aspect)
        return CameraPose(np.array([c[0], lo[1] - d, c[2]]), c)
    if name == "Iso":
        pos, look = default_camera(scene)
        return CameraPose(np.asarray(pos, float), np.asarray(look, float))
    raise ValueError(f"unknown camera preset {name!r} ({', '.join(PRESETS)})")


def _direction(position: np.ndarray, look_at: np.ndarray) -> np.ndarray:
    d = np.asarray(look_at, float) - np.asarray(position, float)
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-9 else np.array([-1.0, 1.0, -0.8]) / math.sqrt(2.64)


def focus(
    position: np.ndarray,
    look_at: np.ndarray,
    center: Iterable[float],
    size: Iterable[float],
    fov: float = FOV,
    aspect: float = ASPECT,
) -> CameraPose:
    """Look at a box (``center``, full edge lengths ``size`` [m]) from the current direction, near
    enough that its bounding sphere fills the view."""
    r = 0.5 * float(np.linalg.norm(np.asarray(tuple(size), float)))
    c = np.asarray(tuple(center), float)
    d = fit_distance(r, r, fov, aspect)
    return CameraPose(c - d * _direction(position, look_at), c)


def follow(
    position: np.ndarray, look_at: np.ndarray, target: np.ndarray, max_distance: float | None
) -> CameraPose:
    """Put ``look_at`` on ``target`` keeping the camera's direction and distance (at most
    ``max_distance`` [m] when given), so the person's orbit and zoom stay as they set them."""
    off = np.asarray(position, float) - np.asarray(look_at, float)
    n = float(np.linalg.norm(off))
    if n < 1e-9:
        off, n = -FOLLOW_DISTANCE_M * _direction(position, look_at), FOLLOW_DISTANCE_M
    if max_distance is not None and n > max_distance:
        off = off * (max_distance / n)
    t = np.asarray(target, float)
    return CameraPose(t + off, t)


def robot_position(plan: Plan | None, t: float) -> np.ndarray | None:
    """The base of the robot as it is drawn at ``t`` [s] (``robot.robot_pose``), or None."""
    pose = robot_pose(plan, t) if plan is not None else None
    return None if pose is None else np.asarray(pose.position, float)


def view_of(camera: Any) -> tuple[np.ndarray, np.ndarray, float, float] | None:
    """``(position, look_at, fov, aspect)`` of a browser's camera, or None before it reported
    one."""
    try:
        return (
            np.array(camera.position, float),
            np.array(camera.look_at, float),
            float(camera.fov) or FOV,
            float(camera.aspect) if camera.image_height else ASPECT,
        )
    except (AssertionError, ZeroDivisionError):  # viser: no camera message yet
        return None


def apply(camera: Any, pose: CameraPose) -> None:
    """Move a browser's camera to ``pose``: z up, then the position, then ``look_at`` (viser's
    position setter drags ``look_at`` along; setting it after pins it)."""
    camera.up_direction = tuple(UP)
    camera.position = tuple(float(x) for x in pose.position)
    camera.look_at = tuple(float(x) for x in pose.look_at)


class Follower:
    """*Follow robot*: while on, every browser's camera looks at the robot as the timeline plays
    or is scrubbed (``View.add_time_listener``), at most every ``FOLLOW_EVERY_S`` while playing."""

    def __init__(
        self,
        clients: Callable[[], Iterable[Any]],
        plan: Callable[[], Plan | None],
        time_now: Callable[[], float],
    ):
        self._clients, self._plan, self._time_now = clients, plan, time_now
        self._lock = threading.Lock()
        self.on = False
        self.moves = 0  # cameras moved (the tests wait on it)
        self._last = 0.0

    def set_on(self, on: bool) -> None:
        """Start (near enough to see the arm: ``FOLLOW_DISTANCE_M``) or stop following."""
        self.on = bool(on)
        if self.on:
            self._move(self._time_now(), FOLLOW_DISTANCE_M)

    def at_time(self, t: float, playing: bool) -> None:
        """The timeline moved to ``t`` [s]: follow it (throttled while playing)."""
        if not self.on:
            return
        now = time.monotonic()
        if playing and now - self._last < FOLLOW_EVERY_S:
            return
        self._last = now
        self._move(t, None)

    def _move(self, t: float, max_distance: float | None) -> None:
        target = robot_position(self._plan(), t)
        if target is None:
            return
        with self._lock:
            for client in list(self._clients()):
                v = view_of(client.camera)
                if v is not None:
                    apply(client.camera, follow(v[0], v[1], target, max_distance))
                    self.moves += 1
