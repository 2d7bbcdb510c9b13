"""The sidebar's callbacks: each turns a click, a typed value or a shortcut into one action of the
studio (an edit of the session, a toggle or the time of the view, a replan, a download). None of
them draws: the action records what changed and the render thread redraws it. Values set from
Python fire the same callbacks with no client; those are not edits (``gui.from_python``).

Every callback is registered through ``on(handle_method, fn)``, which counts the browser events
handled (``StudioServer.handled``, what the soak and the tests wait on). A refused edit from the
sidebar is said in a toast as well as in the status line (``_said``)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

from . import camera, editing, edits_tasks, parameters
from .edits_tasks import snap
from .gui import Gui, from_python
from .selection import default_selection, pick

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
    _bind_selection(gui, st, on)
    _bind_fields(gui, st, on)
    _bind_obstacles(gui, st, on)
    _bind_tasks(gui, st, on)
    _bind_room(gui, st, on)


def _selected(st: StudioServer) -> str | None:
    return st.session.selection.current(st.session.scene)


def _edit_selected(st: StudioServer, e: Any, make, what: str) -> None:
    """A typed value ``e`` (not one set from Python) as the edit ``make(scene, name, value)`` of
    the selection; nothing when nothing is selected. Values typed into one field of one item
    (by its place: a name typed key by key renames it at each key) are one undo step."""
    name = _selected(st)
    if from_python(e) or name is None:
        return
    value, key = e.target.value, f"{what}:{editing.edit_names(st.session.scene).index(name)}"
    _said(st, st.session.edit(lambda s: make(s, name, value), what, coalesce=key))


def _bind_selection(gui: Gui, st: StudioServer, on) -> None:
    """A click on an item selects it; a click on empty space (``selection.pick`` finds nothing
    under the ray: the item's own click comes separately), Escape or "(none)" deselects."""
    session, sel = st.session, st.session.selection

    def picked(name: str, _client: Any) -> None:
        try:
            sel.select(session.scene, name)
        finally:
            st.handled.add("pick")

    st.drawer.on_pick = picked
    if st.server is not None:

        def clicked(e: Any) -> None:
            try:
                if pick(session.scene, e.ray_origin, e.ray_direction) is None:
                    sel.clear()
            finally:
                st.handled.add("click")

        st.server.scene.on_click()(clicked)
    on(gui.commands.deselect.on_trigger, lambda _e: sel.clear())

    def chosen(e: Any) -> None:
        if not from_python(e):
            sel.select(session.scene, e.target.value)

    on(gui.edit.selected.on_update, chosen)


def _bind_fields(gui: Gui, st: StudioServer, on) -> None:
    ed = gui.edit

    def position(s, name: str, xyz) -> Any:
        return editing.move(s, name, snap([round(float(x), 3) for x in xyz], st.session.snap_step))

    on(ed.position.on_update, lambda e: _edit_selected(st, e, position, "position"))
    on(ed.size.on_update, lambda e: _edit_selected(st, e, editing.resize, "resize"))
    on(ed.yaw.on_update, lambda e: _edit_selected(st, e, editing.set_yaw, "yaw"))
    on(ed.name.on_update, lambda e: _edit_selected(st, e, edits_tasks.rename, "rename"))
    on(ed.kind.on_update, lambda e: _edit_selected(st, e, edits_tasks.set_task_kind, "kind"))


def _add_and_select(st: StudioServer, make, what: str) -> None:
    """An edit that makes an item (``make(scene) -> (scene, edit name)``), then selects it."""
    made: dict[str, str] = {}

    def fn(s):
        s2, made["name"] = make(s)
        return s2

    if _said(st, st.session.edit(fn, what)):
        st.session.selection.select(st.session.scene, made["name"])


def _bind_obstacles(gui: Gui, st: StudioServer, on) -> None:
    ed, session = gui.edit, st.session
    on(ed.add.on_click, lambda _e: _add_and_select(st, editing.add_obstacle, "add"))

    def duplicate(_e) -> None:
        name = _selected(st)
        if name is not None:
            _add_and_select(st, lambda s: editing.duplicate_obstacle(s, name), "duplicate")

    def remove(_e) -> None:
        """The selection falls to the first obstacle left, as the panel's list always did."""
        name = _selected(st)
        if name is not None and _said(
            st, session.edit(lambda s: editing.remove_obstacle(s, name), "remove")
        ):
            session.selection.select(session.scene, default_selection(session.scene))

    on(ed.duplicate.on_click, duplicate)
    on(ed.remove.on_click, remove)


def _bind_tasks(gui: Gui, st: StudioServer, on) -> None:
    ed, session = gui.edit, st.session
    for button, kind in ((ed.add_pick, "pick"), (ed.add_place, "place")):
        on(
            button.on_click,
            lambda _e, kind=kind: _add_and_select(
                st, lambda s: edits_tasks.add_task(s, kind), f"add {kind}"
            ),
        )

    def remove(_e) -> None:
        name = _selected(st)
        if name is not None and _said(
            st, session.edit(lambda s: edits_tasks.remove_task(s, name), "remove task")
        ):
            session.selection.clear()

    on(ed.remove_task.on_click, remove)
    for button, delta in ((ed.task_up, -1), (ed.task_down, 1)):

        def move(_e, delta: int = delta) -> None:
            name = _selected(st)
            if name is not None:
                _add_and_select(st, lambda s: edits_tasks.move_task(s, name, delta), "reorder")

        on(button.on_click, move)


def _bind_room(gui: Gui, st: StudioServer, on) -> None:
    """The room's bounds (a typed min with the max in force, and the other way round) and the
    snap grid."""
    ed, session = gui.edit, st.session

    def bounds(e, lo: bool) -> None:
        if from_python(e):
            return
        v = e.target.value

        def fn(s):
            b = s.bounds
            return (
                edits_tasks.set_bounds(s, v, b.max) if lo else edits_tasks.set_bounds(s, b.min, v)
            )

        _said(st, session.edit(fn, "bounds"))

    on(ed.bounds_min.on_update, lambda e: bounds(e, True))
    on(ed.bounds_max.on_update, lambda e: bounds(e, False))

    def snap_step(e) -> None:
        v = e.target.value
        session.snap_step = float(v) if isinstance(v, (int, float)) and v > 0 else 0.0

    on(ed.snap.on_update, snap_step)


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

    def upload_plan(e) -> None:
        up = e.target.value
        _said(st, st.open_plan_upload(up.name, up.content))

    on(f.upload_plan.on_upload, upload_plan)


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
