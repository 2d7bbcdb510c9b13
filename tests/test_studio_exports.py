"""``studio.exports``: the HTML recording is written like any file a program writes (the umask's
mode, a replaced file's own mode), and it draws a mesh obstacle as its mesh."""

from __future__ import annotations

import os
import stat

import pytest

from studio import exports, files


@pytest.fixture(scope="module")
def short_plan(simple_scene):
    from planner_core.pipeline import plan

    p = plan(simple_scene)
    assert p.ok, p.failure
    return p


def test_a_recording_keeps_the_umask_and_a_replaced_files_mode(short_plan, tmp_path):
    out = tmp_path / "rec.html"
    old = os.umask(0o027)
    try:
        size = exports.write_recording(short_plan, out, rate_hz=1.0)
    finally:
        os.umask(old)
    assert size == out.stat().st_size > 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o640, "0o666 less the umask, not a forced 0o644"
    out.chmod(0o600)
    exports.write_recording(short_plan, out, rate_hz=1.0)
    assert stat.S_IMODE(out.stat().st_mode) == 0o600, "a replaced file keeps its mode"


def test_a_recording_of_a_mesh_scene_holds_the_mesh_not_its_box(monkeypatch):
    """The recording is drawn by the studio's layer drawer: a mesh obstacle becomes one mesh node
    with the mesh's faces (the rack's 10 boxes as triangles), not a box."""
    from planner_core.pipeline import plan
    from studio import layers

    scene = files.read_scene(files.BUNDLED_DIR / "rack_pick.json")
    drawn: list = []
    real = layers.LayerDrawer._draw_mesh_obstacle

    def spy(self, L, key, o, color, opacity):
        out = real(self, L, key, o, color, opacity)
        drawn.append(L.new[key].handle)  # the node this batch drew
        return out

    monkeypatch.setattr(layers.LayerDrawer, "_draw_mesh_obstacle", spy)
    p = plan(scene)
    html = exports.record_html(p, rate_hz=0.5)
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:2000]
    assert len(drawn) == 1
    assert len(drawn[0].faces) == len(scene.obstacle("rack").geometry.faces)
