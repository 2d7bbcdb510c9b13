"""Export a plan for a flight stack: a 100 Hz CSV table of base and end-effector states.

Columns: ``t`` [s]; base ``px py pz`` [m], ``vx vy vz`` [m/s], ``ax ay az`` [m/s^2], ``yaw`` [rad];
EE ``ee_px ..``, ``ee_vx ..``, ``ee_ax ..``; joint angles ``q1 q2 q3`` [rad]. The plan's samples
are at ``dt <= 0.01 s``; rows are taken at exactly every 0.01 s by linear interpolation, the last
at the first tick at or after the end (the final rest state).
"""

from __future__ import annotations

import csv
import io

import numpy as np

from .errors import SceneError
from .jsonfile import read_json
from .limits import MAX_PLAN_BYTES
from .output import atomic_write_text
from .plan import PLAN_FORMAT

COLUMNS = (["t"] + [f"{q}{a}" for q in ("p", "v", "a") for a in "xyz"] + ["yaw"]
           + [f"ee_{q}{a}" for q in ("p", "v", "a") for a in "xyz"] + ["q1", "q2", "q3"])
_KEYS = ("base_position", "base_velocity", "base_acceleration", "base_yaw",
         "ee_position", "ee_velocity", "ee_acceleration", "joint_angles")


def table_from_plan_dict(d: dict, rate_hz: float = 100.0, source: str = "<plan>") -> np.ndarray:
    """(rows, 23) array at ``rate_hz`` from a plan file's decoded JSON; rows at exact ticks, the
    last one at or just after the plan's end (holding its final rest state)."""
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
    # Every row on the 100 Hz clock, up to the first tick at or after the end: the plan ends at
    # rest, so that last row holds the final state (interpolation clamps past the end).
    n = int(np.ceil(t[-1] * rate_hz - 1e-9)) + 1
    tt = np.arange(n) / rate_hz
    out = np.column_stack([tt] + [np.interp(tt, t, data[:, j]) for j in range(data.shape[1])])
    return out


def table_to_csv(table: np.ndarray) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for row in table:
        w.writerow([f"{x:.6f}" for x in row])
    return buf.getvalue()


def read_plan_file(plan_path) -> dict:
    """The decoded plan file (``jsonfile.read_json``: a regular file of at most
    ``limits.MAX_PLAN_BYTES``); ``SceneError`` naming the file when it cannot be read or is no plan."""
    source = str(plan_path)
    try:
        d = read_json(plan_path, MAX_PLAN_BYTES, "plan")
    except SceneError as e:
        raise SceneError(source, e.location, f"cannot read plan: {e.problem}") from None
    if not isinstance(d, dict) or d.get("format") != PLAN_FORMAT:
        raise SceneError(source, "format", f"not a plan file (expected {PLAN_FORMAT!r})")
    return d


def csv_text(plan_path, rate_hz: float = 100.0) -> tuple[str, int]:
    """A plan file's CSV table as text, and its row count."""
    table = table_from_plan_dict(read_plan_file(plan_path), rate_hz, str(plan_path))
    return table_to_csv(table), len(table)


def export_csv(plan_path, csv_path, rate_hz: float = 100.0) -> int:
    """Read a plan file and write its CSV table atomically (``output.atomic_write_text``); returns
    the row count."""
    text, rows = csv_text(plan_path, rate_hz)
    try:
        atomic_write_text(csv_path, text)
    except OSError as e:
        raise SceneError(str(csv_path), "", f"cannot write the CSV: {e.strerror or e}") from None
    return rows
