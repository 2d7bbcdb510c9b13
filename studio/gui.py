"""The studio's sidebar, built by functions that return dataclasses of viser handles (one per
folder). Building wires nothing: ``controls.bind`` connects the handles to the studio's actions,
and ``gui_sync`` writes the state into them from the render thread.

``set_value`` is the one way the studio writes a value: a value set from Python fires the
handle's ``on_update`` too (with ``client=None``), which the controls ignore (``from_python``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner_core.scene import Scene

from . import parameters
from .camera import PRESETS
from .gui_edit import DEFAULT_OBSTACLE_FIELDS as DEFAULT_OBSTACLE_FIELDS  # noqa: F401
from .gui_edit import EditPanel, build_edit
from .gui_edit import yaw_field as yaw_field  # noqa: F401
from .layers import LABELS, LAYERS
from .status_bar import bar_html
from .timeline import SPEEDS

Handle = Any  # a viser GUI handle (viser's handle classes are generic and private)
EXPORTS = (
    ("json", "Download plan (JSON)"),
    ("csv", "Download table (CSV, 100 Hz)"),
    ("html", "Download recording (HTML)"),
)


def set_value(handle: Handle | None, value: Any) -> None:
    """Write ``value`` into ``handle`` unless it already shows it (viser sends every write)."""
    if handle is not None and handle.value != value:
        handle.value = value


def from_python(event: Any) -> bool:
    """GUI values set from Python fire on_update too, with no client: those are not edits."""
    return event.client is None


def title_markdown(title: str) -> str:
    return f"**aerial-pnp studio**: {title}"


@dataclass(frozen=True)
class StatusPanel:
    title: Handle
    restore: Handle
    discard: Handle
    status: Handle
    counter: Handle
    details: Handle
    bar: Handle = None  # the status bar pinned at the top (``status_bar.bar_html``)


@dataclass(frozen=True)
class TimelinePanel:
    play: Handle
    time: Handle
    speed: Handle
    phase: Handle
    model: Handle


@dataclass(frozen=True)
class FilesPanel:
    file: Handle
    open: Handle
    new: Handle
    upload: Handle
    upload_plan: Handle  # a plan file, shown as recorded (``studio.recorded``)
    save: Handle
    save_name: Handle
    save_as: Handle


@dataclass(frozen=True)
class ParamsPanel:
    reset: Handle
    fields: dict[str, Handle]  # parameter name -> its input


@dataclass(frozen=True)
class PlotsPanel:
    folder: Handle
    show: Handle
    popout: Handle = None  # checkbox: the charts in a wide floating window (``gui_sync.PlotPanel``)


@dataclass(frozen=True)
class LayersPanel:
    checkboxes: dict[str, Handle]  # layer key -> its checkbox (``LABELS`` too)
    speed_color: Handle
    gizmos: Handle


@dataclass(frozen=True)
class CameraPanel:
    presets: Handle  # a button group: ``camera.PRESETS``
    follow: Handle  # checkbox: the camera follows the robot along the timeline
    focus: Handle  # button: look at the obstacle picked in *Edit*


@dataclass(frozen=True)
class Commands:
    """Keyboard shortcuts (viser's command palette, Ctrl/Cmd+K, lists them too)."""

    undo: Handle
    redo: Handle
    redo_shift: Handle
    save: Handle
    play: Handle
    deselect: Handle  # Escape


@dataclass(frozen=True)
class Gui:
    status: StatusPanel
    timeline: TimelinePanel
    edit: EditPanel
    files: FilesPanel
    params: ParamsPanel
    exports: dict[str, Handle]  # "json", "csv", "html" -> its download button
    plots: PlotsPanel
    layers: LayersPanel
    commands: Commands
    camera: CameraPanel
    legend: Handle  # the legend's markdown (``legend.Legend`` writes it)


def build_status(
    gui, title: str, status_text: str, autosave_found: bool, scenes_dir: Path
) -> StatusPanel:
    bar = gui.add_html(bar_html(None, 0))  # first: it sticks to the top of the sidebar
    t = gui.add_markdown(title_markdown(title))
    restore = gui.add_button(
        "Restore autosave",
        color="yellow",
        visible=autosave_found,
        hint=f"the working scene autosaved in {scenes_dir} before the last stop "
        "(kept aside until you restore or discard it; undo goes back)",
    )
    discard = gui.add_button(
        "Discard autosave",
        visible=autosave_found,
        hint="delete that autosave (the next one, if an earlier stop left more, is offered then)",
    )
    with gui.add_folder("Status"):
        return StatusPanel(
            t,
            restore,
            discard,
            gui.add_text("Status", status_text, disabled=True),
            gui.add_number("Plans drawn", 0, disabled=True),
            gui.add_markdown("Planning..."),
            bar,
        )


def build_timeline(gui) -> TimelinePanel:
    with gui.add_folder("Timeline"):
        return TimelinePanel(
            gui.add_button("Play", icon=None),
            gui.add_slider("Time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0),
            gui.add_dropdown("Speed", SPEEDS, initial_value="1"),
            gui.add_text("Phase", "-", disabled=True),
            gui.add_text(
                "Collision model",
                "-",
                disabled=True,
                hint="what the verifier checks now: the flying sphere, or near a task "
                "(t_approach to t_depart) the rotor disk and the shape polyhedron",
            ),
        )


def build_files(gui, file_names: tuple[str, ...], scenes_dir: Path, stem: str) -> FilesPanel:
    names = file_names or ("(none)",)
    with gui.add_folder("Scene files", expand_by_default=False):
        return FilesPanel(
            gui.add_dropdown("File", names, initial_value=names[0]),
            gui.add_button("Open", hint="open the chosen file (undo goes back)"),
            gui.add_button("New empty scene"),
            gui.add_upload_button("Open from computer...", mime_type="application/json"),
            gui.add_upload_button(
                "Open plan from computer...",
                mime_type="application/json",
                hint="a plan file (Download plan, aerial-pnp plan --out), shown as it was "
                "planned; read-only until you edit, which replans from its scene",
            ),
            gui.add_button("Save scene", hint=f"bundled scenes are saved into {scenes_dir}"),
            gui.add_text("Save as name", stem),
            gui.add_button("Save as", hint=f"into {scenes_dir}"),
        )


def build_params(gui, scene: Scene) -> ParamsPanel:
    vals = parameters.values(scene)
    specs = {s.name: s for s in parameters.param_specs()}
    fields: dict[str, Handle] = {}
    with gui.add_folder("Parameters", expand_by_default=False):
        reset = gui.add_button("Reset to paper values")
        for group, names in parameters.GROUPS:
            with gui.add_folder(group, expand_by_default=group == "Limits"):
                for name in names:
                    s, v = specs[name], vals[name]
                    if s.kind == "choice":
                        fields[name] = gui.add_dropdown(
                            s.label, s.options, initial_value=v, hint=s.help
                        )
                    elif s.kind == "vec3":
                        fields[name] = gui.add_vector3(
                            s.label, tuple(float(x) for x in v), step=s.step, hint=s.hint
                        )
                    else:
                        fields[name] = gui.add_number(s.label, v, step=s.step, hint=s.hint)
    return ParamsPanel(reset, fields)


def build_exports(gui) -> dict[str, Handle]:
    with gui.add_folder("Export", expand_by_default=False):
        return {kind: gui.add_button(label) for kind, label in EXPORTS}


def build_plots(gui) -> PlotsPanel:
    with gui.add_folder("Plots", expand_by_default=False) as folder:
        return PlotsPanel(
            folder,
            gui.add_checkbox("Show plots", True),
            gui.add_checkbox(
                "Pop out plots",
                False,
                hint="the charts in a wide window of their own over the 3D view (drag it by its "
                "title; untick to bring them back here)",
            ),
        )


def build_camera(gui) -> CameraPanel:
    with gui.add_folder("Camera"):
        return CameraPanel(
            gui.add_button_group(
                "View", PRESETS, hint="top, side or three-quarter view of the room"
            ),
            gui.add_checkbox(
                "Follow robot",
                False,
                hint="the camera looks at the robot as the timeline plays or is scrubbed "
                "(orbit and zoom as you like)",
            ),
            gui.add_button("Focus selection", hint="look at the obstacle picked in Edit"),
        )


def build_legend(gui) -> Handle:
    """The legend's panel, empty until ``legend.Legend`` writes it."""
    with gui.add_folder("Legend"):
        return gui.add_markdown("")


def build_layers(gui, toggles: dict[str, bool], show_gizmos: bool) -> LayersPanel:
    with gui.add_folder("Layers", expand_by_default=False):
        boxes = {spec.key: gui.add_checkbox(spec.label, toggles[spec.key]) for spec in LAYERS}
        boxes[LABELS.key] = gui.add_checkbox(
            LABELS.label, toggles.get(LABELS.key, LABELS.default), hint="names in the 3D view"
        )
        return LayersPanel(
            boxes,
            gui.add_checkbox("Speed as colour", True),
            gui.add_checkbox("Edit gizmos", show_gizmos),
        )


def build_commands(gui) -> Commands:
    return Commands(
        gui.add_command("Undo", description="undo the last edit", hotkey="Z", modifier="cmd/ctrl"),
        gui.add_command("Redo", description="redo", hotkey="Y", modifier="cmd/ctrl"),
        gui.add_command("Redo ", description="redo", hotkey="Z", modifier="cmd/ctrl+shift"),
        gui.add_command(
            "Save scene", description="save the scene", hotkey="S", modifier="cmd/ctrl"
        ),
        gui.add_command("Play / pause", description="the timeline", hotkey="P", modifier="alt"),
        gui.add_command("Deselect", description="clear the selection", hotkey="escape"),
    )


def build_gui(
    gui,
    *,
    title: str,
    status_text: str,
    autosave_found: bool,
    scenes_dir: Path,
    scene: Scene,
    file_names: tuple[str, ...],
    stem: str,
    toggles: dict[str, bool],
    show_gizmos: bool,
) -> Gui:
    """The whole sidebar, top to bottom, in the order ``docs/studio.md`` describes it (the
    camera and the legend after the plots, the legend just above the layers' toggles)."""
    status = build_status(gui, title, status_text, autosave_found, scenes_dir)
    timeline = build_timeline(gui)
    edit = build_edit(gui, scene)
    files = build_files(gui, file_names, scenes_dir, stem)
    params = build_params(gui, scene)
    exports = build_exports(gui)
    plots = build_plots(gui)
    camera = build_camera(gui)
    legend = build_legend(gui)
    layers = build_layers(gui, toggles, show_gizmos)
    return Gui(
        status,
        timeline,
        edit,
        files,
        params,
        exports,
        plots,
        layers,
        build_commands(gui),
        camera,
        legend,
    )
