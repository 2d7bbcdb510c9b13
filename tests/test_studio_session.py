"""The session without a server (studio.session): an edit records what to redraw and hands the
new scene to planning, a refused edit keeps the scene and says why, a drag is one undo step, and
a refused drag's end puts the gizmos back and replans the scene it kept."""

from __future__ import annotations

import pytest

from studio import editing
from studio.changes import Change
from studio.session import Session


@pytest.fixture()
def session(simple_scene, tmp_path):
    marks: list[Change] = []
    planned: list[tuple] = []
    s = Session(
        simple_scene,
        None,
        tmp_path,
        False,
        marks.append,
        lambda scene, t0, phase: planned.append((scene, phase)),
    )
    return s, marks, planned


def test_an_edit_marks_the_scene_and_plans_it(session):
    s, marks, planned = session
    assert s.apply_edit("start", (-2.0, 0.5, 1.5))
    assert s.scene.start == (-2.0, 0.5, 1.5) and s.refusal is None
    assert planned == [(s.scene, "end")]
    assert marks[-1] == Change.SCENE | Change.TITLE | Change.FIELDS
    assert s.undo() and s.scene.start == (-2.0, 0.0, 1.5)


def test_a_refused_edit_keeps_the_scene_and_plans_nothing(session):
    s, marks, planned = session
    before = s.scene
    assert not s.edit(lambda sc: editing.resize(sc, "block", (0.5, -1.0, 1.0)))
    assert s.scene is before and "size" in s.refusal
    assert marks == [Change.STATUS] and planned == []


def test_a_drag_is_one_undo_step_and_its_updates_keep_the_fields(session):
    s, marks, planned = session
    before = s.scene
    s.apply_edit("block", (0.0, 0.0, 1.4), phase="start")
    for k in range(1, 4):
        assert s.apply_edit("block", (0.0, 0.1 * k, 1.4), phase="update")
    assert Change.FIELDS not in marks[-1], "the fields follow at the end of a drag, not during it"
    assert s.apply_edit("block", (0.0, 0.4, 1.4), phase="end")
    assert [p for _, p in planned] == ["update"] * 3 + ["end"]
    assert s.undo() and s.scene == before and not s.history.can_undo


def test_a_refused_drag_end_puts_the_gizmos_back_and_replans_the_kept_scene(session):
    s, marks, planned = session
    s.apply_edit("block", (0.0, 0.0, 1.4), phase="start")
    assert s.apply_edit("block", (0.0, 0.3, 1.4), phase="update")
    kept = s.scene
    assert not s.apply_edit("block", (0.0, 99.0, 1.4), phase="end")
    assert (
        s.scene is kept
        and marks[-2:] == [Change.STATUS, Change.GIZMOS]
        and planned[-1] == (kept, "end")
    )
    assert s.undo() and s.scene.obstacle("block").center == (0.0, 0.0, 1.4)


def test_the_selection_follows_the_edits_undo_and_redo(session, simple_scene):
    from studio import edits_tasks

    s, marks, _ = session
    assert s.selection.name == "block", "a studio starts with its first obstacle selected"
    assert s.apply_edit("start", (-2.0, 0.5, 1.5)) and s.selection.name == "start", (
        "what is dragged is selected"
    )
    assert Change.GIZMOS in marks[-2] and Change.FIELDS in marks[-2]
    assert s.edit(lambda sc: editing.add_obstacle(sc)[0]) and s.selection.name == "box-1", (
        "an added obstacle is selected"
    )
    assert s.edit(lambda sc: edits_tasks.rename(sc, "box-1", "crate"))
    assert s.selection.name == "crate", "a renamed obstacle stays selected"
    assert s.undo() and s.selection.name == "box-1", "undoing the rename goes back to its name"
    assert s.undo() and s.selection.name is None, "an undo that removes the selection deselects"
    assert s.redo() and s.selection.name == "box-1"
    assert s.edit(lambda sc: editing.remove_obstacle(sc, "box-1")) and s.selection.name is None
    assert s.selection.select(s.scene, "task-0") and s.selection.name == "task-0"
    assert s.edit(lambda sc: edits_tasks.remove_task(sc, "task-0")) and s.selection.name is None


def test_a_drag_snaps_to_the_grid_and_puts_the_gizmo_on_the_snapped_point(session):
    import numpy as np

    s, marks, _ = session
    s.snap_step = 0.25
    assert s.drag("block", "start", np.array([0.0, 0.0, 1.4]), None, None)
    assert s.drag("block", "update", np.array([0.13, -0.4, 1.4]), None, None)
    assert s.scene.obstacle("block").center == (0.25, -0.5, 1.5)
    marks.clear()
    assert s.drag("block", "end", np.array([0.3, -0.38, 1.37]), None, None)
    assert s.scene.obstacle("block").center == (0.25, -0.5, 1.25)
    assert Change.GIZMOS in marks[-1], "the gizmo is put on the snapped position at the release"
    s.snap_step = 0.0
    assert s.drag("start", "end", np.array([-2.013, 0.0, 1.5]), None, None)
    assert s.scene.start == (-2.013, 0.0, 1.5), "no grid: the position as dragged"


def test_another_document_is_planned_as_opened_and_an_edit_is_not(session, simple_scene, tmp_path):
    """An Open (and an undo back across it) starts another document: its plan is an "open", a
    final state whose ghost and change line start afresh (``planning.PlanJob.opened``)."""
    from studio.planning import PlanJob, Planning

    s, _, planned = session
    other = simple_scene.model_copy(update={"title": "another file"})
    s.open_scene(other, tmp_path / "other.json")
    assert planned[-1] == (other, "open")
    assert s.apply_edit("start", (-2.0, 0.5, 1.5)) and planned[-1][1] == "end"
    assert s.undo() and planned[-1][1] == "end", "an undo within the document"
    assert s.undo() and planned[-1] == (simple_scene, "open"), "an undo back to the first file"
    jobs: list[PlanJob] = []
    p = Planning(planner=lambda scene: None)
    p.worker = type("W", (), {"submit": lambda self, job, **kw: jobs.append(job) or 1})()
    p.submit(simple_scene, False, phase="open")
    p.submit(simple_scene, False, phase="end")
    assert [j.opened for j in jobs] == [True, False] and all(j.keep for j in jobs)
