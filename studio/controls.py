"""The sidebar's callbacks: each turns a click, a typed value or a shortcut into one action of the
studio (an edit of the session, a toggle or the time of the view, a replan, a download). None of
them draws: the action records what changed and the render thread redraws it. Values set from
Python fire the same callbacks with no client; those are not edits (``gui.from_python``).

Every callback is registered through ``on(handle_method, fn)``, which counts the browser events
handled (``StudioServer.handled``, what the soak and the tests wait on). A refused edit from the
sidebar is said in a toast as well as in the status line (``_said``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

from . import camera, editing, parameters
from .gui import Gui, from_python
from .gui_sync import select_obstacle, show_obstacle_fields

if TYPE_CHECKING:
    from .app import StudioServer

Callback = Callable[[Any], Any]


def counted(st: StudioServer, fn: Callback) -> Callback:
    """``fn`` as a callback that counts each browser event once it was handled, whatever came of
    it (values set from Python are not counted)."""

    def cb(e: Any) -> None:
        try:
            fn(e)
        finally:
            if getattr(e, "client", None) is not None:
                st.handled.add("gui")

    return cb


def _said(st: StudioServer, accepted: bool) -> bool:
    """A refused edit typed or clicked in the sidebar: its reason in a toast too, since the status
    line may be scrolled out of sight."""
    if not accepted:
        st.notify_refusal()
    return accepted


def bind(gui: Gui, st: StudioServer) -> None:
    def on(register: Callable[[Callback], Any], fn: Callback) -> None:
        register(counted(st, fn))

    _bind_timeline(gui, st, on)
    _bind_edit(gui, st, on)
    _bind_files(gui, st, on)
    _bind_params(gui, st, on)
    _bind_views(gui, st, on)
    _bind_camera(gui, st, on)
    for kind, button in gui.exports.items():

        def download(e: Any, kind: str = kind) -> None:
            st.download(kind, e.client)

        on(button.on_click, download)


def _bind_timeline(gui: Gui, st: StudioServer, on) -> None:
    t, view = gui.timeline, st.view
    on(t.play.on_click, lambda _e: view.play(not view.timeline.playing))
    on(gui.commands.play.on_trigger, lambda _e: view.play(not view.timeline.playing))

    def time_typed(e) -> None:
        if not from_python(e):
            view.set_time(float(e.target.value), gui=False)

    on(t.time.on_update, time_typed)

    def speed(e) -> None:
        view.timeline.speed = float(e.target.value)

    on(t.speed.on_update, speed)


def _bind_edit(gui: Gui, st: StudioServer, on) -> None:
    ed, session = gui.edit, st.session
    for undo in (ed.undo.on_click, gui.commands.undo.on_trigger):
        on(undo, lambda _e: session.undo())
    for redo in (
        ed.redo.on_click,
        gui.commands.redo.on_trigger,
        gui.commands.redo_shift.on_trigger,
    ):
        on(redo, lambda _e: session.redo())
    on(ed.replan.on_click, lambda _e: st.replan())

    def picked(e) -> None:
        if not from_python(e):
            show_obstacle_fields(gui, session.scene, e.target.value)

    def size(e) -> None:
        if not from_python(e):
            name = ed.obstacle.value
            _said(st, session.edit(lambda s: editing.resize(s, name, e.target.value), "resize"))

    def yaw(e) -> None:
        if not from_python(e):
            name = ed.obstacle.value
            _said(st, session.edit(lambda s: editing.set_yaw(s, name, e.target.value), "yaw"))

    on(ed.obstacle.on_update, picked)
    on(ed.size.on_update, size)
    on(ed.yaw.on_update, yaw)

    def add_and_select(make, what: str) -> None:
        """An edit that makes an obstacle (``make(scene) -> (scene, name)``), then picks it."""
        made: dict[str, str] = {}

        def fn(s):
            s2, made["name"] = make(s)
            return s2

        if _said(st, session.edit(fn, what)):
            select_obstacle(gui, session.scene, made["name"])

    on(ed.add.on_click, lambda _e: add_and_select(editing.add_obstacle, "add"))

    def duplicate(_e) -> None:
        name = ed.obstacle.value
        add_and_select(lambda s: editing.duplicate_obstacle(s, name), "duplicate")

    def remove(_e) -> None:
        name = ed.obstacle.value
        _said(st, session.edit(lambda s: editing.remove_obstacle(s, name), "remove"))

    on(ed.duplicate.on_click, duplicate)
    on(ed.remove.on_click, remove)


def _bind_files(gui: Gui, st: StudioServer, on) -> None:
    f, session = gui.files, st.session

    def save(save_as: str | None = None) -> None:
        msg = session.save(save_as)
        st.notify("Scene", msg, 4.0, color="green" if msg.startswith("saved") else "red")

    on(f.save.on_click, lambda _e: save())
    on(gui.commands.save.on_trigger, lambda _e: save())
    on(f.save_as.on_click, lambda _e: save(f.save_name.value))
    on(gui.status.restore.on_click, lambda _e: st.restore_autosave())
    on(gui.status.discard.on_click, lambda _e: st.discard_autosave())

    def open_chosen(_e) -> None:
        path = session.file_choices().get(f.file.value)
        if path is not None:
            _said(st, session.open_file(path))

    on(f.open.on_click, open_chosen)
    on(f.new.on_click, lambda _e: session.new_scene())

    def upload(e) -> None:
        up = e.target.value
        _said(st, session.open_upload(up.name, up.content))

    on(f.upload.on_upload, upload)


def _bind_params(gui: Gui, st: StudioServer, on) -> None:
    session = st.session

    def on_param(e: Any, name: str) -> None:
        if from_python(e):
            return
        value = e.target.value
        _said(
            st,
            session.edit(
                lambda s: parameters.set_param(s, name, value),
                f"parameter {name}",
                coalesce=f"param:{name}",
            ),
        )

    for name, h in gui.params.fields.items():
        on(h.on_update, lambda e, name=name: on_param(e, name))
    on(
        gui.params.reset.on_click,
        lambda _e: session.edit(parameters.reset_params, "reset parameters"),
    )


def _bind_views(gui: Gui, st: StudioServer, on) -> None:
    lay, view = gui.layers, st.view
    for key, cb in lay.checkboxes.items():
        on(
            cb.on_update,
            lambda e, key=key: None if from_python(e) else st.set_toggle(key, e.target.value),
        )
    on(lay.speed_color.on_update, lambda e: view.set_speed_as_color(e.target.value))
    on(gui.plots.show.on_update, lambda e: view.set_show_plots(e.target.value))

    def gizmos(e) -> None:
        view.show_gizmos = bool(e.target.value)
        st.gizmos.set_visible(view.show_gizmos)

    on(lay.gizmos.on_update, gizmos)


def _cameras_of(st: StudioServer, client: Any) -> list[Any]:
    """The camera of the browser that clicked, or every browser's for a value set from Python."""
    if client is not None:
        return [client.camera]
    return [c.camera for c in st.server.get_clients().values()] if st.server else []


