"""Direct editing in a real browser (headless Debian Chromium, Playwright): a real mouse click at
the projected screen position of an obstacle selects it (outlined, and the only gizmo), a click
on empty space and a real Escape key press deselect, a drag of the gizmo with the real mouse
replans, a position typed in the Edit panel moves the item (snapped to the grid) and replans,
invalid edits (an obstacle taller than the room, a position outside it, a duplicate name) are
refused with the message on the page and leave the scene as it was, and tasks added and removed
with the buttons replan. One studio and one page for the module.

The screen position of an item comes from the browser's camera as the server sees it
(``client.camera``: pose, fov, image size; ``studio.browser.page_point``)."""

from __future__ import annotations

import pytest
from page_waits import DEADLINE_S, panel_input, until

from studio.browser import barrier, open_studio, page_point, show_toasts

VIEW = (900, 700)


@pytest.fixture(scope="module")
def page_client(browser, studio):
    page, client = open_studio(browser, studio, *VIEW)
    page.set_default_timeout(DEADLINE_S * 1000)
    yield page, client
    page.close()


_input, _until = panel_input, until


def _settle(studio, client):
    assert studio.wait_drawn(timeout=DEADLINE_S)
    barrier(client, timeout=DEADLINE_S)


def _selected(studio):
    return studio.session.selection.current(studio.scene)


def _escape(page, studio, client) -> None:
    """A real Escape key press, until nothing is selected. Out of any field first (as after a
    click on the canvas): viser's hotkeys, like a browser's, leave the keys typed in a field
    alone."""
    page.bring_to_front()
    page.evaluate("() => document.activeElement && document.activeElement.blur()")
    page.keyboard.press("Escape")
    _until(lambda: _selected(studio) is None, what="Escape deselecting")
    _settle(studio, client)


def _click_block(page, studio, client) -> None:
    """A real mouse click where the block's centre shows on the page (from the browser's camera
    as the server sees it), until the block is selected. Deselects first: the selection's own
    gizmo sits where it is clicked."""
    if _selected(studio) is not None:
        _escape(page, studio, client)
    n = studio.handled.total("click")
    page.mouse.click(*page_point(page, client, studio.scene.obstacle("block").center))
    _until(lambda: studio.handled.total("click") > n, what="the click handled")
    _until(lambda: _selected(studio) == "block", what="the block selected by the click")
    _settle(studio, client)


