"""Export a plan for a flight stack: a 100 Hz CSV table of base and end-effector states.

Frame and units: the world frame z-up, read as ENU (x east, y north, z up), or NED with
``frame="ned"`` (x north, y east, z down; yaw from north, clockwise seen from above); SI units.
Columns, in this order (docs/plan-format.md, "The CSV table"): ``t`` [s]; base ``px py pz`` [m],
``vx vy vz`` [m/s], ``ax ay az`` [m/s^2], ``yaw`` [rad]; EE ``ee_px ..``, ``ee_vx ..``,
``ee_ax ..``; joint angles ``q1 q2 q3`` [rad] (body frame: the same in both frames); then,
appended so that readers of the first 23 columns keep working, ``yaw_rate`` [rad/s], ``phase`` (a
code of ``PHASE_CODES``) and ``gripper`` (1 closed, 0 open). The plan's samples are at
``dt <= 0.01 s``; rows are taken at exactly every 0.01 s by linear interpolation, the last at the
first tick at or after the end (the final rest state); ``phase`` is that of the last sample at or
before the row.
"""

from __future__ import annotations

import csv
import io
import math
import os
from typing import Any

import numpy as np

from .errors import SceneError
from .jsonfile import read_json
from .limits import MAX_PLAN_BYTES
from .output import atomic_write_text
from .plan import PLAN_FORMAT

COLUMNS = (
    ["t"]
    + [f"{q}{a}" for q in ("p", "v", "a") for a in "xyz"]
    + ["yaw"]
    + [f"ee_{q}{a}" for q in ("p", "v", "a") for a in "xyz"]
    + ["q1", "q2", "q3"]
    + ["yaw_rate", "phase", "gripper"]
)
_KEYS = (
    "base_position",
    "base_velocity",
    "base_acceleration",
    "base_yaw",
    "ee_position",
    "ee_velocity",
    "ee_acceleration",
    "joint_angles",
)
PHASE_CODES = {
    "flying": 0,
    "approaching": 1,
    "reaching": 2,
    "gripping": 3,
    "retracting": 4,
    "departing": 5,
}
"""The ``phase`` column: the plan's phase names as integers (our planner writes 0, 2, 3, 4; the
others are those the verifier accepts from other planners); -1: the plan states none."""
UNKNOWN_PHASE = -1
FRAMES = ("enu", "ned")
_POSITION_LIKE = [
    slice(1, 4),
    slice(4, 7),
    slice(7, 10),
    slice(11, 14),
    slice(14, 17),
    slice(17, 20),
]
YAW, YAW_RATE, PHASE, GRIPPER = 10, 23, 24, 25
"""Column indices of the table."""


def _phase_codes(s: dict[str, Any], t: np.ndarray, tt: np.ndarray) -> np.ndarray:
    """The phase code of the last sample at or before each row time (-1 where none is stated)."""
    names = s.get("phase")
    if not isinstance(names, list) or len(names) != len(t):
        return np.full(len(tt), UNKNOWN_PHASE, float)
    codes = np.array(
        [PHASE_CODES.get(n, UNKNOWN_PHASE) if isinstance(n, str) else UNKNOWN_PHASE for n in names],
        float,
    )
    i = np.clip(np.searchsorted(t, tt + 1e-9, side="right") - 1, 0, len(t) - 1)
    return codes[i]


def gripper_command(d: dict[str, Any], tt: np.ndarray) -> np.ndarray:
    """1 (closed) or 0 (open) at each time ``tt`` [s]: each task's kind takes effect at its ``t_G``
    (the EE at the object, the grip starts): a pick closes, a place opens. Before the first task
    the gripper is open, or closed when the first task is a place (the robot starts holding it)."""
    ms = [m for m in (d.get("manipulations") or []) if isinstance(m, dict)]
    events: list[tuple[float, float]] = []
    for m in ms:
        try:
            events.append((float(m["t_G"]), 1.0 if m.get("kind") == "pick" else 0.0))
        except (KeyError, TypeError, ValueError):
            continue
    state = 1.0 if ms and ms[0].get("kind") == "place" else 0.0
    out = np.full(len(tt), state)
    for t_g, closed in sorted(events):
        if math.isfinite(t_g):
            out[tt >= t_g - 1e-9] = closed
    return out


