"""Export a plan for a flight stack: a 100 Hz CSV table of base and end-effector states.

Columns: ``t`` [s]; base ``px py pz`` [m], ``vx vy vz`` [m/s], ``ax ay az`` [m/s^2], ``yaw`` [rad];
EE ``ee_px ..``, ``ee_vx ..``, ``ee_ax ..``; joint angles ``q1 q2 q3`` [rad]. The plan's samples
are at ``dt <= 0.01 s``; rows are taken at exactly every 0.01 s by linear interpolation, the last
at the first tick at or after the end (the final rest state).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from .errors import SceneError
from .plan import PLAN_FORMAT
from .scene import atomic_write_text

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


def export_csv(plan_path, csv_path, rate_hz: float = 100.0) -> int:
    """Read a plan file and write its CSV table atomically; returns the row count."""
    plan_path = Path(plan_path)
    try:
        d = json.loads(plan_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise SceneError(str(plan_path), "", f"cannot read plan: {e}") from None
    if not isinstance(d, dict) or d.get("format") != PLAN_FORMAT:
        raise SceneError(str(plan_path), "format", f"not a plan file (expected {PLAN_FORMAT!r})")
    table = table_from_plan_dict(d, rate_hz, str(plan_path))
    try:
        atomic_write_text(csv_path, table_to_csv(table))
    except OSError as e:
        raise SceneError(str(csv_path), "", f"cannot write the CSV: {e.strerror or e}") from None
    return len(table)
