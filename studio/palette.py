"""Colours of the studio, written once (RGB, uint8). The browser tests classify pixels with these.

Hue families are kept apart so that each layer can be recognised in a render: the corridor is
teal, the manipulation polyhedra violet, the approach (hover points, directions, tubes) lime green,
the base trajectory a blue-to-magenta ramp (speed), the end-effector trajectory an orange-to-yellow
ramp, the collision model yellow, failures and collisions pure red.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


def rgb(r: int, g: int, b: int) -> np.ndarray:
    return np.array([r, g, b], dtype=np.uint8)


ROOM_EDGES = rgb(120, 120, 120)
GRID_CELL = rgb(215, 215, 215)
GRID_SECTION = rgb(170, 170, 170)

OBSTACLE = {
    "obstacle": rgb(150, 140, 130),
    "screen": rgb(125, 138, 160),
    "support": rgb(135, 120, 100),
}
OBJECT = rgb(235, 120, 20)
TARGET = rgb(30, 140, 60)
YAW_ARROW = rgb(40, 40, 40)
START = rgb(20, 40, 150)
END = rgb(90, 90, 90)

PATH = rgb(70, 70, 70)
WAYPOINT = rgb(70, 70, 70)
CORRIDOR = rgb(0, 170, 140)
CORRIDOR_OPACITY = 0.10
MANIPULATION = rgb(150, 60, 210)
MANIPULATION_OPACITY = 0.30
APPROACH = rgb(100, 190, 20)  # hover point, the way in, the approach tubes
DEPART = rgb(50, 115, 10)  # depart point, the way out
APPROACH_OPACITY = 0.22

# Speed ramps: slow -> fast.
BASE_SLOW, BASE_FAST = rgb(30, 60, 235), rgb(235, 30, 150)
EE_SLOW, EE_FAST = rgb(245, 110, 0), rgb(240, 210, 0)
NO_AVOIDANCE = rgb(120, 120, 120)
GHOST_BASE, GHOST_EE = rgb(140, 190, 215), rgb(225, 185, 175)  # the previous plan, faint

FAILURE = rgb(230, 0, 0)
SELECTION = rgb(0, 200, 255)  # the selected item's outline (cyan: no layer draws it)
COLLISION = rgb(230, 0, 0)
MIRROR = rgb(255, 0, 170)

BODY = rgb(55, 55, 60)
ROTOR_DISK = rgb(120, 150, 190)
ARM_UPPER = rgb(20, 20, 20)
ARM_LOWER = rgb(100, 100, 100)
GRIPPER = rgb(200, 150, 0)
GRIPPER_CLOSED = rgb(220, 60, 0)
SHAPE = rgb(250, 200, 0)
SHAPE_OPACITY = 0.22
SPHERE_OPACITY = 0.12  # the flying sphere of the collision model

DIM_TOWARDS = rgb(225, 225, 225)
DIM_MIX = 0.6  # fraction of DIM_TOWARDS in a dimmed colour
DIM_OPACITY = 0.45  # factor on the opacity of dimmed meshes


def dim(color: np.ndarray, amount: float = DIM_MIX) -> np.ndarray:
    """``color`` (..., 3) moved ``amount`` of the way to the light grey of dimmed layers."""
    c = np.asarray(color, dtype=float)
    return np.round((1.0 - amount) * c + amount * DIM_TOWARDS.astype(float)).astype(np.uint8)


def ramp(lo: np.ndarray, hi: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Colours (n, 3) uint8 interpolated from ``lo`` (s = 0) to ``hi`` (s = 1)."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)[..., None]
    return np.round((1.0 - s) * lo.astype(float) + s * hi.astype(float)).astype(np.uint8)


def u8(color) -> np.ndarray:
    return np.asarray(color, dtype=np.uint8)


def rgb_tuple(color) -> tuple[int, int, int]:
    """A colour as the ``(r, g, b)`` ints viser's meshes and boxes take."""
    return tuple(int(x) for x in np.asarray(color).reshape(3))  # type: ignore[return-value]


def shade(dimmed: bool) -> Callable[[np.ndarray], np.ndarray]:
    """The colour function of a layer: ``dim`` for a superseded plan, else the colour as it is."""
    return dim if dimmed else u8


def solid_colors(n_segments: int, color: np.ndarray) -> np.ndarray:
    """Per-vertex colours (n, 2, 3) uint8 of ``n_segments`` line segments in one ``color``."""
    return np.broadcast_to(u8(color), (n_segments, 2, 3)).copy()


