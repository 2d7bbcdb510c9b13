"""The scene file (planner_core.scene) and the ``check`` / ``schema`` commands.

Each bad input is one paper scene broken in one way. ``aerial-pnp check`` must then exit 2 with
one message on stderr that names the file, the field path and what is wrong, and no traceback.
Saving is atomic: a crash half-way through leaves the old file as it was.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from planner_core.cli import EXIT_INVALID, EXIT_OK, main
from planner_core.errors import SceneError
from planner_core.params import Params
from planner_core.scene import (
    MAX_GRID_CELLS,
    SCENE_FORMAT,
    Scene,
    atomic_write_text,
    load_scene,
    parse_scene,
    save_scene,
    scene_json_schema,
    scene_to_dict,
)

REPO = Path(__file__).resolve().parent.parent
SCENES = sorted((REPO / "scenes").glob("*.json"))
RETRIEVAL = REPO / "scenes" / "aerial_retrieval.json"
CONSOLE = REPO / ".venv" / "bin" / "aerial-pnp"


def _base() -> dict:
    return json.loads(RETRIEVAL.read_text(encoding="utf-8"))


def _check(tmp_path: Path, capsys, content, name: str = "bad.json") -> tuple[int, str, str, Path]:
    """Write ``content`` (a dict as JSON, or raw text) to ``tmp_path/name`` and run ``check`` on
    it."""
    path = tmp_path / name
    path.write_text(content if isinstance(content, str) else json.dumps(content), encoding="utf-8")
    rc = main(["check", str(path)])
    out, err = capsys.readouterr()
    return rc, out, err, path


def _assert_one_clear_message(err: str, path: Path, location: str, *problem: str) -> None:
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    line = lines[0]
    assert str(path) in line, line
    if location:
        assert f": {location}: " in line, line
    for words in problem:
        assert words in line, line


# --------------------------------------------------------------------------- bad inputs


def _drop(*keys):
    def mutate(d):
        target = d
        for k in keys[:-1]:
            target = target[k]
        del target[keys[-1]]

    return mutate


def _set(value, *keys):
    def mutate(d):
        target = d
        for k in keys[:-1]:
            target = target[k]
        target[keys[-1]] = value

    return mutate


def _append_obstacle(**ob):
    def mutate(d):
        d["obstacles"].append({"center": [1.0, 1.0, 1.0], "size": [0.2, 0.2, 0.2], **ob})

    return mutate


BAD_CASES = {
    # name: (mutation, field path, words of the problem)
    "missing start": (_drop("start"), "start", ["required field is missing"]),
    "missing task kind": (
        _drop("tasks", 0, "kind"),
        "tasks[0].kind",
        ["required field is missing"],
    ),
    "missing bounds": (_drop("bounds"), "bounds", ["required field is missing"]),
    "missing obstacle size": (
        _drop("obstacles", 0, "size"),
        "obstacles[0].size",
        ["required field is missing"],
    ),
    "start with two coordinates": (_set([0.0, 0.0], "start"), "start[2]", ["missing"]),
    "string coordinate": (_set("high", "start", 2), "start[2]", ["valid number", "'high'"]),
    "numeric string is not coerced": (_set("0.1", "resolution"), "resolution", ["valid number"]),
    "bool coordinate": (
        _set(True, "tasks", 0, "position", 0),
        "tasks[0].position[0]",
        ["valid number"],
    ),
    "tasks not a list": (_set({}, "tasks"), "tasks", ["a JSON array"]),
    "negative size": (
        _set(-1.0, "obstacles", 0, "size", 0),
        "obstacles[0].size[0]",
        ["greater than 0", "-1"],
    ),
    "zero size": (_set(0.0, "obstacles", 2, "size", 1), "obstacles[2].size[1]", ["greater than 0"]),
    "task outside bounds": (
        _set([10.0, -2.0, 1.24], "tasks", 0, "position"),
        "tasks[0].position",
        ["outside bounds", "[10, -2, 1.24]"],
    ),
    "start outside bounds": (_set([0.0, 0.0, 5.0], "start"), "start", ["outside bounds"]),
    "end outside bounds": (_set([0.0, -4.0, 2.0], "end"), "end", ["outside bounds"]),
    "obstacle outside bounds": (
        _set([9.0, 0.0, 1.0], "obstacles", 1, "center"),
        "obstacles[1].center",
        ["outside bounds"],
    ),
    "unknown task kind": (
        _set("throw", "tasks", 0, "kind"),
        "tasks[0].kind",
        ["'pick' or 'place'", "'throw'"],
    ),
    "unknown obstacle kind": (
        _set("wall", "obstacles", 0, "kind"),
        "obstacles[0].kind",
        ["'obstacle'", "'wall'"],
    ),
    "grid over the cap": (
        _set(0.02, "resolution"),
        "resolution",
        ["exceeds the cap", f"{MAX_GRID_CELLS:,}"],
    ),
    "zero resolution": (
        _set(0.0, "resolution"),
        "resolution",
        ["greater than or equal to 0.01", "got 0.0"],
    ),
    "resolution above 1 m": (_set(2.0, "resolution"), "resolution", ["less than or equal to 1"]),
    "unknown top-level field": (_set(1, "colour"), "colour", ["unknown field"]),
    "unknown task field": (_set(1, "tasks", 0, "speed"), "tasks[0].speed", ["unknown field"]),
    "duplicate obstacle names": (
        _set("screen-1", "obstacles", 1, "name"),
        "obstacles[1].name",
        ["duplicate name 'screen-1'", "obstacles[0]"],
    ),
    "empty obstacle name": (
        _set("", "obstacles", 0, "name"),
        "obstacles[0].name",
        ["at least 1 character"],
    ),
    "invalid params override": (_set({"alpha": -1}, "params"), "params.alpha", ["greater than 0"]),
    "unknown params override": (_set({"gain": 1.0}, "params"), "params.gain", ["unknown field"]),
    "params not an object": (_set([1, 2], "params"), "params", ["valid dictionary"]),
    "bounds max equal to min": (
        _set([-3.0, 3.0, 3.0], "bounds", "max"),
        "bounds.max[0]",
        ["x: max -3.0 must exceed min -3.0"],
    ),
    "bounds max below min": (
        _set([3.0, 3.0, -1.0], "bounds", "max"),
        "bounds.max[2]",
        ["z: max -1.0 must exceed min 0.0"],
    ),
    "wrong format": (_set("aerial-pnp/scene@2", "format"), "format", ["unsupported format"]),
    "a plan file is not a scene": (
        _set("aerial-pnp/plan@1", "format"),
        "format",
        ["unsupported format"],
    ),
}


@pytest.mark.parametrize("case", list(BAD_CASES), ids=list(BAD_CASES))
def test_check_rejects_bad_scene(case, tmp_path, capsys):
    mutate, location, problem = BAD_CASES[case]
    d = _base()
    mutate(d)
    rc, out, err, path = _check(tmp_path, capsys, d)
    assert rc == EXIT_INVALID
    assert out == ""
    _assert_one_clear_message(err, path, location, *problem)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_check_rejects_non_finite_numbers(literal, tmp_path, capsys):
    # JSON as Python reads it: NaN / Infinity literals, and overflowing numbers, become non-finite
    # floats.
    d = _base()
    d["start"] = "@"
    text = json.dumps(d, indent=2).replace('"@"', f"[0.0, 0.0, {literal}]")
    rc, _, err, path = _check(tmp_path, capsys, text)
    assert rc == EXIT_INVALID
    _assert_one_clear_message(err, path, "start[2]", "finite number")


def test_check_rejects_nan_in_obstacle_size(tmp_path, capsys):
    d = _base()
    d["obstacles"][3]["size"][2] = float("nan")
    rc, _, err, path = _check(tmp_path, capsys, json.dumps(d))  # json.dumps writes NaN
    assert rc == EXIT_INVALID
    _assert_one_clear_message(err, path, "obstacles[3].size[2]", "finite number")


def test_check_rejects_invalid_json(tmp_path, capsys):
    rc, _, err, path = _check(
        tmp_path, capsys, '{"bounds": {"min": [0, 0, 0],\n  "max": [1, 1, 1]\n'
    )
    assert rc == EXIT_INVALID
    _assert_one_clear_message(err, path, "", "not valid JSON", "line ")


def test_check_rejects_missing_file(tmp_path, capsys):
    path = tmp_path / "nowhere" / "scene.json"
    rc = main(["check", str(path)])
    _, err = capsys.readouterr()
    assert rc == EXIT_INVALID
    _assert_one_clear_message(err, path, "", "cannot read file")


def test_check_rejects_a_directory(tmp_path, capsys):
    rc = main(["check", str(tmp_path)])
    _, err = capsys.readouterr()
    assert rc == EXIT_INVALID
    _assert_one_clear_message(err, tmp_path, "", "cannot read file")


@pytest.mark.parametrize(
    "text,kind", [("[1, 2, 3]", "list"), ('"scene"', "str"), ("42", "int"), ("null", "NoneType")]
)
def test_check_rejects_non_object_json(text, kind, tmp_path, capsys):
    rc, _, err, path = _check(tmp_path, capsys, text)
    assert rc == EXIT_INVALID
    _assert_one_clear_message(err, path, "", "must be a JSON object", kind)


def test_several_problems_are_counted_in_one_message(tmp_path, capsys):
    d = _base()
    del d["start"]
    d["tasks"][0]["kind"] = "throw"
    rc, _, err, path = _check(tmp_path, capsys, d)
    assert rc == EXIT_INVALID
    _assert_one_clear_message(err, path, "", "(and 1 more problem)")


def test_check_rejects_a_file_that_is_not_utf8(tmp_path, capsys):
    path = tmp_path / "latin1.json"
    path.write_bytes(b'{"title": "caf\xe9"}')
    rc = main(["check", str(path)])
    _, err = capsys.readouterr()
    assert rc == EXIT_INVALID
    _assert_one_clear_message(err, path, "", "UTF-8")


def test_console_script_reports_bad_scene_without_traceback(tmp_path):
    d = _base()
    d["tasks"][0]["kind"] = "throw"
    path = tmp_path / "bad kind.json"
    path.write_text(json.dumps(d), encoding="utf-8")
    r = subprocess.run(
        [str(CONSOLE), "check", str(path)], capture_output=True, text=True, timeout=60
    )
    assert r.returncode == EXIT_INVALID
    assert "Traceback" not in r.stderr + r.stdout
    assert r.stdout == ""
    assert r.stderr.strip() == (
        f"aerial-pnp: {path}: tasks[0].kind: Input should be 'pick' or 'place' (got 'throw')"
    )


# --------------------------------------------------------------------------- valid scenes


def test_the_paper_scenes_are_bundled():
    assert {"aerial_retrieval", "aerial_transport", "collision_avoidance"} <= {
        p.stem for p in SCENES
    }


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_paper_scenes_pass_check(path, capsys):
    rc = main(["check", str(path)])
    out, err = capsys.readouterr()
    assert rc == EXIT_OK
    assert err == ""
    scene = load_scene(path)
    assert out.startswith(
        f"{path}: valid ({len(scene.tasks)} tasks, {len(scene.obstacles)} obstacles"
    )
    assert scene.tasks and scene.obstacles
    assert scene.grid_cells() <= MAX_GRID_CELLS


def test_end_defaults_to_start():
    d = _base()
    del d["end"]
    scene = parse_scene(d)
    assert scene.end == scene.start == (0.0, 0.0, 2.0)
    d["end"] = None
    assert parse_scene(d).end == scene.start


def test_minimal_scene_gets_the_defaults():
    scene = parse_scene({"bounds": {"min": [0, 0, 0], "max": [2, 2, 2]}, "start": [1, 1, 1]})
    assert scene.format == SCENE_FORMAT
    assert scene.resolution == 0.1
    assert scene.tasks == () and scene.obstacles == () and scene.params == {}
    assert scene.end == (1, 1, 1)
    assert scene.planner_params() == Params()


def test_yaw_is_converted_to_radians_once():
    d = _base()
    d["tasks"][0]["yaw_deg"] = 90.0
    d["obstacles"][0]["yaw_deg"] = -45.0
    scene = parse_scene(d)
    assert scene.tasks[0].yaw == pytest.approx(1.5707963267948966)
    assert scene.obstacles[0].yaw == pytest.approx(-0.7853981633974483)


def test_scene_error_carries_source_location_problem():
    d = _base()
    d["obstacles"][0]["size"][0] = -1.0
    with pytest.raises(SceneError) as info:
        parse_scene(d, "room.json")
    e = info.value
    assert (e.source, e.location) == ("room.json", "obstacles[0].size[0]")
    assert "greater than 0" in e.problem
    assert str(e) == f"room.json: obstacles[0].size[0]: {e.problem}"


def test_scene_is_immutable():
    scene = load_scene(RETRIEVAL)
    with pytest.raises(Exception):
        scene.resolution = 0.2
    with pytest.raises(Exception):
        scene.tasks[0].kind = "place"


def test_params_override_reaches_the_planner():
    d = _base()
    d["params"] = {"alpha": 5.0, "t_grip": 0.5}
    p = parse_scene(d).planner_params()
    assert (p.alpha, p.t_grip, p.r_S) == (5.0, 0.5, 0.5)


def test_params_override_is_validated_like_the_scene():
    d = _base()
    d["params"] = {
        "t_grip": "1.0"
    }  # a string where a number belongs: refused, as in the scene itself
    with pytest.raises(SceneError) as e:
        parse_scene(d)
    assert e.value.location == "params.t_grip"
    d["params"] = {"collision_max_iterations": 5, "t_grip": 2}
    p = parse_scene(d).planner_params()
    assert isinstance(p.t_grip, float) and p.t_grip == 2.0 and p.collision_max_iterations == 5


# --------------------------------------------------------------------------- save


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_round_trip_load_save_load(path, tmp_path):
    scene = load_scene(path)
    out = tmp_path / "copy.json"
    save_scene(scene, out)
    again = load_scene(out)
    assert again == scene
    text = out.read_text(encoding="utf-8")
    save_scene(again, out)
    assert out.read_text(encoding="utf-8") == text  # saving is stable
    assert json.loads(text)["format"] == SCENE_FORMAT


def test_round_trip_writes_the_defaulted_end(tmp_path):
    d = _base()
    del d["end"]
    d["tasks"][0]["yaw_deg"] = 30.0
    d["params"] = {"alpha": 4.0}
    scene = parse_scene(d)
    out = tmp_path / "s.json"
    save_scene(scene, out)
    assert json.loads(out.read_text(encoding="utf-8"))["end"] == [0.0, 0.0, 2.0]
    assert load_scene(out) == scene


def _old_file(tmp_path: Path) -> tuple[Path, str]:
    path = tmp_path / "scene.json"
    old = RETRIEVAL.read_text(encoding="utf-8")
    path.write_text(old, encoding="utf-8")
    return path, old


def _edited_scene() -> Scene:
    d = _base()
    d["title"] = "edited"
    d["obstacles"] = d["obstacles"][:2]
    return parse_scene(d)


def test_save_crash_at_rename_keeps_the_old_file(tmp_path, monkeypatch):
    path, old = _old_file(tmp_path)

    def crash(src, dst):
        raise OSError("simulated crash before the rename")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="simulated crash"):
        save_scene(_edited_scene(), path)
    assert path.read_text(encoding="utf-8") == old
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "scene.json"
    ]  # the temporary file is gone


def test_save_crash_mid_write_keeps_the_old_file(tmp_path, monkeypatch):
    path, old = _old_file(tmp_path)
    real_fdopen = os.fdopen

    class HalfWritten:
        """A file object that writes half of what it is given, then fails (disk full, power cut)."""

        def __init__(self, f):
            self.f = f

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            self.f.close()

        def write(self, s):
            self.f.write(s[: len(s) // 2])
            self.f.flush()
            raise OSError("simulated crash mid-write")

        def __getattr__(self, name):
            return getattr(self.f, name)

    monkeypatch.setattr(os, "fdopen", lambda fd, *a, **k: HalfWritten(real_fdopen(fd, *a, **k)))
    with pytest.raises(OSError, match="mid-write"):
        save_scene(_edited_scene(), path)
    assert path.read_text(encoding="utf-8") == old
    assert load_scene(path) == load_scene(RETRIEVAL)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.json"]


def test_save_crash_at_fsync_keeps_the_old_file(tmp_path, monkeypatch):
    path, old = _old_file(tmp_path)

    def crash(fd):
        raise OSError("simulated crash at fsync")

    monkeypatch.setattr(os, "fsync", crash)
    with pytest.raises(OSError, match="fsync"):
        save_scene(_edited_scene(), path)
    assert path.read_text(encoding="utf-8") == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.json"]


def test_save_writes_a_temporary_file_then_renames(tmp_path, monkeypatch):
    path, old = _old_file(tmp_path)
    real_replace = os.replace
    seen = []

    def spy(src, dst):
        src, dst = Path(src), Path(dst)
        seen.append((src, dst, src.read_text(encoding="utf-8"), dst.read_text(encoding="utf-8")))
        real_replace(src, dst)

    monkeypatch.setattr(os, "replace", spy)
    scene = _edited_scene()
    save_scene(scene, path)
    assert len(seen) == 1
    src, dst, src_text, dst_text = seen[0]
    assert dst == path
    assert src.parent == path.parent and src != path  # same folder: the rename is atomic
    assert dst_text == old  # until the rename the target still held the old scene
    assert (
        parse_scene(json.loads(src_text)) == scene
    )  # and the temporary file held the whole new one
    assert load_scene(path) == scene
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.json"]


def test_atomic_write_creates_missing_folders(tmp_path):
    target = tmp_path / "a" / "b" / "x.txt"
    atomic_write_text(target, "hello\n")
    assert target.read_text(encoding="utf-8") == "hello\n"
    assert [p.name for p in target.parent.iterdir()] == ["x.txt"]


# --------------------------------------------------------------------------- schema


def test_schema_command_prints_the_json_schema(capsys):
    rc = main(["schema"])
    out, err = capsys.readouterr()
    assert rc == EXIT_OK and err == ""
    schema = json.loads(out)
    assert schema == json.loads(json.dumps(scene_json_schema()))
    props = schema["properties"]
    for key in ("tasks", "obstacles", "bounds", "start", "end", "resolution", "params"):
        assert key in props
    assert schema["$id"] == SCENE_FORMAT
    assert "bounds" in schema["required"] and "start" in schema["required"]
    assert schema["additionalProperties"] is False
    assert "alpha" in props["params"]["description"]
    assert set(schema["$defs"]) >= {"Task", "Obstacle", "Bounds"}
    assert schema["$defs"]["Task"]["properties"]["kind"]["enum"] == ["pick", "place"]


def test_schema_does_not_require_end():
    assert "end" not in scene_json_schema()["required"]


# --------------------------------------------------------------------------- mesh obstacles
RACK = REPO / "scenes" / "rack_pick.json"


def _rack_copy(tmp_path: Path, **change) -> Path:
    """The rack scene and its mesh copied to ``tmp_path`` (``meshes/rack.stl`` beside the scene)."""
    (tmp_path / "meshes").mkdir(parents=True, exist_ok=True)
    (tmp_path / "meshes" / "rack.stl").write_bytes(
        (REPO / "scenes" / "meshes" / "rack.stl").read_bytes()
    )
    d = json.loads(RACK.read_text(encoding="utf-8"))
    d["obstacles"][0].update(change)
    path = tmp_path / "rack.json"
    path.write_text(json.dumps(d, indent=2) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("scale", [1.0, [1.0, 0.5, 0.75]], ids=["one factor", "per axis"])
def test_saving_a_mesh_scene_writes_the_reference_back_unchanged(tmp_path, scale):
    path = _rack_copy(tmp_path, scale=scale, yaw_deg=370.0)
    scene = load_scene(path)
    save_scene(scene, path)
    saved = json.loads(path.read_text(encoding="utf-8"))
    ob = saved["obstacles"][0]
    assert ob["mesh"] == "meshes/rack.stl" and ob["scale"] == scale and ob["yaw_deg"] == 10.0
    assert (
        "mesh_dir" not in saved and "digest" not in ob and "geometry" not in ob
    )  # beside it: as it was
    assert set(ob) == {
        "name",
        "mesh",
        "position",
        "yaw_deg",
        "scale",
    }  # the fields given, no defaults added
    assert load_scene(path) == scene


def test_a_mesh_scene_saved_elsewhere_still_finds_its_mesh(tmp_path):
    scene = load_scene(_rack_copy(tmp_path / "a"))
    out = tmp_path / "b" / "c" / "copy.json"
    save_scene(scene, out)
    saved = json.loads(out.read_text(encoding="utf-8"))
    assert (
        saved["mesh_dir"] == os.path.join("..", "..", "a")
        and saved["obstacles"][0]["mesh"] == "meshes/rack.stl"
    )
    assert load_scene(out) == scene  # the same absolute mesh folder, the same geometry
    save_scene(load_scene(out), tmp_path / "a" / "back.json")
    assert "mesh_dir" not in json.loads((tmp_path / "a" / "back.json").read_text(encoding="utf-8"))


def test_a_mesh_reference_resolves_in_the_scene_files_folder_or_its_mesh_dir(tmp_path, monkeypatch):
    path = _rack_copy(tmp_path / "here")
    monkeypatch.chdir(tmp_path)  # not the scene's folder
    scene = load_scene(path)
    assert scene.mesh_dir == str(tmp_path / "here")
    d = json.loads(path.read_text(encoding="utf-8"))
    with pytest.raises(
        SceneError, match=r"obstacles\[0\]\.mesh: .*/meshes/rack.stl: file not found"
    ):
        parse_scene(d, "<upload>")  # a scene of no file: the current folder
    assert parse_scene(d, "<upload>", base_dir=tmp_path / "here") == scene
    assert (
        parse_scene({**d, "mesh_dir": "here"}, "<upload>") == scene
    )  # mesh_dir relative to the base folder
    # the dict of a loaded scene validates anywhere: the studio's edits re-validate it
    assert parse_scene(scene_to_dict(scene), "<edit>") == scene


def test_an_obj_ply_or_glb_file_is_a_mesh_obstacle_and_glb_is_y_up(tmp_path):
    import trimesh

    box = trimesh.creation.box(extents=(0.2, 0.4, 0.8))
    sizes = {}
    for suffix in ("obj", "ply", "glb"):
        m = box.copy()
        if suffix == "glb":  # glTF is y up: the file holds z as y and -y as z
            m.vertices = np.stack([m.vertices[:, 0], m.vertices[:, 2], -m.vertices[:, 1]], axis=1)
        data = m.export(file_type=suffix)
        (tmp_path / f"box.{suffix}").write_bytes(data.encode() if isinstance(data, str) else data)
        scene = load_scene(_rack_copy(tmp_path, mesh=f"box.{suffix}", position=[0.0, 1.8, 0.4]))
        sizes[suffix] = scene.obstacles[0].size
    for suffix, size in sizes.items():
        assert np.allclose(size, (0.2, 0.4, 0.8), atol=1e-6), (suffix, size)


def test_the_schema_describes_mesh_obstacles():
    schema = scene_json_schema()
    mesh = schema["$defs"]["MeshObstacle"]
    assert {"name", "mesh", "position"} <= set(mesh["required"]) and "geometry" not in mesh[
        "properties"
    ]
    assert mesh["properties"]["scale"]["anyOf"][0]["exclusiveMinimum"] == 0
    assert "mesh_dir" in schema["properties"]


def test_the_planning_boxes_follow_a_copy_with_other_obstacles():
    """``Scene.planning_boxes`` is kept with the obstacles it was made of: a ``model_copy`` that
    moves an obstacle (tests and tools do) plans with the moved one, not the kept boxes."""
    scene = load_scene(RETRIEVAL)
    assert scene.planning_boxes() is scene.obstacles  # no mesh: the obstacles themselves
    moved = scene.obstacles[0].model_copy(update={"center": (0.6, -1.0, 1.5)})
    copy = scene.model_copy(update={"obstacles": (moved, *scene.obstacles[1:])})
    assert copy.planning_boxes()[0].center == (0.6, -1.0, 1.5)
    rack = load_scene(RACK)
    finer = rack.model_copy(update={"resolution": 0.05})
    assert (
        max(b.size[2] for b in rack.planning_boxes() if b.size[0] > 1.0) > 0.099
    )  # shelves in 0.1 m cells
    assert (
        max(b.size[2] for b in finer.planning_boxes() if b.size[0] > 1.0) < 0.1
    )  # shelves in 0.05 m cells