def _bind_camera(gui: Gui, st: StudioServer, on) -> camera.Follower:
    """The *Camera* folder: a preset or *Focus selection* moves the camera of the browser that
    clicked (and stops following the robot); *Follow robot* moves every browser's camera along
    the timeline (``View.add_time_listener``)."""
    cam = gui.camera
    follower = camera.Follower(
        lambda: st.server.get_clients().values() if st.server else (),
        st.shown_plan,
        lambda: st.view.timeline.t,
    )
    st.view.add_time_listener(follower.at_time)
    on(cam.follow.on_update, lambda e: follower.set_on(bool(e.target.value)))

    def stop_following() -> None:
        if cam.follow.value:
            cam.follow.value = False  # its callback stops the follower

    def to_preset(e) -> None:
        stop_following()
        for c in _cameras_of(st, e.client):
            v = camera.view_of(c)
            fov, aspect = (v[2], v[3]) if v is not None else (camera.FOV, camera.ASPECT)
            camera.apply(c, camera.preset(st.scene, str(e.target.value), fov, aspect))

    def focus_selection(e) -> None:
        name = gui.edit.obstacle.value
        try:
            o = st.scene.obstacle(name)
        except KeyError:
            st.notify("Camera", "no obstacle is picked in Edit to focus on", 4.0)
            return
        stop_following()
        for c in _cameras_of(st, e.client):
            v = camera.view_of(c)
            if v is not None:
                camera.apply(c, camera.focus(v[0], v[1], o.center, o.size, v[2], v[3]))

    on(cam.presets.on_click, to_preset)
    on(cam.focus.on_click, focus_selection)
    return follower
