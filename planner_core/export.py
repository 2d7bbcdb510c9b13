"""Export a plan for a flight stack: a 100 Hz CSV table of base and end-effector states.

Columns: ``t`` [s]; base ``px py pz`` [m], ``vx vy vz`` [m/s], ``ax ay az`` [m/s^2], ``yaw`` [rad];
EE ``ee_px ..``, ``ee_vx ..``, ``ee_ax ..``; joint angles ``q1 q2 q3`` [rad]. The plan's samples
are at ``dt <= 0.01 s``; rows are taken at exactly every 0.01 s by linear interpolation.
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


def table_from_plan_dict(d: dict, rate_hz: float = 100.0) -> np.ndarray:
    """(rows, 23) array at ``rate_hz`` from a plan file's decoded JSON."""
    s = d.get("samples")
    if not s or "ee_position" not in s:
        raise SceneError("<plan>", "samples", "the plan has no end-effector samples to export")
    t = np.asarray(s["t"], float)
    cols = [np.asarray(s[k], dtype=float).reshape(len(t), -1) for k in _KEYS]
    data = np.hstack(cols)
    tt = np.arange(0.0, t[-1] + 1e-9, 1.0 / rate_hz)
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
    except (OSError, json.JSONDecodeError) as e:
        raise SceneError(str(plan_path), "", f"cannot read plan: {e}") from None
    if d.get("format") != PLAN_FORMAT:
        raise SceneError(str(plan_path), "format", f"not a plan file (expected {PLAN_FORMAT!r})")
    table = table_from_plan_dict(d, rate_hz)
    atomic_write_text(csv_path, table_to_csv(table))
    return len(table)
