"""The stage every studio view stands on: a viser server's scene set up the same way for the live
studio and for the offline recordings (z up, no environment map, a sky and a sun, a three-quarter
camera on the room), and viser's banner kept off the terminal."""

from __future__ import annotations

import contextlib
import io
import math
from typing import Iterator

import numpy as np

from planner_core.scene import Scene


@contextlib.contextmanager
def quiet(on: bool = True) -> Iterator[None]:
    """Within the block, nothing printed reaches standard output (viser prints a banner)."""
    if not on:
        yield
        return
    with contextlib.redirect_stdout(io.StringIO()):
        yield


def default_camera(scene: Scene) -> tuple[np.ndarray, np.ndarray]:
    """A three-quarter view of the room: from the +x, -y side, above, looking at its centre."""
    lo, hi = np.array(scene.bounds.min), np.array(scene.bounds.max)
    c = 0.5 * (lo + hi)
    ext = hi - lo
    look = np.array([c[0], c[1], lo[2] + 0.35 * ext[2]])
    pos = look + 0.78 * np.array(
        [1.0 * ext[0], -0.5 * ext[1], 0.8 * ext[2] + 0.3 * max(ext[0], ext[1])]
    )
    return pos, look


def look_wxyz(direction: np.ndarray) -> tuple[float, float, float, float]:
    """A quaternion turning +z into ``direction`` (for the directional light)."""
    d = np.asarray(direction, float)
    d /= np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    axis = np.cross(z, d)
    s = np.linalg.norm(axis)
    if s < 1e-9:
        return (1.0, 0.0, 0.0, 0.0)
    ang = math.atan2(s, float(z @ d))
    axis /= s
    return (math.cos(ang / 2), *(math.sin(ang / 2) * axis))


def set_up(server, scene: Scene) -> None:
    """Z up, a hemisphere light and a sun instead of the environment map, the camera on
    ``scene``."""
    sc = server.scene
    sc.set_up_direction("+z")
    sc.configure_environment_map(None)
    sc.add_light_hemisphere(
        "/lights/sky", sky_color=(255, 255, 255), ground_color=(150, 150, 160), intensity=2.2
    )
    sc.add_light_directional(
        "/lights/sun",
        color=(255, 255, 255),
        intensity=1.2,
        wxyz=look_wxyz(np.array([0.6, -0.4, -1.0])),
        cast_shadow=False,
    )
    pos, look = default_camera(scene)
    server.initial_camera.position = tuple(pos)
    server.initial_camera.look_at = tuple(look)
    server.initial_camera.up = (0.0, 0.0, 1.0)
