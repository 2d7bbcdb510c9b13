"""Scene files (studio.files and the server's open/save/autosave): the user folder and its
overrides, bundled scenes never overwritten, atomic saves (a write that raises half-way leaves the
old file and the unsaved state), refused files leave the scene untouched, undoable opens, the
autosave written after each edit and offered on the next start, and the File list's entry of the
open file."""

from __future__ import annotations

import json
import os

import pytest
from deadlines import FIRST_PLAN_DEADLINE_S

from planner_core.errors import SceneError
from planner_core.scene import load_scene, save_scene
from studio import editing, files


def test_user_folder_override_env_and_default(tmp_path, monkeypatch):
    monkeypatch.setenv(files.SCENES_ENV, str(tmp_path / "env"))
    assert files.user_scenes_dir() == tmp_path / "env"
    assert files.user_scenes_dir(tmp_path / "arg") == tmp_path / "arg"
    monkeypatch.delenv(files.SCENES_ENV)
    monkeypatch.setenv(
        "HOME", str(tmp_path / "home")
    )  # never the real home: its ~/.aerial-pnp would move
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert (
        files.user_scenes_dir() == tmp_path / "data" / "aerial-pnp" / "scenes"
    )  # planner_core.userdirs


def test_save_targets_never_a_bundled_file(tmp_path):
    bundled = files.bundled_scenes()
    assert {p.name for p in bundled} >= {
        "aerial_retrieval.json",
        "aerial_transport.json",
        "collision_avoidance.json",
    }
    assert files.save_target(bundled[0], tmp_path) == tmp_path / bundled[0].name
    mine = tmp_path / "mine.json"
    assert files.save_target(mine, tmp_path / "other") == mine
    assert files.save_target(None, tmp_path) == tmp_path / files.UNTITLED
    assert files.save_target(mine, tmp_path, "My scene 2") == tmp_path / "My_scene_2.json"
    with pytest.raises(ValueError):
        files.safe_file_name(" ../ ")


