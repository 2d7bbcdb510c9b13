"""Scene edits (studio.editing): every edit gives a new valid scene; invalid edits are refused and
leave the scene as it was; names, --edit arguments, undo history, gizmo quaternions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner_core.errors import SceneError
from planner_core.scene import normalise_yaw_deg, parse_scene, scene_to_dict
from studio import editing, room
from studio.editing import EditError, History


@pytest.fixture()
def scene(helpers):
    d = helpers.simple_scene_dict()
    d["tasks"].append(
        {"kind": "place", "position": [1.0, 2.0, 1.0], "yaw_deg": 30.0, "name": "target"}
    )
    d["obstacles"].append({"name": "start", "center": [-1.0, -2.0, 0.5], "size": [0.2, 0.2, 1.0]})
    return parse_scene(d, "<test>")


def _roundtrip_ok(s):
    assert parse_scene(scene_to_dict(s), "<again>") == s


@pytest.mark.parametrize("name,field", [("start", "start"), ("end", "end")])
def test_move_start_and_end(scene, name, field):
    new = editing.move(scene, name, (0.5, -1.0, 2.0))
    assert getattr(new, field) == (0.5, -1.0, 2.0)
    assert getattr(scene, field) != (0.5, -1.0, 2.0), "the old scene is never mutated"
    _roundtrip_ok(new)


def test_move_a_task_and_its_yaw(scene):
    new = editing.move(scene, "task-1", (1.5, 2.0, 1.2), yaw_deg=-45.0)
    assert new.tasks[1].position == (1.5, 2.0, 1.2)
    assert new.tasks[1].yaw_deg == -45.0 and new.tasks[0] == scene.tasks[0]
    _roundtrip_ok(new)


def test_move_an_obstacle_keeps_the_rest(scene):
    new = editing.move(scene, "block", (0.0, 1.0, 1.0), yaw_deg=20.0)
    o = new.obstacle("block")
    assert (
        o.center == (0.0, 1.0, 1.0) and o.yaw_deg == 20.0 and o.size == scene.obstacle("block").size
    )
    assert new.tasks == scene.tasks and new.start == scene.start


def test_reserved_names_win_over_an_obstacle_called_start(scene):
    assert editing.resolve(scene, "start").kind == "start"
    new = editing.move(scene, "start", (0.0, 0.0, 1.0))
    assert new.start == (0.0, 0.0, 1.0) and new.obstacle("start") == scene.obstacle("start")


def test_start_and_end_ignore_a_yaw(scene):
    assert editing.move(scene, "start", scene.start, yaw_deg=90.0) == scene


@pytest.mark.parametrize("name", ["nothing", "task-2", "task-x", "Block", ""])
def test_unknown_names_are_refused_with_the_valid_names(scene, name):
    with pytest.raises(EditError) as e:
        editing.move(scene, name, (0.0, 0.0, 1.0))
    assert "task" in str(e.value)


@pytest.mark.parametrize(
    "xyz", [(0.0, 0.0), (0.0, 0.0, float("nan")), ("a", 0, 0), (0, 0, float("inf"))]
)
def test_bad_numbers_are_refused(scene, xyz):
    with pytest.raises(EditError):
        editing.move(scene, "block", xyz)


def test_an_edit_that_leaves_the_room_is_a_scene_error_naming_the_field(scene):
    with pytest.raises(SceneError) as e:
        editing.move(scene, "task-0", (9.0, 0.0, 1.0))
    assert e.value.location == "tasks[0].position" and "outside bounds" in e.value.problem
    assert scene.tasks[0].position == (2.0, 0.0, 1.0)


def test_resize_and_its_refusals(scene):
    new = editing.resize(scene, "block", (0.3, 0.4, 0.5))
    assert new.obstacle("block").size == (0.3, 0.4, 0.5)
    with pytest.raises(SceneError):
        editing.resize(scene, "block", (0.3, 0.0, 0.5))
    with pytest.raises(EditError):
        editing.resize(scene, "task-0", (1, 1, 1))


def test_add_duplicate_remove(scene):
    s1, name = editing.add_obstacle(scene)
    assert len(s1.obstacles) == len(scene.obstacles) + 1 and s1.obstacle(name).center == (
        0.0,
        0.0,
        1.5,
    )
    s2, copy = editing.duplicate_obstacle(s1, "block")
    assert copy not in {o.name for o in s1.obstacles}
    a, b = s2.obstacle("block"), s2.obstacle(copy)
    assert a.size == b.size and a.center != b.center
    s3, copy2 = editing.duplicate_obstacle(s2, "block")
    assert len({o.name for o in s3.obstacles}) == len(s3.obstacles), "names stay unique"
    s4 = editing.remove_obstacle(s3, copy2)
    assert copy2 not in {o.name for o in s4.obstacles}
    with pytest.raises(EditError):
        editing.remove_obstacle(scene, "end")
    for s in (s1, s2, s3, s4):
        _roundtrip_ok(s)


def test_duplicate_near_a_wall_stays_in_the_room(helpers):
    d = helpers.simple_scene_dict()
    d["obstacles"][0]["center"] = [
        2.9,
        0.0,
        1.4,
    ]  # the file's box reaches through the wall to x 3.2
    s, copy = editing.duplicate_obstacle(parse_scene(d), "block")
    lo, hi = room.box_extent(s.obstacle(copy))
    assert (lo >= np.array(s.bounds.min)).all() and (hi <= np.array(s.bounds.max)).all(), (lo, hi)


def _in_room(s):
    return parse_scene(scene_to_dict(s), "<again>")


@pytest.mark.parametrize(
    "size,words",
    [
        (
            (1000.0, 1.2, 1.2),
            "'block' would reach x -500 .. 500 m, out of the room's -3 .. 3 m by 497 m",
        ),
        (
            (0.6, 1.2, 6.0),
            "'block' would reach z -1.6 .. 4.4 m, out of the room's 0 .. 3 m by 1.6 m",
        ),
    ],
)
def test_a_size_that_leaves_the_room_is_refused_for_the_whole_box(scene, size, words):
    with pytest.raises(SceneError) as e:
        editing.resize(
            scene, "block", size
        )  # its centre stays inside: the scene file alone allows it
    assert e.value.location == "obstacles[0].size" and words in e.value.problem, e.value.problem
    _in_room(editing.resize(scene, "block", (0.6, 1.2, 2.8)))  # 0 .. 2.8 m: inside, accepted


def test_moves_and_yaws_keep_the_whole_box_in_the_room(scene, helpers):
    with pytest.raises(SceneError) as e:
        editing.move(
            scene, "block", (2.8, 0.0, 1.4)
        )  # the centre inside, the box 0.1 m through the wall
    assert e.value.location == "obstacles[0].center" and "by 0.1 m" in e.value.problem
    slab = editing.resize(scene, "block", (5.8, 5.8, 0.2))
    assert editing.set_yaw(slab, "block", 90.0).obstacle("block").yaw_deg == 90.0
    with pytest.raises(SceneError, match="the whole box must stay inside the room"):
        editing.set_yaw(slab, "block", 45.0)  # turned, its corners reach 4.1 m from the centre
    d = helpers.simple_scene_dict()
    d["obstacles"][0]["center"] = [2.9, 0.0, 1.4]  # a file's box through the wall to x 3.2
    wall = parse_scene(d, "<file>")
    assert editing.move(wall, "block", (2.85, 0.5, 1.4)).obstacle("block").center == (
        2.85,
        0.5,
        1.4,
    )
    with pytest.raises(SceneError):
        editing.move(wall, "block", (2.95, 0.0, 1.4)), "never further out than it was"


def test_a_new_obstacle_must_fit_the_room(helpers):
    d = helpers.simple_scene_dict(
        bounds={"min": [0.0, 0.0, 0.0], "max": [0.3, 3.0, 3.0]},
        start=[0.1, 0.5, 1.0],
        end=[0.1, 0.5, 1.0],
        tasks=[],
        obstacles=[],
    )
    with pytest.raises(SceneError, match="would reach x"):
        editing.add_obstacle(
            parse_scene(d, "<narrow room>")
        )  # the default 0.4 m box in a 0.3 m wide room


@pytest.mark.parametrize(
    "typed,kept",
    [
        (-105.5, -105.5),
        (-1e6, 80.0),
        (725.25, 5.25),
        (-180.0, 180.0),
        (1e308, round(normalise_yaw_deg(1e308), 6)),
    ],
)
def test_a_typed_yaw_is_normalised_and_keeps_its_tenths(scene, typed, kept):
    for name in ("block", "task-1"):
        s = editing.set_yaw(scene, name, typed)
        y = s.obstacle(name).yaw_deg if name == "block" else s.tasks[1].yaw_deg
        assert y == kept and -180.0 < y <= 180.0
        _roundtrip_ok(s)


def test_a_yaw_that_is_no_number_is_refused(scene):
    for bad in ("north", float("nan"), float("inf")):
        with pytest.raises(EditError, match="yaw of 'block'"):
            editing.set_yaw(scene, "block", bad)


@pytest.mark.parametrize(
    "text,want",
    [
        ("block=1,2,3", ("block", (1.0, 2.0, 3.0))),
        ("task-0= -1.5, 0 ,2e-1", ("task-0", (-1.5, 0.0, 0.2))),
        ("a=b=0,0,1", ("a=b", (0.0, 0.0, 1.0))),
    ],
)
def test_parse_edit_arg(text, want):
    assert editing.parse_edit_arg(text) == want


@pytest.mark.parametrize(
    "text", ["block", "=1,2,3", "block=1,2", "block=1,2,x", "block=1,2,nan", "b=1,2,3,4"]
)
def test_parse_edit_arg_refuses(text):
    with pytest.raises(EditError):
        editing.parse_edit_arg(text)


def test_history_undo_redo(scene):
    h = History()
    s1 = editing.move(scene, "start", (0.0, 0.0, 1.0))
    s2 = editing.move(s1, "start", (0.0, 0.0, 2.0))
    h.push(scene)
    h.push(s1)
    assert h.undo(s2) == s1 and h.undo(s1) == scene and h.undo(scene) is None
    assert h.redo(scene) == s1 and h.redo(s1) == s2 and h.redo(s2) is None
    h.push(s1)
    assert not h.can_redo, "a new edit clears the redo stack"


@pytest.mark.parametrize("deg", [0.0, 30.0, -135.0, 179.0])
def test_yaw_quaternion_roundtrip(deg):
    q = editing.yaw_to_wxyz(math.radians(deg))
    assert math.isclose(math.degrees(editing.wxyz_to_yaw(q)), deg, abs_tol=1e-9)
    assert np.isclose(np.linalg.norm(q), 1.0)


def test_edit_names_list_every_target(scene):
    names = editing.edit_names(scene)
    assert names[:4] == ["start", "end", "task-0", "task-1"] and "block" in names
    for n in names:
        editing.position_of(scene, n)


CUBE_OBJ = (
    "\n".join(
        [
            "v 0 0 0",
            "v 1 0 0",
            "v 1 1 0",
            "v 0 1 0",
            "v 0 0 1",
            "v 1 0 1",
            "v 1 1 1",
            "v 0 1 1",
            "f 1 3 2",
            "f 1 4 3",
            "f 5 6 7",
            "f 5 7 8",
            "f 1 2 6",
            "f 1 6 5",
            "f 2 3 7",
            "f 2 7 6",
            "f 3 4 8",
            "f 3 8 7",
            "f 4 1 5",
            "f 4 5 8",
        ]
    )
    + "\n"
)


def test_a_mesh_obstacle_moves_by_its_frame_and_its_size_is_refused_in_words(helpers, tmp_path):
    (tmp_path / "cube.obj").write_text(CUBE_OBJ)
    d = helpers.simple_scene_dict(
        obstacles=[{"name": "crate", "mesh": "cube.obj", "position": [0.0, 0.0, 0.0], "scale": 0.5}]
    )
    s = parse_scene(dict(d, mesh_dir=str(tmp_path)), "<mesh scene>")
    crate = s.obstacle("crate")
    assert np.allclose(editing.position_of(s, "crate"), (0.25, 0.25, 0.25)), (
        "the gizmo sits on the box's centre"
    )
    moved = editing.move(s, "crate", (1.25, 0.25, 1.0)).obstacle("crate")
    assert np.allclose(moved.position, (1.0, 0.0, 0.75)) and np.allclose(
        moved.center, (1.25, 0.25, 1.0)
    )
    turned = editing.set_yaw(s, "crate", 90.0).obstacle("crate")
    assert np.allclose(turned.center, crate.center), (
        "turned about its gizmo, which stays where it was"
    )
    with pytest.raises(
        EditError, match="'crate' is a mesh obstacle: its size is its mesh's times its scale"
    ):
        editing.resize(s, "crate", (1.0, 1.0, 1.0))
    with pytest.raises(SceneError, match="the whole box must stay inside the room"):
        editing.move(s, "crate", (2.9, 0.25, 1.0))
    s2, copy = editing.duplicate_obstacle(s, "crate")
    assert np.allclose(np.array(s2.obstacle(copy).center) - crate.center, (0.6, 0.0, 0.0))


# ----------------------------------------------------------------------------- edits_tasks
def test_rename_validates_the_name_like_a_scene_file(scene):
    from studio import edits_tasks as E

    new = E.rename(scene, "block", "  crate ")
    assert [o.name for o in new.obstacles] == ["crate", "start"] and scene.obstacles[
        0
    ].name == "block"
    _roundtrip_ok(new)
    two, _ = editing.add_obstacle(scene)
    with pytest.raises(SceneError, match=r"obstacles\[2\].name.*duplicate name 'block'"):
        E.rename(two, "box-1", "block")
    for bad, words in (("", "empty"), ("end", "start, end or a task"), ("task-7", "a task")):
        with pytest.raises(EditError, match=words):
            E.rename(scene, "block", bad)
    with pytest.raises(EditError, match="not an obstacle"):
        E.rename(scene, "task-0", "x")


def test_tasks_are_added_removed_reordered_and_rekinded(scene):
    from studio import edits_tasks as E

    s1, name = E.add_task(scene, "pick")
    assert name == "task-2" and s1.tasks[2].kind == "pick" and len(scene.tasks) == 2
    assert s1.tasks[2].position == (0.0, 0.0, 1.5), "at the room's centre"
    s2, name = E.add_task(scene, "place", (1.0, -1.0, 0.5))
    assert s2.tasks[2].position == (1.0, -1.0, 0.5)
    with pytest.raises(EditError, match="pick or a place"):
        E.add_task(scene, "drop")
    with pytest.raises(SceneError, match=r"tasks\[2\].position.*outside bounds"):
        E.add_task(scene, "pick", (9.0, 0.0, 1.0))
    up, name = E.move_task(scene, "task-1", -1)
    assert name == "task-0" and [t.kind for t in up.tasks] == ["place", "pick"]
    down, name = E.move_task(up, "task-0", 1)
    assert name == "task-1" and down == scene
    with pytest.raises(EditError, match="first task already"):
        E.move_task(scene, "task-0", -1)
    with pytest.raises(EditError, match="last task already"):
        E.move_task(scene, "task-1", 1)
    gone = E.remove_task(scene, "task-0")
    assert [t.name for t in gone.tasks] == ["target"]
    assert E.set_task_kind(scene, "task-1", "pick").tasks[1].kind == "pick"
    with pytest.raises(EditError, match="not a task"):
        E.remove_task(scene, "block")
    with pytest.raises(EditError, match="no task 'task-5'"):
        E.move_task(scene, "task-5", 1)


def test_bounds_edits_leave_nothing_outside(scene):
    from studio import edits_tasks as E

    big = E.set_bounds(scene, (-4.0, -4.0, 0.0), (4.0, 4.0, 3.5))
    assert big.bounds.min == (-4.0, -4.0, 0.0) and big.bounds.max == (4.0, 4.0, 3.5)
    _roundtrip_ok(big)
    with pytest.raises(SceneError, match=r"tasks\[0\].position.*outside bounds"):
        E.set_bounds(scene, (-3.0, -3.0, 0.0), (1.9, 3.0, 3.0))
    with pytest.raises(SceneError, match="'block' would reach z"):
        E.set_bounds(scene, (-3.0, -3.0, 0.0), (3.0, 3.0, 1.9))  # the block's top is at 2.0
    with pytest.raises(SceneError, match="must exceed min"):
        E.set_bounds(scene, (-3.0, -3.0, 0.0), (3.0, 3.0, -1.0))
    with pytest.raises(EditError, match="three finite numbers"):
        E.set_bounds(scene, (-3.0, -3.0, float("nan")), (3.0, 3.0, 3.0))


def test_snap_rounds_to_the_grid():
    from studio.edits_tasks import snap

    assert snap((0.123, 0.151, -0.04), 0.1) == [0.1, 0.2, 0.0]
    assert snap((0.3, 0.7, 1.26), 0.25) == [0.25, 0.75, 1.25]
    assert snap((0.1234, 1.0, 2.0), 0) == [0.1234, 1.0, 2.0], "0 is off"
    assert snap((0.1234, 1.0, 2.0), float("nan")) == [0.1234, 1.0, 2.0]
    assert str(snap((-0.04, 0.0, 0.0), 0.1)[0]) == "0.0", "never -0.0"
    with pytest.raises(EditError):
        snap((1.0, 2.0), 0.1)
