"""Exports of a plan: its JSON file (``aerial-pnp/plan@1``), the 100 Hz CSV table for a flight
stack, and a self-contained HTML recording that plays offline from a file.

The recording is drawn by a viser server of its own (a free loopback port, no browser needed):
the scene and the plan are drawn once with the studio's ``LayerDrawer``, then viser's scene
serializer records the robot at ``rate_hz`` with ``insert_sleep`` between poses. ``as_html()``
gives one HTML file with play/pause and a scrub bar. Only the scene is recorded, not the GUI.
"""

from __future__ import annotations

import json
from pathlib import Path

from planner_core.export import table_from_plan_dict, table_to_csv
from planner_core.plan import Plan

RECORDING_HZ = 8.0
RECORDED_LAYERS = (
    "room",
    "obstacles",
    "tasks",
    "start_end",
    "path",
    "approach",
    "base",
    "ee",
    "robot",
    "violations",
)
"""What a reviewer needs; the translucent polyhedra are left out (big and slow in software
WebGL)."""


def plan_json(plan: Plan) -> str:
    return json.dumps(plan.to_dict(), allow_nan=False) + "\n"


def plan_csv(plan: Plan, rate_hz: float = 100.0) -> str:
    """The flight-stack table (``planner_core.export``) of ``plan`` at ``rate_hz``."""
    return table_to_csv(table_from_plan_dict(plan.to_dict(), rate_hz))


def file_stem(plan: Plan, fallback: str = "plan") -> str:
    import re

    t = (plan.scene.title or fallback).split("(")[0].strip().lower()
    return re.sub(r"[^a-z0-9]+", "_", t).strip("_") or fallback


def export(plan: Plan | None, kind: str) -> tuple[str, bytes]:
    """``(file name, content)`` of ``plan`` as ``kind``: "json", "csv" or "html". ``ValueError``
    when there is no plan to export."""
    if plan is None:
        raise ValueError("there is no plan to export yet")
    stem = file_stem(plan)
    if kind == "json":
        return f"{stem}.plan.json", plan_json(plan).encode()
    if kind == "csv":
        return f"{stem}.csv", plan_csv(plan).encode()
    if kind == "html":
        return f"{stem}.html", record_html(plan).encode()
    raise ValueError(f"unknown export {kind!r} (json, csv, html)")


def record_html(
    plan: Plan, rate_hz: float = RECORDING_HZ, layers: tuple[str, ...] = RECORDED_LAYERS
) -> str:
    """A self-contained HTML page replaying ``plan`` (the robot moving along it) in real time,
    which says what it shows: ``recording.record_html``."""
    from .recording import record_html as record  # recording imports this module

    return record(plan, rate_hz, layers)


def write_recording(plan: Plan, path: str | Path, rate_hz: float = RECORDING_HZ) -> int:
    """Write the recording atomically; return its size in bytes (``recording.write_recording``)."""
    from .recording import write_recording as write

    return write(plan, path, rate_hz)
