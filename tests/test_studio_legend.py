"""The legend (its table next to the palette, its lines and markdown for the visible layers, the
speed colour bars), the labels and the axes triad of the 3D view, and the camera presets'
geometry. No browser: ``test_studio_legend_browser.py`` drives the page."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from studio import camera, legend, palette, scene_labels, stage
from studio.layers import LABELS, LAYER_KEYS
from studio.plan_layers import decimate, speed_colors

ALL_ON = {**{k: True for k in LAYER_KEYS}, LABELS.key: True}


# ----------------------------------------------------------------------------- the table
def test_the_legend_table_names_every_layer_once_in_its_own_colours():
    keys = {w.layer for w in palette.LEGEND}
    assert keys == set(ALL_ON), "every layer (the labels too) has a row, and only layers do"
    for w in palette.LEGEND:
        assert w.words and w.meaning, w
        assert w.look in legend.LOOKS or w.look == "text", w.look
        for c in w.colors:
            assert c.dtype == np.uint8 and c.shape == (3,)
    by_layer = {w.layer: w for w in palette.LEGEND}
    assert np.array_equal(by_layer["corridor"].colors[0], palette.CORRIDOR)
    assert by_layer["corridor"].words == "teal lines" and "corridor" in by_layer["corridor"].meaning
    assert by_layer["corridor_faces"].look == "translucent"
    assert np.array_equal(by_layer["path"].colors[0], palette.PATH)
    ramps = {layer: (lo, hi) for layer, lo, hi in palette.SPEED_RAMPS}
    assert np.array_equal(ramps["base"][0], palette.BASE_SLOW)
    assert np.array_equal(ramps["ee"][1], palette.EE_FAST)
    assert palette.hex_color(palette.CORRIDOR) == "#00aa8c"


def test_the_legend_lists_only_the_visible_layers():
    speeds = legend.Speeds(1.234, 0.5)
    lines = legend.legend_lines(ALL_ON, speeds)
    assert "dark grey line: A* path (dots: its waypoints)" in lines
    assert "teal lines: safe flight corridor (cell edges)" in lines
    assert "labels: names of obstacles and tasks" in lines
    off = dict(ALL_ON, path=False, corridor=False, corridor_faces=False)
    lines_off = legend.legend_lines(off, speeds)
    assert not any("A* path" in x or "corridor" in x for x in lines_off)
    assert len(lines_off) == len(lines) - 3
    assert legend.legend_lines({}, speeds) == ["(no layer shown)"]
    md = legend.legend_markdown(off, speeds)
    assert f'id="{legend.LEGEND_ID}"' in md
    shown = md.split('data-layers="')[1].split('"')[0].split()
    assert "path" not in shown and "corridor" not in shown and "base" in shown
    assert palette.hex_color(palette.OBJECT) in md, "a swatch in the object's colour"
    assert palette.hex_color(palette.CORRIDOR) not in md


def test_the_speed_bars_say_the_plans_speeds_in_metres_per_second(ok_plan):
    speeds = legend.plan_speeds(ok_plan)
    s = ok_plan.samples
    idx = decimate(len(s.t))
    top = float(np.max(np.linalg.norm(s.base_velocity[idx], axis=1)))
    assert speeds.base == pytest.approx(top) and speeds.ee is not None and speeds.ee > 0
    # the bar's ends are the ramp's: 0 m/s slow, the top speed fast, as the line is coloured
    cols = speed_colors(s.base_velocity[idx], palette.BASE_SLOW, palette.BASE_FAST)
    fastest = int(np.argmax(np.linalg.norm(s.base_velocity[idx], axis=1)))
    vertex = cols[fastest - 1, 1] if fastest > 0 else cols[0, 0]
    assert np.array_equal(vertex, palette.BASE_FAST)
    lines = legend.legend_lines(ALL_ON, speeds)
    assert f"base speed: 0.00 m/s .. {top:.2f} m/s" in lines
    assert any(x.startswith("end-effector speed: 0.00 m/s .. ") for x in lines)
    md = legend.legend_markdown(ALL_ON, speeds)
    assert f"{top:.2f} m/s" in md and "linear-gradient" in md
    plain = legend.legend_lines(ALL_ON, speeds, speed_as_color=False)
    assert "base speed: one colour (Speed as colour is off)" in plain
    assert legend.plan_speeds(None) == legend.Speeds()
    assert "base speed: one colour (the plan has no samples)" in legend.legend_lines(
        ALL_ON, legend.Speeds()
    )
    hidden = legend.legend_lines(dict(ALL_ON, base=False), speeds)
    assert not any(x.startswith("base speed") for x in hidden)


def test_the_legend_panel_follows_the_layers_and_the_plan(ok_plan):
    handle = SimpleNamespace(content="")
    lg = legend.Legend(handle, ALL_ON)
    assert "A* path" in handle.content and "m/s .." not in lg.text
    lg.set_layers(dict(ALL_ON, path=False), True)
    assert "A* path" not in handle.content and "A* path" not in lg.text
    lg.set_plan(ok_plan)
    assert f"{legend.plan_speeds(ok_plan).base:.2f} m/s" in handle.content
    lg.set_plan(None)
    assert "the plan has no samples" in lg.text


# ----------------------------------------------------------------------------- 3D view
def test_labels_name_the_obstacles_tasks_start_and_end(drawer, simple_scene):
    labels = {key: (text, p) for key, text, p in scene_labels.scene_labels(simple_scene)}
    block = simple_scene.obstacle("block")
    text, p = labels["o0"]
    assert text == "block"
    assert p[2] > block.center[2] + 0.5 * block.size[2], "above the box"
    assert labels["task0"][0] == "task-0: pick object"
    assert labels["start"][0] == "start = end", "start and end share one spot here"
    apart = simple_scene.model_copy(update={"end": (2.0, 2.0, 1.5)})
    texts = {key: text for key, text, _ in scene_labels.scene_labels(apart)}
    assert texts["start"] == "start" and texts["end"] == "end"
    drawer.draw_scene(simple_scene)
    assert set(drawer.node_names("labels")) == {"o0", "task0", "start"}
    assert drawer.handle("labels", "o0").text == "block"
    assert drawer.roots["labels"].visible is LABELS.default is True
    drawer.set_visible("labels", False)
    assert drawer.roots["labels"].visible is False
    drawer.set_visible("labels", True)


def test_the_axes_triad_sits_at_the_rooms_corner(drawer, simple_scene):
    drawer.draw_scene(simple_scene)
    names = set(drawer.node_names("room"))
    assert {"axes", "axis_x", "axis_y", "axis_z"} <= names
    lo = np.array(simple_scene.bounds.min)
    segs = np.asarray(drawer.handle("room", "axes").points, float)
    shafts = segs[::3]  # each arrow: its shaft, then the two strokes of its head
    assert np.allclose(shafts[:, 0], lo, atol=1e-3)
    assert np.allclose(shafts[:, 1] - lo, scene_labels.TRIAD_M * np.eye(3), atol=1e-3)
    cols = np.asarray(drawer.handle("room", "axes").colors)
    assert np.array_equal(cols[0, 0], palette.AXIS_X) and np.array_equal(cols[6, 0], palette.AXIS_Z)
    assert drawer.handle("room", "axis_z").text == "z"


def test_the_drawer_tells_its_plan_listeners(drawer, ok_plan):
    seen = []
    drawer.plan_listeners.append(seen.append)
    try:
        drawer.draw_plan(ok_plan)
        drawer.clear_plan()
    finally:
        drawer.plan_listeners.remove(seen.append)
    assert seen == [ok_plan, None]


# ----------------------------------------------------------------------------- camera
def _fits(pose: camera.CameraPose, points: np.ndarray, fov: float, aspect: float) -> bool:
    """Every point inside the view of a camera at ``pose`` with z up."""
    z = pose.look_at - pose.position
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x) if np.linalg.norm(x) > 1e-6 else np.array([1.0, 0.0, 0.0])
    y = np.cross(z, x)
    rel = points - pose.position
    depth = rel @ z
    tan = math.tan(fov / 2)
    return bool(
        np.all(depth > 0)
        and np.all(np.abs(rel @ y) / depth <= tan)
        and np.all(np.abs(rel @ x) / depth <= tan * aspect)
    )


def test_presets_look_at_the_room_from_above_the_side_and_three_quarters(simple_scene):
    lo, hi = np.array(simple_scene.bounds.min), np.array(simple_scene.bounds.max)
    corners = np.array(
        [[a, b, c] for a in (lo[0], hi[0]) for b in (lo[1], hi[1]) for c in (lo[2], hi[2])]
    )
    fov, aspect = math.radians(60), 1.5
    top = camera.preset(simple_scene, "Top", fov, aspect)
    d = top.look_at - top.position
    assert d[2] < 0 and abs(d[0]) < 1e-9 and abs(d[1]) < 1e-2 * abs(d[2]), "straight down"
    assert top.position[2] > hi[2] and _fits(top, corners, fov, aspect)
    side = camera.preset(simple_scene, "Side", fov, aspect)
    d = side.look_at - side.position
    assert d[1] > 0 and abs(d[0]) < 1e-9 and abs(d[2]) < 1e-9, "along +y"
    assert side.position[1] < lo[1] and _fits(side, corners, fov, aspect)
    iso = camera.preset(simple_scene, "Iso")
    pos, look = stage.default_camera(simple_scene)
    assert np.allclose(iso.position, pos) and np.allclose(iso.look_at, look)
    with pytest.raises(ValueError, match="Top, Side, Iso"):
        camera.preset(simple_scene, "Bottom")


def test_focus_and_follow_keep_the_view_direction():
    pos, look = np.array([5.0, -5.0, 4.0]), np.array([0.0, 0.0, 1.0])
    f = camera.focus(pos, look, (1.0, 2.0, 0.5), (0.4, 0.4, 1.0))
    assert np.allclose(f.look_at, (1.0, 2.0, 0.5))
    u0, u1 = look - pos, f.look_at - f.position
    assert np.allclose(u0 / np.linalg.norm(u0), u1 / np.linalg.norm(u1))
    r = 0.5 * np.linalg.norm((0.4, 0.4, 1.0))
    assert np.linalg.norm(u1) == pytest.approx(camera.fit_distance(r, r))
    target = np.array([2.0, 1.0, 1.5])
    g = camera.follow(pos, look, target, None)
    assert np.allclose(g.look_at, target) and np.allclose(g.position - g.look_at, pos - look)
    near = camera.follow(pos, look, target, camera.FOLLOW_DISTANCE_M)
    assert np.linalg.norm(near.position - near.look_at) == pytest.approx(camera.FOLLOW_DISTANCE_M)


def test_the_follower_moves_every_camera_to_the_robot(ok_plan):
    cam = SimpleNamespace(
        position=np.array([6.0, -6.0, 5.0]),
        look_at=np.zeros(3),
        up_direction=np.array([0.0, 0.0, 1.0]),
        fov=1.0,
        aspect=1.5,
        image_height=600,
    )
    client = SimpleNamespace(camera=cam)
    fl = camera.Follower(lambda: [client], lambda: ok_plan, lambda: 0.0)
    fl.at_time(1.0, False)
    assert fl.moves == 0, "off: nothing moves"
    fl.set_on(True)
    assert np.allclose(cam.look_at, camera.robot_position(ok_plan, 0.0))
    assert np.linalg.norm(np.subtract(cam.position, cam.look_at)) == pytest.approx(
        camera.FOLLOW_DISTANCE_M
    )
    fl.at_time(3.0, False)
    assert np.allclose(cam.look_at, camera.robot_position(ok_plan, 3.0)) and fl.moves == 2


def test_the_studios_legend_follows_its_toggles(studio):
    lg, gui = studio.view.legend, studio.gui
    assert lg is not None and lg.handle is gui.legend
    assert "A* path" in lg.text and "base speed: 0.00 m/s .. " in lg.text
    assert gui.layers.checkboxes[LABELS.key].value is True and studio.toggles[LABELS.key]
    try:
        studio.set_toggle("path", False)
        studio.set_toggle(LABELS.key, False)
        assert "A* path" not in lg.text and "A* path" not in gui.legend.content
        assert "names of obstacles" not in lg.text
        assert studio.drawer.roots[LABELS.key].visible is False
        assert gui.layers.checkboxes[LABELS.key].value is False
        studio.view.set_speed_as_color(False)
        assert "base speed: one colour (Speed as colour is off)" in lg.text
    finally:
        studio.view.set_speed_as_color(True)
        studio.set_toggle("path", True)
        studio.set_toggle(LABELS.key, True)
    assert "A* path" in lg.text
