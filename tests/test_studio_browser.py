"""The studio in a real browser (headless Debian Chromium, Playwright): the page draws the plan,
a real mouse drag of a gizmo replans, an infeasible edit shows the failure and keeps the last good
plan, GUI buttons edit the scene, the timeline moves the robot, and a second browser sees the
first one's edit. One studio and one page for the whole module (a page load costs seconds)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from studio import palette as P
from studio.browser import barrier, open_studio

VIEW = (880, 600)  # small pages: software WebGL renders every frame, two pages share two cores


@pytest.fixture(scope="module")
def page_client(browser, studio):
    page, client = open_studio(browser, studio, *VIEW)
    yield page, client
    page.close()


@pytest.fixture(scope="module")
def shown(studio, page_client, helpers):
    """The palette as the browser draws it (see ``calibrate``)."""
    _, client = page_client
    return helpers.calibrate(
        studio,
        client,
        {
            "base_slow": P.BASE_SLOW,
            "base_fast": P.BASE_FAST,
            "ee_slow": P.EE_SLOW,
            "ee_fast": P.EE_FAST,
            "dim_base_slow": P.dim(P.BASE_SLOW),
            "dim_base_fast": P.dim(P.BASE_FAST),
            "corridor": P.CORRIDOR,
        },
    )


def _gui_value(page, label: str) -> str:
    """The value of the GUI input labelled ``label`` (by the row layout: viser's text inputs do
    not tie their label to the input)."""
    row = page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,"
        f"'mantine-Flex-root')][1]//input"
    ).first
    return row.input_value()


def _wait_page_value(page, label: str, want, timeout: float = 20.0) -> str:
    deadline = time.monotonic() + timeout
    v = None
    while time.monotonic() < deadline:
        v = _gui_value(page, label)
        if want(v) if callable(want) else v == str(want):
            return v
        time.sleep(0.1)
    raise AssertionError(f"the page's {label!r} shows {v!r}")


def _traj_render(studio, client, helpers, keep: tuple[str, ...] = ()) -> np.ndarray:
    """A full-size render with the corridor and the translucent polyhedra hidden (but ``keep``),
    so the lines show their own colours."""
    hidden = [
        k
        for k in ("corridor", "corridor_faces", "manipulation", "approach_tubes", "collision_model")
        if studio.toggles[k] and k not in keep
    ]
    for k in hidden:
        studio.set_toggle(k, False)
    try:
        barrier(client)
        return helpers.render(client, scale=1.0)
    finally:
        for k in hidden:
            studio.set_toggle(k, True)


def _settle(studio, client):
    assert studio.wait_drawn(timeout=60)
    barrier(client)


def test_page_loads_and_draws_the_plan(studio, page_client, helpers, shown):
    page, client = page_client
    assert studio.plan is not None and studio.plan.ok, studio.status_text
    assert studio.plan_counter >= 1
    _wait_page_value(page, "Plans drawn", studio.plan_counter)
    assert _gui_value(page, "Status").startswith("ok")
    img = _traj_render(studio, client, helpers)
    base = helpers.ramp_mask(img, shown["base_slow"], shown["base_fast"], tol=25)
    ee = helpers.ramp_mask(img, shown["ee_slow"], shown["ee_fast"], tol=25)
    assert base.sum() > 100, f"base trajectory pixels: {base.sum()}"
    assert ee.sum() > 40, f"end-effector trajectory pixels: {ee.sum()}"
    # the corridor's cell edges, in their own colour: they go with the toggle
    with_edges = _traj_render(studio, client, helpers, keep=("corridor",))
    edges = helpers.color_mask(with_edges, shown["corridor"], tol=30).sum()
    without = helpers.color_mask(img, shown["corridor"], tol=30).sum()
    assert edges > 150 and without < 0.3 * edges, (edges, without)
    # its translucent faces (off by default): a teal tint that goes with their toggle (the edges
    # hidden: drawn over white they tint their neighbours too)
    studio.set_toggle("corridor", False)
    studio.set_toggle("corridor_faces", True)
    try:
        barrier(client)
        teal = helpers.corridor_mask(helpers.render(client))
        studio.set_toggle("corridor_faces", False)
        barrier(client)
        off = helpers.corridor_mask(helpers.render(client))
    finally:
        studio.set_toggle("corridor_faces", False)
        studio.set_toggle("corridor", True)
    assert teal.sum() > 2000, f"corridor pixels: {teal.sum()}"
    assert off.sum() < 0.3 * teal.sum(), (off.sum(), teal.sum())


def test_mouse_drag_of_an_obstacle_gizmo_replans(studio, page_client, helpers, shown):
    page, client = page_client
    _settle(studio, client)
    base_of = lambda img: helpers.ramp_mask(img, shown["base_slow"], shown["base_fast"], tol=25)  # noqa: E731
    before_base = base_of(_traj_render(studio, client, helpers))
    n0, status0 = studio.plan_counter, studio.status_text
    z0 = studio.scene.obstacle("block").center[2]
    duration0 = studio.plan.duration

    helpers.drag_gizmo(page, client, studio, "block", axis=2, metres=0.5, steps=8)
    _settle(studio, client)

    z1 = studio.scene.obstacle("block").center[2]
    assert z1 > z0 + 0.15, f"the block did not follow the mouse: z {z0} -> {z1}"
    assert studio.plan_counter >= n0 + 2, "a drag replans while moving and once more at the end"
    assert studio.status_text != status0
    assert studio.plan.scene.obstacle("block").center[2] == z1, (
        "the last plan is of the final state"
    )
    _wait_page_value(page, "Plans drawn", studio.plan_counter)
    after_base = base_of(_traj_render(studio, client, helpers))
    moved = np.logical_xor(before_base, after_base).sum()
    assert moved > 0.2 * before_base.sum(), (
        f"trajectory pixels barely moved ({moved} of {before_base.sum()})"
    )
    assert studio.plan.ok and abs(studio.plan.duration - duration0) > 1e-6
    assert studio.history.can_undo


def test_infeasible_edit_shows_the_failure_and_keeps_the_last_good_plan(
    studio, page_client, helpers, shown
):
    page, client = page_client
    _settle(studio, client)
    good = studio.good_plan
    assert good is not None and good is studio.plan
    # the block onto the object: the robot cannot reach it any more
    assert studio.apply_edit("block", (2.0, 0.0, 1.5))
    _settle(studio, client)
    try:
        p = studio.plan
        assert not p.ok and p.failure is not None
        assert studio.good_plan is good, "the last good plan is kept"
        assert studio.shown_plan() is good
        assert studio.status_text.startswith(f"FAILED at {p.failure.stage}")
        _wait_page_value(page, "Status", lambda v: v.startswith("FAILED"))
        body = page.inner_text("body")
        assert "FAILED" in body and f"stage {p.failure.stage}" in body
        assert "last good plan stays on screen" in body
        img = _traj_render(studio, client, helpers)
        dimmed = helpers.ramp_mask(img, shown["dim_base_slow"], shown["dim_base_fast"], tol=14)
        bright = helpers.ramp_mask(img, shown["base_slow"], shown["base_fast"], tol=25)
        red = helpers.color_mask(img, P.FAILURE, tol=60)
        assert dimmed.sum() > 100, f"the last good plan is not visible dimmed ({dimmed.sum()} px)"
        assert dimmed.sum() > 3 * bright.sum()
        assert red.sum() > 100, f"nothing highlighted in red ({red.sum()} px)"
        if p.failure.obstacle is not None:
            assert p.failure.obstacle == "block"
    finally:
        assert studio.undo()
        _settle(studio, client)
    assert studio.plan.ok and studio.good_plan is studio.plan


def test_gui_buttons_add_and_remove_an_obstacle(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    names0 = [o.name for o in studio.scene.obstacles]
    n0 = studio.plan_counter
    page.get_by_role("button", name="Add obstacle").click()
    deadline = time.monotonic() + 20
    while len(studio.scene.obstacles) == len(names0) and time.monotonic() < deadline:
        time.sleep(0.05)
    added = [o.name for o in studio.scene.obstacles if o.name not in names0]
    assert len(added) == 1
    _settle(studio, client)
    assert studio.plan_counter > n0
    assert studio.gui.edit.obstacle.value == added[0]
    page.get_by_role("button", name="Remove obstacle").click()
    deadline = time.monotonic() + 20
    while len(studio.scene.obstacles) != len(names0) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert [o.name for o in studio.scene.obstacles] == names0
    _settle(studio, client)


def test_timeline_moves_the_robot_and_shows_the_phase(studio, page_client, helpers):
    page, client = page_client
    _settle(studio, client)
    m = studio.plan.manipulations[0]
    studio.set_time(0.0)
    barrier(client)
    img0 = helpers.render(client)
    studio.set_time(m.t_G + 0.5 * m.t_grip)
    _wait_page_value(page, "Phase", "gripping")
    barrier(client)
    img1 = helpers.render(client)
    assert (np.abs(img0.astype(int) - img1.astype(int)).sum(axis=2) > 60).sum() > 50, (
        "the robot did not move"
    )
    page.get_by_role("button", name="Play").click()
    deadline = time.monotonic() + 10
    while not studio.timeline.playing and time.monotonic() < deadline:
        time.sleep(0.05)
    t0 = studio.timeline.t
    deadline = time.monotonic() + 10
    while studio.timeline.t <= t0 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert studio.timeline.t > t0, "play does not advance the time"
    # While playing, the panel's live values re-flow it every frame: a click that waits for the
    # button to stand still may wait for ever, one that does not may land beside it. The click
    # event goes to the button itself.
    page.get_by_role("button", name="Pause").dispatch_event("click")
    deadline = time.monotonic() + 10
    while studio.timeline.playing and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not studio.timeline.playing


def test_a_second_browser_sees_the_first_ones_edit(browser, studio, page_client, helpers):
    page1, client1 = page_client
    _settle(studio, client1)
    page2, client2 = open_studio(browser, studio, 480, 360)  # small: it renders all the time, too
    try:
        _wait_page_value(page2, "Plans drawn", studio.plan_counter)
        before = helpers.render(client2, scale=1.0)
        z0 = studio.scene.obstacle("block").center[2]
        helpers.drag_gizmo(page1, client1, studio, "block", axis=2, metres=-0.4, steps=6)
        _settle(studio, client1)
        barrier(client2)
        assert studio.scene.obstacle("block").center[2] < z0 - 0.15
        _wait_page_value(page2, "Plans drawn", studio.plan_counter)
        after = helpers.render(client2, scale=1.0)
        changed = (np.abs(before.astype(int) - after.astype(int)).sum(axis=2) > 60).sum()
        assert changed > 400, f"the second browser's picture barely changed ({changed} px)"
        g = studio.gizmos.handle("block")  # the shared gizmo sits on the edited obstacle
        assert np.allclose(g.position, studio.scene.obstacle("block").center, atol=1e-6)
    finally:
        page2.close()