def table_from_plan_dict(
    d: dict[str, Any], rate_hz: float = 100.0, source: str = "<plan>", frame: str = "enu"
) -> np.ndarray:
    """(rows, 26) array at ``rate_hz`` from a plan file's decoded JSON, in ``frame`` (``FRAMES``);
    rows at exact ticks, the last one at or just after the plan's end (holding its final rest
    state)."""
    if frame not in FRAMES:
        raise ValueError(f"frame {frame!r}: one of {', '.join(FRAMES)}")
    s = d.get("samples") if isinstance(d, dict) else None
    if not isinstance(s, dict) or "ee_position" not in s or "t" not in s:
        raise SceneError(source, "samples", "the plan has no end-effector samples to export")
    try:
        t = np.asarray(s["t"], float)
        cols = [np.asarray(s[k], dtype=float).reshape(len(t), -1) for k in _KEYS]
        data = np.hstack(cols)
    except (KeyError, ValueError, TypeError) as e:
        raise SceneError(source, "samples", f"malformed samples: {e}") from None
    if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
        raise SceneError(source, "samples.t", "sample times must increase")
    # Yaw rate from the samples (second-order differences of the unwrapped yaw), before resampling.
    yaw_rate = np.gradient(np.unwrap(data[:, 9]), t)
    # Every row on the 100 Hz clock, up to the first tick at or after the end: the plan ends at
    # rest, so that last row holds the final state (interpolation clamps past the end).
    n = int(np.ceil(t[-1] * rate_hz - 1e-9)) + 1
    tt = np.arange(n) / rate_hz
    out = np.column_stack(
        [tt]
        + [np.interp(tt, t, data[:, j]) for j in range(data.shape[1])]
        + [np.interp(tt, t, yaw_rate), _phase_codes(s, t, tt), gripper_command(d, tt)]
    )
    return to_ned(out) if frame == "ned" else out


def to_ned(table: np.ndarray) -> np.ndarray:
    """The table read in NED: ``(x, y, z)_NED = (y, x, -z)_ENU`` for every position, velocity and
    acceleration, ``yaw_NED = pi/2 - yaw_ENU`` wrapped into (-pi, pi], the yaw rate negated."""
    out = table.copy()
    for sl in _POSITION_LIKE:
        x, y, z = table[:, sl].T
        out[:, sl] = np.column_stack([y, x, -z])
    out[:, YAW] = np.pi - np.mod(np.pi - (np.pi / 2 - table[:, YAW]), 2 * np.pi)
    out[:, YAW_RATE] = -table[:, YAW_RATE]
    return out


def header_comment(frame: str = "enu") -> str:
    """The ``#`` lines ``table_to_csv(..., comment=True)`` begins with."""
    axes = (
        "ENU: world frame z-up, x east, y north, z up; yaw from x (east), counter-clockwise"
        if frame == "enu"
        else "NED: x north, y east, z down; yaw from north, clockwise seen from above"
    )
    codes = ", ".join(f"{v} {k}" for k, v in PHASE_CODES.items())
    return (
        f"# aerial-pnp plan table; frame {axes}\n"
        "# units: s, m, m/s, m/s^2, rad, rad/s; q1..q3: Delta arm joint angles (body frame); "
        f"phase: {codes}, {UNKNOWN_PHASE} unknown; gripper: 1 closed, 0 open\n"
    )


def table_to_csv(table: np.ndarray, frame: str = "enu", comment: bool = True) -> str:
    """The table as CSV: the header row (``COLUMNS``), then one row per tick; ``phase`` and
    ``gripper`` as integers. ``comment`` (the default): ``header_comment(frame)`` first, so the
    file states its frame; without it, row 0 is the header."""
    buf = io.StringIO()
    if comment:
        buf.write(header_comment(frame))
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for row in table:
        w.writerow(
            [f"{x:.6f}" for x in row[:PHASE]] + [f"{int(row[PHASE])}", f"{int(row[GRIPPER])}"]
        )
    return buf.getvalue()


def read_plan_file(plan_path: str | os.PathLike[str]) -> dict[str, Any]:
    """The decoded plan file (``jsonfile.read_json``: a regular file of at most
    ``limits.MAX_PLAN_BYTES``); ``SceneError`` naming the file when it cannot be read or is no
    plan."""
    source = str(plan_path)
    try:
        d = read_json(plan_path, MAX_PLAN_BYTES, "plan")
    except SceneError as e:
        raise SceneError(source, e.location, f"cannot read plan: {e.problem}") from None
    if not isinstance(d, dict) or d.get("format") != PLAN_FORMAT:
        raise SceneError(source, "format", f"not a plan file (expected {PLAN_FORMAT!r})")
    return d


def csv_text(
    plan_path: str | os.PathLike[str],
    rate_hz: float = 100.0,
    frame: str = "enu",
    comment: bool = True,
    plan: dict[str, Any] | None = None,
) -> tuple[str, int]:
    """A plan file's CSV table as text, and its row count; ``plan``: the file already read
    (``read_plan_file``), ``plan_path`` then only names it in messages."""
    d = read_plan_file(plan_path) if plan is None else plan
    table = table_from_plan_dict(d, rate_hz, str(plan_path), frame)
    return table_to_csv(table, frame, comment), len(table)


def export_csv(
    plan_path: str | os.PathLike[str],
    csv_path: str | os.PathLike[str],
    rate_hz: float = 100.0,
    frame: str = "enu",
    comment: bool = True,
) -> int:
    """Read a plan file and write its CSV table atomically (``output.atomic_write_text``); returns
    the row count."""
    text, rows = csv_text(plan_path, rate_hz, frame, comment)
    try:
        atomic_write_text(csv_path, text)
    except OSError as e:
        raise SceneError(str(csv_path), "", f"cannot write the CSV: {e.strerror or e}") from None
    return rows
