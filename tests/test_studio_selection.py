"""The selection without a browser (studio.selection): which item a click's ray hits, how the
selection follows edits, the one gizmo of the selection and its outline, the selected node
taking no clicks (so its gizmo gets the mouse), and the outline's row in the legend."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner_core.scene import parse_scene
from studio import editing, edits_tasks, palette, selection
from studio.editing import Gizmos
from studio.scene_layers import Highlight, selection_edges
from studio.selection import NONE_LABEL, Selection, follow, pick


@pytest.fixture()
def scene(helpers):
    d = helpers.simple_scene_dict()
    d["obstacles"].append(
        {"name": "pillar", "center": [0.0, 2.0, 1.0], "size": [0.2, 0.2, 2.0], "yaw_deg": 45.0}
    )
    return parse_scene(d, "<test>")


# ----------------------------------------------------------------------------- pick
def test_a_ray_picks_the_nearest_item_it_hits(scene):
    down = (0.0, 0.0, -1.0)
    assert pick(scene, (0.0, 0.0, 2.9), down) == "block"
    assert pick(scene, (2.0, 0.0, 2.9), down) == "task-0"
    assert pick(scene, (-2.0, 0.0, 2.9), down) in ("start", "end"), "start and end coincide"
    assert pick(scene, (1.0, -2.0, 2.9), down) is None, "empty space"
    assert pick(scene, (0.0, 0.0, 2.9), (0.0, 0.0, 1.0)) is None, "behind the ray's origin"
    # along x through the block and on to the task: the block is nearer
    assert pick(scene, (-2.9, 0.0, 1.0), (1.0, 0.0, 0.0)) == "block"
    assert pick(scene, (2.9, 0.0, 1.0), (-1.0, 0.0, 0.0)) == "task-0"
    assert pick(scene, (0.0, 0.0, 2.9), (0.0, 0.0, 0.0)) is None, "no direction, no pick"


def test_a_yawed_obstacle_is_hit_by_its_turned_box(scene):
    # the pillar is 0.2 m wide turned by 45 degrees: its corner reaches 0.141 m along x
    down = (0.0, 0.0, -1.0)
    reach = 0.1 * math.sqrt(2.0)
    assert pick(scene, (reach + selection.PICK_MARGIN - 0.01, 2.0, 2.9), down) == "pillar"
    assert pick(scene, (0.1, 2.1, 2.9), down) is None, "the unturned box's corner is outside"


# ----------------------------------------------------------------------------- following
def test_the_selection_follows_renames_and_drops_what_is_gone(scene):
    assert selection.default_selection(scene) == "block"
    assert selection.default_selection(edits_tasks.set_bounds(scene, (-3, -3, 0), (3, 3, 3))) == (
        "block"
    )
    moved = editing.move(scene, "block", (0.0, 0.5, 1.4))
    assert follow(scene, moved, "block") == "block"
    renamed = edits_tasks.rename(scene, "pillar", "post")
    assert follow(scene, renamed, "pillar") == "post"
    assert follow(renamed, scene, "post") == "pillar", "an undo of the rename goes back"
    assert follow(scene, editing.remove_obstacle(scene, "pillar"), "pillar") is None
    added, name = editing.add_obstacle(scene)
    assert follow(scene, added, None) == name == "box-1", "an added obstacle is selected"
    assert follow(added, scene, name) is None, "an undo that removes it deselects"
    no_task = edits_tasks.remove_task(scene, "task-0")
    assert follow(scene, no_task, "task-0") is None
    assert follow(scene, no_task, "start") == "start"
    assert follow(scene, scene, None) is None


def test_the_selection_model_says_when_it_changes(scene):
    calls: list[int] = []
    sel = Selection("block", lambda: calls.append(1))
    assert not sel.select(scene, "block") and calls == [], "the same selection: no change"
    assert sel.select(scene, "task-0") and sel.name == "task-0" and len(calls) == 1
    assert sel.select(scene, "nobody") and sel.name is None, "an unknown name selects nothing"
    assert sel.select(scene, "pillar") and not sel.select(scene, "pillar")
    assert sel.select(scene, NONE_LABEL) and sel.name is None
    assert sel.select(scene, "pillar") and sel.clear() and sel.name is None
    assert not sel.clear()
    sel.select(scene, "pillar")
    gone = editing.remove_obstacle(scene, "pillar")
    assert sel.current(gone) is None and sel.name == "pillar", "not in that scene"
    sel.follow(scene, gone)
    assert sel.name is None


def test_the_gizmo_scale_grows_with_the_room(scene):
    assert selection.gizmo_scale(scene) == pytest.approx(0.36)  # 6 m room
    small = edits_tasks.set_bounds(
        edits_tasks.remove_task(scene, "task-0"), (-2.5, -2.5, 0), (2.5, 2.5, 2.8)
    )
    assert selection.gizmo_scale(small) == pytest.approx(0.3)
    assert selection.GIZMO_SCALE_M[0] <= selection.gizmo_scale(small)


# ----------------------------------------------------------------------------- gizmo, outline
@pytest.fixture(scope="module")
def server():
    import viser

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


def test_only_the_selection_has_a_gizmo_and_an_outline(server, scene):
    sel = Selection("block")
    synced: list = []
    gizmos = Gizmos(server.scene, lambda *a: None, selection.gizmo_scale, sel.current)
    outline = Highlight(server.scene, Gizmos.ROOT + "/selection")
    gizmos.on_sync = lambda s, name: (synced.append(name), outline.draw(s, name))
    gizmos.sync(scene)
    assert gizmos.names() == ["block"] and synced == ["block"]
    assert gizmos.handle("block").scale == pytest.approx(0.36)
    assert outline.node_names() == ["outline"]
    sel.select(scene, "task-0")
    gizmos.sync(scene)
    assert gizmos.names() == ["task-0"] and gizmos.handle("block") is None
    assert np.allclose(gizmos.handle("task-0").position, scene.tasks[0].position)
    moved = editing.move(scene, "task-0", (1.5, 0.5, 1.0))
    gizmos.sync(moved)
    assert np.allclose(gizmos.handle("task-0").position, (1.5, 0.5, 1.0)), "it follows the scene"
    sel.clear()
    gizmos.sync(moved)
    assert gizmos.names() == [] and outline.node_names() == [] and synced[-1] is None
    every = Gizmos(server.scene, lambda *a: None)  # no selection given: one per edit target
    every.sync(scene)
    assert every.names() == sorted(editing.edit_names(scene))


def test_the_outline_surrounds_the_selected_item(scene):
    e = selection_edges(scene, "block", Highlight.GROW).reshape(-1, 3)
    lo, hi = e.min(axis=0), e.max(axis=0)
    assert np.allclose(lo, np.array([-0.3, -0.6, 0.8]) - Highlight.GROW)
    assert np.allclose(hi, np.array([0.3, 0.6, 2.0]) + Highlight.GROW)
    t = selection_edges(scene, "task-0", Highlight.GROW).reshape(-1, 3)
    assert np.allclose(t.mean(axis=0), scene.tasks[0].position)
    assert np.allclose(t.max(axis=0) - t.min(axis=0), 2 * selection.TASK_PICK_RADIUS)
    p = selection_edges(scene, "pillar", 0.0).reshape(-1, 3)
    assert p[:, 0].max() == pytest.approx(0.1 * math.sqrt(2.0)), "turned by its yaw"


def test_the_selected_node_takes_no_clicks_the_others_do(drawer, scene):
    picked: list[str] = []
    drawer.on_pick = lambda name, _client: picked.append(name)
    drawer.draw_scene(scene)
    c = drawer._clicks()
    by_name = {name: path for path, name in c.names.items()}
    assert set(by_name) == set(editing.edit_names(scene)), "every item is clickable"
    assert set(c.bound) == set(c.names)
    drawer.set_selected("block")
    assert by_name["block"] not in c.bound, "the selection's node leaves the mouse to its gizmo"
    assert by_name["pillar"] in c.bound
    drawer.set_selected(None)
    assert by_name["block"] in c.bound
    drawer._clicked(by_name["task-0"], type("E", (), {"client": None})())
    assert picked == ["task-0"]
    drawer.draw_scene(editing.remove_obstacle(scene, "pillar"))
    drawer.set_selected(None)
    assert "pillar" not in c.names.values(), "a removed node is forgotten"


def test_the_outline_has_its_row_in_the_legend():
    rows = [w for w in palette.LEGEND if any(c is palette.SELECTION for c in w.colors)]
    assert len(rows) == 1 and rows[0].layer == "obstacles" and "selected" in rows[0].meaning
    others = [c for w in palette.LEGEND for c in w.colors if c is not palette.SELECTION]
    assert min(np.linalg.norm(palette.SELECTION.astype(float) - c) for c in others) > 60