def test_upload_parsing_refuses_with_the_message():
    with pytest.raises(SceneError, match="not valid JSON"):
        files.parse_upload("x.json", b"{nope")
    with pytest.raises(SceneError, match="start"):
        files.parse_upload(
            "x.json",
            json.dumps(
                {"bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}, "start": [5, 0, 0]}
            ).encode(),
        )


@pytest.fixture()
def local_studio(simple_scene, tmp_path):
    """A studio of its own with the planner in-process (fast to start), saving into tmp_path."""
    from studio.app import StudioServer

    path = tmp_path / "work" / "simple.json"
    save_scene(simple_scene, path)
    st = StudioServer(simple_scene, path, planner_process=False, scenes_dir=tmp_path / "user")
    st.start("127.0.0.1", 0)
    assert st.wait_drawn(timeout=FIRST_PLAN_DEADLINE_S)
    yield st
    st.stop()


def test_unsaved_marker_save_and_autosave(local_studio, tmp_path):
    st = local_studio
    assert not st.unsaved and not st.title().startswith("*")
    assert st.apply_edit("start", (-2.0, 0.5, 1.5))
    assert st.unsaved and st.title().startswith("* ")
    auto = files.autosave_path(st.scenes_dir)
    assert load_scene(auto) == st.scene, "the autosave follows each edit"
    assert st.wait_drawn()
    assert st.gui.status.title.content.endswith(st.title())
    msg = st.save()
    assert msg == f"saved {st.scene_path}" and st.scene_path == tmp_path / "work" / "simple.json"
    assert load_scene(st.scene_path) == st.scene and not st.unsaved
    assert not auto.exists(), "a save removes the autosave"


def test_a_save_killed_half_way_leaves_the_old_file(local_studio, monkeypatch):
    st = local_studio
    path = st.scene_path
    before = path.read_bytes()
    assert st.apply_edit("start", (-2.0, -0.5, 1.5))

    def boom(*a, **k):
        raise OSError("disk pulled out")

    monkeypatch.setattr(os, "replace", boom)  # the rename at the end of the atomic write fails
    msg = st.save()
    monkeypatch.undo()
    assert msg.startswith("not saved") and "disk pulled out" in msg
    assert path.read_bytes() == before, "the old file is intact"
    load_scene(path)
    assert st.unsaved
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")], (
        "no temporary file left"
    )

    class Half:  # a write that dies after writing part of the file
        def __init__(self, f):
            self.f = f

        def __getattr__(self, k):
            return getattr(self.f, k)

        def __enter__(self):
            return self

        def __exit__(self, *e):
            self.f.close()

        def write(self, text):
            self.f.write(text[: len(text) // 2])
            raise OSError("killed")

    real_fdopen = os.fdopen
    monkeypatch.setattr(os, "fdopen", lambda *a, **k: Half(real_fdopen(*a, **k)))
    msg = st.save()
    monkeypatch.undo()
    assert "killed" in msg and path.read_bytes() == before


def test_saving_a_bundled_scene_goes_to_the_user_folder(tmp_path):
    from studio.app import StudioServer

    src = files.BUNDLED_DIR / "aerial_retrieval.json"
    original = src.read_bytes()
    st = StudioServer(load_scene(src), src, planner_process=False, scenes_dir=tmp_path / "user")
    st.start("127.0.0.1", 0)
    try:
        assert st.edit(
            lambda s: editing.move(s, "start", (s.start[0], s.start[1], s.start[2] - 0.1))
        )
        msg = st.save()
        assert st.scene_path == tmp_path / "user" / "aerial_retrieval.json" and "user" in msg
        assert src.read_bytes() == original
        assert "mine/aerial_retrieval.json" in st.file_choices()
        st.save("copy of it")
        assert (tmp_path / "user" / "copy_of_it.json").is_file()
    finally:
        st.stop()


def test_open_refuses_a_bad_file_and_is_undoable(local_studio, tmp_path):
    st = local_studio
    before = st.snapshot()
    bad = tmp_path / "bad.json"
    bad.write_text('{"bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}, "start": [5, 0, 0]}')
    assert not st.open_file(bad)
    assert st.snapshot() == before and "start" in st.refusal and str(bad) in st.refusal
    assert not st.open_upload("up.json", b"[1, 2]")
    assert st.snapshot() == before and "JSON object" in st.refusal
    plan0 = st.plan
    other = files.BUNDLED_DIR / "collision_avoidance.json"
    assert st.open_file(other)
    assert st.wait_drawn(timeout=FIRST_PLAN_DEADLINE_S)
    assert st.scene_path == other and not st.unsaved and st.plan.scene == st.scene
    assert st.undo()
    assert st.snapshot() == before
    assert st.wait_drawn()
    assert st.plan is plan0, "undo shows the very plan of the restored scene"
    st.new_scene()
    assert st.scene_path is None and not st.scene.tasks and st.unsaved


def test_the_autosave_is_offered_on_the_next_start(simple_scene, tmp_path):
    from studio.app import StudioServer

    folder = tmp_path / "user"
    edited = editing.move(simple_scene, "start", (-2.0, 1.0, 1.5))
    files.write_autosave(edited, folder)  # what a crashed server left behind
    st = StudioServer(simple_scene, None, planner_process=False, scenes_dir=folder)
    st.start("127.0.0.1", 0)
    try:
        assert st.wait_drawn(timeout=FIRST_PLAN_DEADLINE_S)
        assert (
            st.autosave_found == edited
            and st.gui.status.restore.visible
            and st.gui.status.discard.visible
        )
        assert st.restore_autosave()
        assert st.scene == edited and st.autosave_found is None
        assert st.wait_drawn()
        assert not st.gui.status.restore.visible and not st.gui.status.discard.visible
        assert load_scene(files.autosave_path(folder)) == edited, (
            "the working scene's own autosave holds it"
        )
        assert files.crashed_autosaves(folder) == [], "and only then the file set aside is removed"
        assert st.undo() and st.scene == simple_scene
    finally:
        st.stop()
    assert StudioServer(simple_scene, autosave=False, scenes_dir=folder).autosave_found is None


def _session(scene, folder):
    """A studio session on ``folder`` as a (re)started server makes it, without the server."""
    from studio.session import Session

    return Session(scene, None, folder, True, lambda _c: None, lambda *_a: None)


def test_edits_before_restoring_never_overwrite_the_crashed_autosave(simple_scene, tmp_path):
    folder = tmp_path / "user"
    first = _session(simple_scene, folder)
    assert first.apply_edit("start", (-2.0, 1.0, 1.5))
    lost_work = first.scene
    del first  # the crash: nothing of the session runs any more, its autosave stays
    second = _session(simple_scene, folder)
    assert second.autosave_found == lost_work
    for y in (0.2, 0.4, -0.6):  # edits made before anybody clicked Restore autosave
        assert second.apply_edit("end", (-2.0, y, 1.5))
    assert load_scene(files.autosave_path(folder)) == second.scene, (
        "the new session autosaves as before"
    )
    assert second.autosave_found == lost_work, "the crashed session's autosave is still there"
    del second  # a second crash
    third = _session(simple_scene, folder)
    newest = third.scene
    assert third.autosave_found is not None and third.autosave_found.end == (-2.0, -0.6, 1.5)
    assert third.discard_autosave(), "the second session's edits: not wanted"
    assert third.autosave_found == lost_work, "the first session's edits are offered next"
    assert third.restore_autosave() and third.scene == lost_work and third.autosave_found is None
    assert third.undo() and third.scene == newest
    assert files.crashed_autosaves(folder) == [] and not files.user_scenes(folder)


def test_an_autosave_set_aside_twice_is_kept_once_and_a_broken_one_is_left_alone(
    simple_scene, tmp_path
):
    folder = tmp_path / "user"
    edited = editing.move(simple_scene, "start", (-2.0, 1.0, 1.5))
    files.write_autosave(edited, folder)
    aside = files.set_aside_autosave(folder)
    assert aside is not None and aside.name.startswith(files.CRASHED_PREFIX)
    files.write_autosave(edited, folder)  # the same scene again (restored, then a crash)
    assert files.set_aside_autosave(folder) == aside and files.crashed_autosaves(folder) == [aside]
    broken = folder / f"{files.CRASHED_PREFIX}19990101-000000.json"
    broken.write_text("{ not json")
    s = _session(simple_scene, folder)
    assert s.autosave_found == edited and s.restore_autosave() and s.autosave_found is None
    assert broken.read_text() == "{ not json", "a file that does not validate is never deleted"


def test_the_file_list_offers_the_open_file(tmp_path):
    choices = {"bundled/a.json": tmp_path / "a.json", "mine/b.json": tmp_path / "b.json"}
    assert files.open_entry(choices, tmp_path / "b.json") == "mine/b.json"
    assert files.open_entry(choices, tmp_path / "x" / "c.json") == "(c.json)"
    assert files.open_entry(choices, None) == files.NO_FILE
    where: list = [tmp_path / "a.json"]
    lister = files.OpenFiles(lambda: choices, lambda: where[0], lambda: "(plan p.json)")
    first = lister()
    assert first.current == "bundled/a.json" and first.moved and tuple(first) == tuple(choices)
    assert not lister().moved, "the same open file: the list is not set again"
    where[0] = None
    none = lister()
    assert none.moved and none.current == "(plan p.json)" and none.names[0] == "(plan p.json)"