# ----------------------------------------------------------------------------- the legend
AXIS_X, AXIS_Y, AXIS_Z = rgb(215, 85, 70), rgb(60, 160, 60), rgb(70, 130, 230)
"""The axes triad at the room's corner (kept off the failure red and the speed ramps, which the
browser tests classify)."""


@dataclass(frozen=True)
class Swatch:
    """One line of the legend: what layer ``layer`` draws in ``colors`` (one, or a few drawn
    side by side), as ``look`` ("line", "ball", "ring", "box", "translucent", "text"), called
    ``words`` for people, and what it means."""

    layer: str
    colors: tuple[np.ndarray, ...]
    look: str
    words: str
    meaning: str


LEGEND: tuple[Swatch, ...] = (
    Swatch("room", (ROOM_EDGES,), "line", "grey lines", "room bounds and floor grid"),
    Swatch(
        "room",
        (AXIS_X, AXIS_Y, AXIS_Z),
        "line",
        "red, green, blue",
        "x, y, z axes at the room's corner",
    ),
    Swatch("obstacles", (OBSTACLE["obstacle"],), "box", "grey-brown box", "obstacle"),
    Swatch("obstacles", (OBSTACLE["screen"],), "translucent", "blue-grey pane", "screen"),
    Swatch("obstacles", (OBSTACLE["support"],), "box", "brown box", "support"),
    Swatch(
        "obstacles",
        (SELECTION,),
        "line",
        "cyan outline",
        "the selected item (click one; Escape deselects)",
    ),
    Swatch("tasks", (OBJECT,), "box", "orange box", "object to pick"),
    Swatch("tasks", (TARGET,), "box", "green pad", "target to place on"),
    Swatch("tasks", (YAW_ARROW,), "line", "black arrow", "the base's yaw at the task"),
    Swatch("start_end", (START,), "ball", "blue ball", "start"),
    Swatch("start_end", (END,), "ring", "grey ring", "end"),
    Swatch("path", (PATH,), "line", "dark grey line", "A* path (dots: its waypoints)"),
    Swatch("corridor", (CORRIDOR,), "line", "teal lines", "safe flight corridor (cell edges)"),
    Swatch("corridor_faces", (CORRIDOR,), "translucent", "teal", "safe flight corridor's faces"),
    Swatch("manipulation", (MANIPULATION,), "translucent", "violet", "manipulation polyhedra"),
    Swatch("approach", (APPROACH,), "ball", "lime ball, arrow", "hover point, the way in"),
    Swatch("approach", (DEPART,), "ring", "dark green ring, arrow", "depart point, the way out"),
    Swatch("approach_tubes", (APPROACH,), "translucent", "lime", "approach tubes"),
    Swatch("base", (BASE_SLOW, BASE_FAST), "line", "blue to magenta", "base trajectory"),
    Swatch("ee", (EE_SLOW, EE_FAST), "line", "orange to yellow", "end-effector trajectory"),
    Swatch(
        "collision_model",
        (SHAPE,),
        "translucent",
        "yellow",
        "collision model now (sphere r_S, or rotor disk + shape)",
    ),
    Swatch("collision", (COLLISION,), "line", "red line", "arm meets an obstacle"),
    Swatch("collision", (MIRROR,), "ball", "pink", "mirror points, avoided obstacles"),
    Swatch("no_avoidance", (NO_AVOIDANCE,), "line", "grey line", "end-effector, no avoidance"),
    Swatch("no_avoidance", (COLLISION,), "line", "red line", "where it hits (labelled)"),
    Swatch("ghost", (GHOST_BASE,), "line", "pale blue line", "previous plan's base trajectory"),
    Swatch("ghost", (GHOST_EE,), "line", "pale salmon line", "previous plan's end-effector"),
    Swatch("robot", (BODY, ROTOR_DISK), "box", "dark body, blue disk", "robot, rotor disk"),
    Swatch("robot", (GRIPPER, GRIPPER_CLOSED), "line", "gold / red-orange", "gripper open / shut"),
    Swatch("violations", (FAILURE,), "ball", "red ball", "failed verifier check (named)"),
    Swatch("labels", (), "text", "labels", "names of obstacles and tasks"),
)
"""The legend, top to bottom (``studio.legend`` writes it for the visible layers)."""

SPEED_RAMPS: tuple[tuple[str, np.ndarray, np.ndarray], ...] = (
    ("base", BASE_SLOW, BASE_FAST),
    ("ee", EE_SLOW, EE_FAST),
)
"""The layers coloured by speed (*Speed as colour*): their slow and fast colours."""


def hex_color(color) -> str:
    """``#rrggbb`` of an RGB colour."""
    return "#" + "".join(f"{int(x):02x}" for x in np.asarray(color).reshape(3))