def test_a_click_selects_an_obstacle_with_one_gizmo_and_escape_deselects(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    assert _selected(studio) == "block", "the studio starts with the first obstacle selected"
    _escape(page, studio, client)
    assert studio.gizmos.names() == [], "no selection, no gizmo"
    assert _input(page, "Selected").input_value() == "(none)"
    assert _input(page, "Size [m]").is_disabled(), "nothing selected: no size to edit"

    _click_block(page, studio, client)
    assert studio.gizmos.names() == ["block"], "exactly one gizmo: the selection's"
    _until(lambda: _input(page, "Selected").input_value() == "block", what="the page's Selected")
    assert _input(page, "Size [m]").is_enabled()

    # empty space: the top left corner of the canvas looks at the sky
    box = page.locator("canvas").first.bounding_box()
    n = studio.handled.total("click")
    page.mouse.click(box["x"] + 15, box["y"] + 15)
    _until(lambda: studio.handled.total("click") > n, what="the click on empty space handled")
    _until(lambda: _selected(studio) is None, what="a click on empty space deselecting")
    _settle(studio, client)
    assert studio.gizmos.names() == []

    _click_block(page, studio, client)
    _escape(page, studio, client)
    assert studio.gizmos.names() == [] and studio.gizmos.on_sync is not None


def test_a_mouse_drag_of_the_selected_gizmo_replans(studio, page_client, helpers):
    page, client = page_client
    _settle(studio, client)
    _click_block(page, studio, client)
    z0, n0 = studio.scene.obstacle("block").center[2], studio.plan_counter
    ends = studio.handled.total("drag_end")
    helpers.drag_gizmo(page, client, studio, "block", axis=2, metres=0.4, steps=8)
    _until(lambda: studio.handled.total("drag_end") > ends, what="the drag's release handled")
    _settle(studio, client)
    z1 = studio.scene.obstacle("block").center[2]
    assert z1 > z0 + 0.1, f"the block did not follow the mouse: z {z0} -> {z1}"
    assert studio.plan_counter > n0 and studio.plan.scene.obstacle("block").center[2] == z1
    assert _selected(studio) == "block" and studio.gizmos.names() == ["block"]
    assert studio.undo()
    _settle(studio, client)


def test_a_typed_position_moves_the_selection_on_the_snap_grid_and_replans(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    _click_block(page, studio, client)
    before, n0 = studio.scene, studio.plan_counter
    try:
        _input(page, "Snap [m]").fill("0.1")
        _until(lambda: studio.session.snap_step == 0.1, what="the snap grid set")
        _input(page, "Position [m]", 1).fill("0.234")  # y
        _until(
            lambda: studio.scene.obstacle("block").center[1] == 0.2,
            what="the typed y snapped to 0.2",
        )
        _settle(studio, client)
        assert studio.plan_counter > n0
        assert studio.plan.scene.obstacle("block").center == (0.0, 0.2, 1.4)
        _until(lambda: _input(page, "Position [m]", 1).input_value() == "0.2", what="field")
    finally:
        _input(page, "Snap [m]").fill("0")
        _until(lambda: studio.session.snap_step == 0.0, what="the snap grid off")
        studio.set_scene(before)
        _settle(studio, client)


def _refused(page, studio, client, act, words: str) -> None:
    """``act()`` types an invalid edit: refused, its reason on the page (status line and toast),
    the scene kept."""
    kept, refusals = studio.scene, studio.session.refusals
    act()
    _until(lambda: studio.session.refusals > refusals, what=f"the refusal ({words})")
    status = _input(page, "Status")
    _until(
        lambda: status.input_value().startswith("edit refused") and words in status.input_value(),
        what=f"the refusal {words!r} in the status line",
    )
    toast = page.locator(".mantine-Notification-root", has_text=words).first
    toast.wait_for(state="visible", timeout=DEADLINE_S * 1000)
    assert studio.scene is kept, "a refused edit leaves the scene as it was"


def test_invalid_edits_are_refused_on_the_page_and_leave_the_scene(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    scene0 = studio.scene
    show_toasts(page, True)
    try:
        _click_block(page, studio, client)
        size, pos = _input(page, "Size [m]", 2), _input(page, "Position [m]", 0)
        _refused(page, studio, client, lambda: size.fill("6"), "the whole box must stay inside")
        _refused(page, studio, client, lambda: pos.fill("9"), "is outside bounds")
        page.get_by_role("button", name="Add obstacle").click()
        _until(lambda: len(studio.scene.obstacles) == 2, what="a second obstacle")
        _until(lambda: _selected(studio) == "box-1", what="the new obstacle selected")
        _settle(studio, client)
        name = _input(page, "Name")
        _until(lambda: name.input_value() == "box-1", what="the Name field")
        _refused(page, studio, client, lambda: name.fill("block"), "duplicate name 'block'")
        assert [o.name for o in studio.scene.obstacles] == ["block", "box-1"]
    finally:
        show_toasts(page, False)
        studio.set_scene(scene0)
        _settle(studio, client)


def test_tasks_added_and_removed_with_the_buttons_replan(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    n0 = studio.plan_counter
    page.get_by_role("button", name="Add place task").click()
    _until(lambda: len(studio.scene.tasks) == 2, what="a place task added")
    assert studio.scene.tasks[1].kind == "place"
    _until(lambda: _selected(studio) == "task-1", what="the new task selected")
    _settle(studio, client)
    assert studio.plan_counter > n0 and len(studio.plan.scene.tasks) == 2
    assert studio.gizmos.names() == ["task-1"]
    n1 = studio.plan_counter
    page.get_by_role("button", name="Remove task").click()
    _until(lambda: len(studio.scene.tasks) == 1, what="the task removed")
    _settle(studio, client)
    assert studio.plan_counter > n1 and len(studio.plan.scene.tasks) == 1
    assert _selected(studio) is None, "a removed task deselects"
