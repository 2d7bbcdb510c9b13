"""The sidebar's Edit folder (``gui.build_gui`` builds it through ``build_edit``): the
selection's fields and the buttons that add, remove and reorder obstacles and tasks, the room's
bounds and the snap grid. ``gui_sync.show_selection`` writes the selection into it;
``controls._bind_edit`` turns its events into edits."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from planner_core.scene import Scene

from .editing import edit_names

Handle = Any  # a viser GUI handle, as in ``gui``
DEFAULT_OBSTACLE_FIELDS = ((0.4, 0.4, 0.4), 0.0)


@dataclass(frozen=True)
class EditPanel:
    """The Edit folder: it edits the selection (``selection.Selection``); the fields that do not
    apply to what is selected are disabled."""

    undo: Handle
    redo: Handle
    replan: Handle
    selected: Handle  # dropdown: "(none)" and every edit name
    position: Handle
    size: Handle  # obstacles
    yaw: Handle  # tasks and obstacles
    name: Handle  # obstacles
    kind: Handle  # tasks: pick or place
    add: Handle
    duplicate: Handle
    remove: Handle
    add_pick: Handle
    add_place: Handle
    remove_task: Handle
    task_up: Handle
    task_down: Handle
    bounds_min: Handle
    bounds_max: Handle
    snap: Handle

    @property
    def obstacle(self) -> Handle:
        """The Selected dropdown (its old name: it offered only the obstacles)."""
        return self.selected


TASK_BUTTONS = ("Add pick task", "Add place task", "Remove task", "Move task up", "Move task down")
SELECT_HINT = "what the fields below edit: or click it in the view; Escape deselects"
SNAP_HINT = "dragged and typed positions snap to this grid; 0: off"


def build_edit(gui, scene: Scene) -> EditPanel:
    """The Edit folder with nothing selected yet (``gui_sync.show_selection`` fills it)."""
    size, yaw = DEFAULT_OBSTACLE_FIELDS
    lo, hi = tuple(scene.bounds.min), tuple(scene.bounds.max)
    with gui.add_folder("Edit"):
        undo, redo, replan = (gui.add_button(w) for w in ("Undo", "Redo", "Replan"))
        selected = gui.add_dropdown(
            "Selected", ["(none)"] + edit_names(scene), initial_value="(none)", hint=SELECT_HINT
        )
        fields = (
            gui.add_vector3("Position [m]", lo, step=0.001, hint="rounded to the mm"),
            gui.add_vector3("Size [m]", size, step=0.05, min=(0.01, 0.01, 0.01)),
            yaw_field(gui, yaw),
            gui.add_text("Name", "", hint="an obstacle's name: unique, not empty"),
            gui.add_dropdown("Task kind", ("pick", "place"), initial_value="pick"),
        )
        obstacle_buttons = (
            gui.add_button("Add obstacle"),
            gui.add_button("Duplicate obstacle"),
            gui.add_button("Remove obstacle", color="red"),
        )
        tasks = tuple(
            gui.add_button(w, color="red" if "Remove" in w else None) for w in TASK_BUTTONS
        )
        room = (
            gui.add_vector3("Room min [m]", lo, step=0.1),
            gui.add_vector3("Room max [m]", hi, step=0.1),
            gui.add_number("Snap [m]", 0.0, min=0.0, step=0.05, hint=SNAP_HINT),
        )
    return EditPanel(undo, redo, replan, selected, *fields, *obstacle_buttons, *tasks, *room)  # type: ignore[call-arg]


YAW_STEP_DEG = 5.0
"""The yaw field's arrows turn by this [deg]; it shows and takes tenths of a degree."""


def yaw_field(gui, yaw: float) -> Handle:
    # viser derives the decimals shown (and kept from typing) from the step: 5 would round
    # -105.5 to -105. One decimal, with arrows that still step by 5.
    h = gui.add_number(
        "Yaw [deg]", yaw, step=YAW_STEP_DEG, hint="turned about z; normalised into (-180, 180]"
    )
    h.precision = 1
    return h
