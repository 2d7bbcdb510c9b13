"""The limits of the scene file (planner_core.limits, planner_core.jsonfile, docs/scene-format.md).

Each case is a finding of issue 17 or a limit of the table in docs/scene-format.md: ``check``
(and ``plan``, which loads the same way) must exit 2 with one line naming the file, the field
(where there is one) and the limit, and never reach the planner.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import threading
from pathlib import Path

import pytest

from planner_core import limits
from planner_core.cli import EXIT_INVALID, EXIT_OK, main
from planner_core.errors import SceneError
from planner_core.jsonfile import read_json
from planner_core.params import Params
from planner_core.scene import load_scene, normalise_yaw_deg, parse_scene, scene_to_dict

REPO = Path(__file__).resolve().parent.parent
RETRIEVAL = REPO / "scenes" / "aerial_retrieval.json"


def _base() -> dict:
    return json.loads(RETRIEVAL.read_text(encoding="utf-8"))


def _run(argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()


def _refused(path: Path, location: str, *words: str, command: str = "check") -> str:
    rc, stdout, stderr = _run([command, str(path)])
    assert rc == EXIT_INVALID, stdout + stderr
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    line = lines[0]
    prefix = f"aerial-pnp: {path}: {location}: " if location else f"aerial-pnp: {path}: "
    assert line.startswith(prefix), line
    for w in words:
        assert w in line, line
    return line


def _write(tmp_path: Path, content, name: str = "scene.json") -> Path:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content if isinstance(content, str) else json.dumps(content), encoding="utf-8")
    return p


# --------------------------------------------------------------------------- finding 3: the loader


@pytest.mark.parametrize("command", ["check", "plan"])
def test_bounds_of_1e308_are_refused_not_an_overflow(command, tmp_path):
    d = _base()
    d["bounds"] = {"min": [-1e308, -3.0, 0.0], "max": [1e308, 3.0, 3.0]}
    _refused(
        _write(tmp_path, d), "bounds.min[0]", "greater than or equal to -1000", command=command
    )


@pytest.mark.parametrize("command", ["check", "plan"])
def test_a_resolution_of_5e_324_is_refused_not_an_overflow(command, tmp_path):
    d = _base()
    d["resolution"] = 5e-324
    _refused(_write(tmp_path, d), "resolution", "greater than or equal to 0.01", command=command)


@pytest.mark.parametrize("depth", [2_000, 100_000])
def test_deep_nesting_is_refused_not_a_recursion_error(depth, tmp_path):
    _refused(
        _write(tmp_path, "[" * depth + "]" * depth), "", "nested deeper than the limit of 32 levels"
    )


def test_deep_nesting_in_a_field_names_the_field(tmp_path):
    text = json.dumps(_base())[:-1] + ', "title": ' + "[" * 40 + "]" * 40 + "}"
    _refused(_write(tmp_path, text), "title" + "[0]" * 31, "nested deeper")


def test_a_5000_digit_integer_is_refused_not_a_value_error(tmp_path):
    text = json.dumps(_base()).replace('"resolution": 0.1', '"resolution": ' + "1" * 5000)
    _refused(
        _write(tmp_path, text), "resolution", "an integer of 5,000 digits", "limit of 30 digits"
    )


def test_a_float_literal_beyond_float64_is_refused_with_its_field(tmp_path):
    text = json.dumps(_base()).replace('"resolution": 0.1', '"resolution": 1e999')
    _refused(_write(tmp_path, text), "resolution", "finite number", "1e999")


def test_dev_zero_is_refused_without_reading_it():
    _refused(Path("/dev/zero"), "", "cannot read file: it is a device, not a regular file")


def test_a_named_pipe_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "scene.json"
    os.mkfifo(fifo)
    result = []
    t = threading.Thread(target=lambda: result.append(_run(["check", str(fifo)])), daemon=True)
    t.start()
    t.join(10)
    assert not t.is_alive(), "check blocked on a named pipe"
    rc, _, stderr = result[0]
    assert rc == EXIT_INVALID and "it is a named pipe, not a regular file" in stderr


def test_a_file_over_the_size_limit_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(limits, "MAX_SCENE_BYTES", 1000)
    _refused(_write(tmp_path, _base()), "", "bytes, beyond the limit of 1,000 for a scene file")


def test_the_size_limit_is_20_mb(tmp_path):
    p = _write(tmp_path, '{"title": "' + "x" * (limits.MAX_SCENE_BYTES + 1) + '"}')
    _refused(p, "", "20,000,0", "beyond the limit")


@pytest.mark.parametrize("title", ["\ud800", "ok\udfff"])
def test_a_lone_surrogate_in_the_title_is_refused(title, tmp_path):
    d = _base()
    d["title"] = title
    line = _refused(_write(tmp_path, json.dumps(d)), "title", "lone UTF-16 surrogate")
    line.encode("utf-8")  # the message itself prints


def test_a_lone_surrogate_in_a_key_is_refused(tmp_path):
    d = _base()
    d["\ud800"] = 1
    _refused(_write(tmp_path, json.dumps(d)), "\\ud800", "lone UTF-16 surrogate")


def test_a_lone_surrogate_in_the_title_no_longer_crashes_plan(tmp_path):
    d = _base()
    d["title"] = "\ud800"
    _refused(_write(tmp_path, json.dumps(d)), "title", "surrogate", command="plan")


@pytest.mark.parametrize(
    "name,value,words",
    [
        ("collision_max_iterations", "5", ["valid integer", "'5'"]),
        ("collision_max_iterations", 5.0, ["valid integer"]),
        ("base_helps_candidates", True, ["valid integer"]),
        ("speed_fraction", "0.5", ["valid number", "'0.5'"]),
        ("tau_C", "0.6", ["valid number"]),
        ("time_growth", "1.3", ["valid number"]),
        ("base_degree", "7", ["valid integer"]),
    ],
)
def test_strings_are_refused_in_params(name, value, words, tmp_path):
    d = _base()
    d["params"] = {name: value}
    _refused(_write(tmp_path, d), f"params.{name}", *words)


def test_control_characters_in_a_name_are_refused(tmp_path):
    d = _base()
    d["obstacles"][0]["name"] = "two\nlines"
    _refused(_write(tmp_path, d), "obstacles[0].name", "control characters", "'two\\nlines'")


def test_an_unknown_key_with_a_form_feed_stays_on_one_line(tmp_path):
    d = _base()
    d["\x0cormat"] = 1
    _refused(_write(tmp_path, d), "\\x0cormat", "unknown field")


# -------------------------------------------------------- finding 4: what the planner cannot afford


@pytest.mark.parametrize(
    "mutate,location,words",
    [
        (lambda d: d["params"].update(t_grip=1e4), "params.t_grip", ["less than or equal to 60"]),
        (
            lambda d: d["params"].update(t_grip=0.0),
            "params.t_grip",
            ["greater than or equal to 0.01"],
        ),
        (
            lambda d: d["obstacles"][0].update(size=[1e30, 1.0, 1.0]),
            "obstacles[0].size[0]",
            ["less than or equal to 2000"],
        ),
        (
            lambda d: d["tasks"][0].update(yaw_deg=1e308),
            "tasks[0].yaw_deg",
            ["less than or equal to 3600"],
        ),
        (
            lambda d: d["obstacles"][0].update(yaw_deg=-1e6),
            "obstacles[0].yaw_deg",
            ["greater than or equal to -3600"],
        ),
        (
            lambda d: d["params"].update(base_v_max=1e9),
            "params.base_v_max",
            ["less than or equal to 20"],
        ),
        (
            lambda d: d["params"].update(sample_dt=1e-9),
            "params.sample_dt",
            ["greater than or equal to 0.005"],
        ),
        (
            lambda d: d["params"].update(collision_sample_dt=1e-9),
            "params.collision_sample_dt",
            ["0.001"],
        ),
        (lambda d: d["params"].update(base_a_max=12.0), "params.base_a_max", ["below gravity"]),
        (lambda d: d.update(start=[0.0, 0.0, 1e4]), "start[2]", ["less than or equal to 1000"]),
    ],
    ids=[
        "t_grip 1e4",
        "t_grip 0",
        "size 1e30",
        "task yaw 1e308",
        "obstacle yaw -1e6",
        "base_v_max 1e9",
        "sample_dt 1e-9",
        "collision_sample_dt 1e-9",
        "base_a_max above g",
        "start 10 km up",
    ],
)
def test_values_the_planner_cannot_afford_are_refused(mutate, location, words, tmp_path):
    d = _base()
    d.setdefault("params", {})
    mutate(d)
    _refused(_write(tmp_path, d), location, *words)


def _boxes(n: int) -> list[dict]:
    """``n`` millimetre boxes on a lattice of 5 mm near a corner of the room."""
    return [
        {
            "name": f"b{i}",
            "center": [-2.5 + 0.005 * (i % 200), 2.5 - 0.005 * (i // 200), 2.5],
            "size": [0.001, 0.001, 0.001],
        }
        for i in range(n)
    ]


def test_more_obstacles_than_the_limit_are_refused_at_once(tmp_path):
    d = _base()
    d["obstacles"] = _boxes(limits.MAX_OBSTACLES + 1)
    _refused(_write(tmp_path, d), "obstacles", "10,001 obstacles is beyond the limit of 10,000")


def test_the_limit_of_obstacles_itself_loads(tmp_path):
    d = _base()
    d["obstacles"] = _boxes(limits.MAX_OBSTACLES)
    assert len(load_scene(_write(tmp_path, d)).obstacles) == limits.MAX_OBSTACLES


def test_more_tasks_than_the_limit_are_refused(tmp_path):
    d = _base()
    d["tasks"] = d["tasks"] * (limits.MAX_TASKS + 1)
    _refused(_write(tmp_path, d), "tasks", "51 tasks is beyond the limit of 50")


def test_a_grid_over_the_cap_is_refused():
    d = _base()
    d["bounds"] = {"min": [-1000.0, -1000.0, 0.0], "max": [1000.0, 1000.0, 10.0]}
    d["resolution"] = 0.5
    with pytest.raises(SceneError, match="exceeds the cap of 4,000,000"):
        parse_scene(d)


def test_huge_obstacle_faces_are_refused_naming_the_box():
    d = _base()
    d["obstacles"][2]["size"] = [200.0, 200.0, 2.0]  # a 200 m slab in a 6 m room, at 0.1 m
    with pytest.raises(SceneError) as e:
        parse_scene(d, "s.json")
    assert e.value.location == "obstacles[2].size"
    assert (
        "corridor points" in e.value.problem and "beyond the limit of 4,000,000" in e.value.problem
    )


def test_a_plan_that_would_last_too_long_is_refused_at_the_door():
    d = _base()
    d["bounds"] = {"min": [-500.0, -3.0, 0.0], "max": [500.0, 3.0, 3.0]}
    d["resolution"] = 1.0
    d["start"] = [-490.0, 0.0, 2.0]
    d["end"] = [490.0, 0.0, 2.0]
    d["params"] = {"base_v_max": 0.05}
    with pytest.raises(SceneError) as e:
        parse_scene(d, "s.json")
    assert e.value.location == "params.base_v_max"
    assert (
        "the plan would last at least" in e.value.problem
        and "beyond the limit of 600 s" in e.value.problem
    )


def test_many_long_grips_are_refused_at_the_door():
    d = _base()
    d["tasks"] = d["tasks"] * 20
    d["params"] = {"t_grip": 40.0}
    with pytest.raises(SceneError, match="20 tasks of at least") as e:
        parse_scene(d)
    assert e.value.location == "params.t_grip"


def test_many_obstacles_against_a_long_plan_are_refused_at_the_door():
    """Found by scripts/fuzz: 2,000 boxes stacked where 50 picks are made took more than 20 GB in
    the verifier (every sample against every box). The verifier now measures only the boxes near
    the robot (and a box listed twice once), but a stack of distinct boxes along the whole plan
    is still its worst case: the product is bounded at load time."""
    d = json.loads((REPO / "scenes" / "bin_pick.json").read_text(encoding="utf-8"))
    proto = {
        **d["obstacles"][0],
        "size": [0.2, 0.2, 0.2],
    }  # (a table 10,000 times has too many faces)
    d["obstacles"] = [{**proto, "name": f"copy-{i}"} for i in range(limits.MAX_OBSTACLES)]
    d["tasks"] = [d["tasks"][0]] * limits.MAX_TASKS
    with pytest.raises(SceneError) as e:
        parse_scene(d, "stacked.json")
    assert e.value.location == "obstacles"
    assert (
        "sample-obstacle pairs" in e.value.problem
        and "beyond the limit of 100,000,000" in e.value.problem
    )
    d["tasks"] = d["tasks"][:5]  # a short plan with as many boxes is fine
    assert len(parse_scene(d).obstacles) == limits.MAX_OBSTACLES


def test_a_planned_flight_too_long_fails_at_base_trajectory(monkeypatch):
    from planner_core import base_trajectory
    from planner_core.pipeline import plan

    monkeypatch.setattr(base_trajectory, "MAX_PLAN_DURATION", 5.0)
    p = plan(load_scene(RETRIEVAL))
    assert p.status == "failed" and p.failure.stage == "base_trajectory"
    assert "would last" in p.failure.reason and "beyond the limit of 5 s" in p.failure.reason


def test_limits_copy_the_pipelines_point_spacing():
    from planner_core.pipeline import CORRIDOR_POINT_SPACING

    assert limits.CORRIDOR_POINT_SPACING == CORRIDOR_POINT_SPACING


def test_surface_point_count_matches_the_grid():
    from planner_core.grid import grid_from_scene

    scene = load_scene(RETRIEVAL)
    spacing = limits.CORRIDOR_POINT_SPACING * scene.resolution
    pts = grid_from_scene(scene).surface_points(spacing)
    import math

    expected = 0
    for o in scene.obstacles:
        n = [max(2, math.ceil(s / spacing) + 1) for s in o.size]
        expected += 2 * (n[0] * n[1] + n[1] * n[2] + n[0] * n[2])
    assert len(pts) == expected


# --------------------------------------------------------------------------- yaw normalisation


@pytest.mark.parametrize(
    "raw,norm",
    [
        (0.0, 0.0),
        (37.0, 37.0),
        (180.0, 180.0),
        (-180.0, 180.0),
        (270.0, -90.0),
        (-270.0, 90.0),
        (540.0, 180.0),
        (3600.0, 0.0),
        (-0.0, 0.0),
        (-105.5, -105.5),
        (359.9, -0.1),
    ],
)
def test_yaw_is_normalised(raw, norm):
    assert normalise_yaw_deg(raw) == pytest.approx(norm, abs=1e-9)
    assert -180.0 < normalise_yaw_deg(raw) <= 180.0


def test_yaws_are_normalised_when_loading_and_saved_so():
    d = _base()
    d["tasks"][0]["yaw_deg"] = 450.0
    d["obstacles"][0]["yaw_deg"] = -190.0
    scene = parse_scene(d)
    assert scene.tasks[0].yaw_deg == 90.0 and scene.obstacles[0].yaw_deg == 170.0
    out = scene_to_dict(scene)
    assert out["tasks"][0]["yaw_deg"] == 90.0 and out["obstacles"][0]["yaw_deg"] == 170.0


def test_the_bundled_scenes_are_within_every_limit():
    for p in sorted((REPO / "scenes").glob("*.json")):
        assert _run(["check", str(p)])[0] == EXIT_OK, p


def test_params_defaults_are_within_their_ranges():
    Params.model_validate(Params().model_dump())  # strict: the defaults pass their own validation


# --------------------------------------------------------------------------- reading plan files


def test_plan_files_are_read_within_their_own_limit(tmp_path):
    p = _write(
        tmp_path,
        '{"format": "aerial-pnp/plan@1", "samples": ' + "[" * 50 + "]" * 50 + "}",
        "p.json",
    )
    rc, _, stderr = _run(["export", str(p), "--csv", str(tmp_path / "o.csv")])
    assert rc == EXIT_INVALID and "cannot read plan: nested deeper" in stderr
    with pytest.raises(SceneError, match="a device"):
        read_json("/dev/zero", limits.MAX_PLAN_BYTES, "plan")


def test_an_arm_file_is_read_within_limits(tmp_path):
    rc, _, stderr = _run(["workspace", "--arm", "/dev/zero"])
    assert rc == EXIT_INVALID
    assert (
        stderr.strip()
        == "aerial-pnp: /dev/zero: cannot read the arm file: it is a device, not a regular file"
    )
    deep = _write(tmp_path, "[" * 100_000 + "]" * 100_000, "arm.json")
    rc, _, stderr = _run(["workspace", "--arm", str(deep)])
    assert rc == EXIT_INVALID and "invalid JSON" in stderr and len(stderr.strip().splitlines()) == 1


def test_bytes_in_memory_are_decoded_within_the_same_limits():
    """An upload (the studio's) goes through ``decode_json`` like a file through ``read_json``."""
    from planner_core.jsonfile import decode_json

    with pytest.raises(SceneError, match="nested deeper"):
        decode_json(b"[" * 100_000 + b"]" * 100_000, "<upload>", limits.MAX_SCENE_BYTES)
    with pytest.raises(SceneError, match="5,000 digits") as e:
        decode_json(b'{"resolution": ' + b"7" * 5000 + b"}", "<upload>", limits.MAX_SCENE_BYTES)
    assert e.value.location == "resolution"
    with pytest.raises(SceneError, match="beyond the limit|more than 10 bytes"):
        decode_json(b'{"title": "long enough"}', "<upload>", 10)
    assert decode_json('{"a": [1, 2.5]}', "<upload>", 100) == {"a": [1, 2.5]}


# ---------------------------------------------------------------------- finding 4: 10,000 obstacles
def _clutter(n: int) -> dict:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "clutter_scene", REPO / "scripts" / "clutter_scene.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.clutter_scene(n)


def test_the_clutter_generator_makes_valid_scenes_clear_of_the_start_and_the_tasks():
    d = _clutter(3_000)
    assert d == _clutter(3_000)  # seeded
    scene = parse_scene(d)
    assert len(scene.obstacles) == 3_000
    import numpy as np

    keep = np.array([scene.start[:2]] + [t.position[:2] for t in scene.tasks])
    for o in scene.obstacles:
        if o.kind == "support":
            continue
        reach = 0.5 * math.hypot(o.size[0], o.size[1])
        assert np.hypot(*(keep - o.center[:2]).T).min() >= 1.3 + reach - 1e-9, o.name


def test_ten_thousand_obstacles_plan_and_verify_in_seconds():
    """Issue 17, finding 4: 10,000 obstacles planned in 20 s and 4.4 GB, 15.6 s of it in the
    verifier. With the broad phases the plan of scripts/clutter_scene.py --obstacles 10000 is ok
    and its verification takes a fraction of a second (bounds generous for a shared machine)."""
    from planner_core.pipeline import plan

    scene = parse_scene(_clutter(limits.MAX_OBSTACLES))
    p = plan(scene)
    assert p.status == "ok", p.failure
    assert p.verification["ok"] and p.verification["min_clearance_m"] > 0.0
    assert p.timings_ms["verify"] < 3_000, p.timings_ms
    assert p.timings_ms["total"] < 30_000, p.timings_ms
