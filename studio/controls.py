"""The sidebar's callbacks: each turns a click, a typed value or a shortcut into one action of the
studio (an edit of the session, a toggle or the time of the view, a replan, a download). None of
them draws: the action records what changed and the render thread redraws it. Values set from
Python fire the same callbacks with no client; those are not edits (``gui.from_python``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from . import editing, parameters
from .gui import Gui, from_python
from .gui_sync import select_obstacle, show_obstacle_fields

if TYPE_CHECKING:
    from .app import StudioServer


def bind(gui: Gui, st: StudioServer) -> None:
    _bind_timeline(gui, st)
    _bind_edit(gui, st)
    _bind_files(gui, st)
    _bind_params(gui, st)
    _bind_views(gui, st)
    for kind, button in gui.exports.items():
        button.on_click(lambda e, kind=kind: st.download(kind, e.client))


def _bind_timeline(gui: Gui, st: StudioServer) -> None:
    t, view = gui.timeline, st.view
    t.play.on_click(lambda _e: view.play(not view.timeline.playing))
    gui.commands.play.on_trigger(lambda _e: view.play(not view.timeline.playing))

    @t.time.on_update
    def _(e) -> None:
        if not from_python(e):
            view.set_time(float(e.target.value), gui=False)

    @t.speed.on_update
    def _(e) -> None:
        view.timeline.speed = float(e.target.value)


def _bind_edit(gui: Gui, st: StudioServer) -> None:
    ed, session = gui.edit, st.session
    for undo in (ed.undo.on_click, gui.commands.undo.on_trigger):
        undo(lambda _e: session.undo())
    for redo in (ed.redo.on_click, gui.commands.redo.on_trigger, gui.commands.redo_shift.on_trigger):
        redo(lambda _e: session.redo())
    ed.replan.on_click(lambda _e: st.replan())

    @ed.obstacle.on_update
    def _(e) -> None:
        if not from_python(e):
            show_obstacle_fields(gui, session.scene, e.target.value)

    @ed.size.on_update
    def _(e) -> None:
        if not from_python(e):
            name = ed.obstacle.value
            session.edit(lambda s: editing.resize(s, name, e.target.value), "resize")

    @ed.yaw.on_update
    def _(e) -> None:
        if not from_python(e):
            name = ed.obstacle.value
            session.edit(lambda s: editing.set_yaw(s, name, float(e.target.value)), "yaw")

    def add_and_select(make, what: str) -> None:
        """An edit that makes an obstacle (``make(scene) -> (scene, name)``), then picks it."""
        made: dict[str, str] = {}

        def fn(s):
            s2, made["name"] = make(s)
            return s2
        if session.edit(fn, what):
            select_obstacle(gui, session.scene, made["name"])

    ed.add.on_click(lambda _e: add_and_select(editing.add_obstacle, "add"))

    @ed.duplicate.on_click
    def _(_e) -> None:
        name = ed.obstacle.value
        add_and_select(lambda s: editing.duplicate_obstacle(s, name), "duplicate")

    @ed.remove.on_click
    def _(_e) -> None:
        name = ed.obstacle.value
        session.edit(lambda s: editing.remove_obstacle(s, name), "remove")


def _bind_files(gui: Gui, st: StudioServer) -> None:
    f, session = gui.files, st.session

    def save(save_as: str | None = None) -> None:
        st.notify("Scene", session.save(save_as), 3.0)

    f.save.on_click(lambda _e: save())
    gui.commands.save.on_trigger(lambda _e: save())
    f.save_as.on_click(lambda _e: save(f.save_name.value))
    gui.status.restore.on_click(lambda _e: st.restore_autosave())

    @f.open.on_click
    def _(_e) -> None:
        path = session.file_choices().get(f.file.value)
        if path is not None:
            session.open_file(path)

    f.new.on_click(lambda _e: session.new_scene())

    @f.upload.on_upload
    def _(e) -> None:
        up = e.target.value
        session.open_upload(up.name, up.content)


def _bind_params(gui: Gui, st: StudioServer) -> None:
    session = st.session

    def on_param(e: Any, name: str) -> None:
        if from_python(e):
            return
        value = e.target.value
        session.edit(lambda s: parameters.set_param(s, name, value), f"parameter {name}", coalesce=f"param:{name}")

    for name, h in gui.params.fields.items():
        h.on_update(lambda e, name=name: on_param(e, name))
    gui.params.reset.on_click(lambda _e: session.edit(parameters.reset_params, "reset parameters"))


def _bind_views(gui: Gui, st: StudioServer) -> None:
    lay, view = gui.layers, st.view
    for key, cb in lay.checkboxes.items():
        cb.on_update(lambda e, key=key: None if from_python(e) else st.set_toggle(key, e.target.value))
    lay.speed_color.on_update(lambda e: view.set_speed_as_color(e.target.value))
    gui.plots.show.on_update(lambda e: view.set_show_plots(e.target.value))

    @lay.gizmos.on_update
    def _(e) -> None:
        view.show_gizmos = bool(e.target.value)
        st.gizmos.set_visible(view.show_gizmos)
