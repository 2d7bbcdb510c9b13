"""The studio's panels in a real browser (headless Debian Chromium): a parameter typed into the
panel replans (an invalid one is refused on the page), Ctrl+Z / Ctrl+Y undo and redo (Alt+P
plays), the Open button and an upload, the plots with their moving cursor, a download button,
Save with its confirmation toast, and typed sizes, yaws and parameters checked like a scene file
(refusals said in a toast and the status line). One page for the module."""

from __future__ import annotations

import json

import numpy as np
import pytest
from page_waits import DEADLINE_S, panel_input, until

from planner_core.scene import load_scene
from studio import files, parameters
from studio.browser import barrier, open_studio, show_toasts

VIEW = (1000, 900)


@pytest.fixture(scope="module")
def page_client(browser, studio):
    page, client = open_studio(browser, studio, *VIEW)
    page.set_default_timeout(DEADLINE_S * 1000)
    yield page, client
    page.close()


_input, _until = panel_input, until


def _open_folder(page, name: str) -> None:
    page.get_by_text(name, exact=True).first.click()


CURSOR_JS = """() => {
  const u = document.querySelector('.uplot');
  const c = u && u.querySelector('canvas'), o = u && u.querySelector('.u-over');
  if (!c || !o || !c.width) return null;
  const sx = c.width / c.getBoundingClientRect().width;
  const left = parseFloat(o.style.left) * sx, top = parseFloat(o.style.top) * sx;
  const w = parseFloat(o.style.width) * sx, h = parseFloat(o.style.height) * sx;
  const img = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  let best = -1, most = 0;
  for (let x = Math.ceil(left); x < Math.floor(left + w); x++) {
    let n = 0;
    for (let y = Math.ceil(top); y < Math.floor(top + h); y++) {
      const i = 4 * (y * c.width + x), hi = Math.max(img[i], img[i + 1], img[i + 2]);
      if (img[i + 3] > 100 && hi < 140 && hi - Math.min(img[i], img[i + 1], img[i + 2]) < 30) n++;
    }
    if (n > most) { most = n; best = x; }
  }
  return most > 0.9 * (Math.floor(top + h) - Math.ceil(top)) ? (best - left) / w : null;
}"""
"""Where the first chart's canvas draws its cursor, as a fraction of the plot's width: the one
column that is dark grey (``plots.CURSOR``) from the bottom of the plot to its top; None while
the chart is not drawn. Read in one call in the page, so a chart that re-renders is never
caught half way (a Playwright element would be, "not attached to the DOM")."""


def _cursor_at(page, fraction: float, tol: float = 0.02) -> float | None:
    x = page.evaluate(CURSOR_JS)
    return x if x is not None and abs(x - fraction) <= tol else None


def _settle(studio, client):
    assert studio.wait_drawn(timeout=60)
    barrier(client)


def test_a_parameter_typed_into_the_panel_replans_and_a_bad_one_is_refused(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    scene0, n0 = studio.scene, studio.plan_counter
    _open_folder(page, "Parameters")
    box = _input(page, "base_v_max [m/s]")
    box.fill("0.7")
    box.press("Enter")
    _until(lambda: studio.scene.params.get("base_v_max") == 0.7, what="the parameter edit")
    _settle(studio, client)
    assert studio.plan_counter > n0 and studio.plan.params.base_v_max == 0.7
    _open_folder(page, "Robot and collision loop")
    r = _input(page, "r_S [m]")
    r.fill("-2")
    r.press("Enter")
    _until(lambda: "params.r_S" in (studio.refusal or ""), what="the refusal")
    _settle(studio, client)
    assert studio.scene.params == {"base_v_max": 0.7}
    _until(
        lambda: "edit refused" in _input(page, "Status").input_value(),
        what="the refusal on the page",
    )
    _open_folder(page, "Robot and collision loop")
    _open_folder(page, "Parameters")
    studio.set_scene(scene0)
    _settle(studio, client)


def test_ctrl_z_and_ctrl_y_undo_and_redo(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    scene0, plan0 = studio.scene, studio.plan
    assert studio.apply_edit("start", (-2.0, 0.6, 1.5))
    _settle(studio, client)
    scene1, plan1 = studio.scene, studio.plan
    page.mouse.move(40, 40)  # over the 3D view, away from any input (keys go to the page)
    page.keyboard.press("Control+z")
    _until(lambda: studio.scene == scene0, what="undo by Ctrl+Z")
    _settle(studio, client)
    assert studio.plan is plan0
    page.keyboard.press("Control+y")
    _until(lambda: studio.scene == scene1, what="redo by Ctrl+Y")
    _settle(studio, client)
    assert studio.plan is plan1
    assert studio.undo()
    _settle(studio, client)
    page.keyboard.press("Alt+p")
    _until(lambda: studio.timeline.playing, what="play by Alt+P")
    page.keyboard.press("Alt+p")
    _until(lambda: not studio.timeline.playing, what="pause by Alt+P")


def test_open_a_bundled_scene_and_refuse_a_bad_upload(studio, page_client, tmp_path):
    page, client = page_client
    _settle(studio, client)
    before = studio.snapshot()
    _open_folder(page, "Scene files")
    studio.gui.files.file.value = "bundled/collision_avoidance.json"
    page.get_by_role("button", name="Open", exact=True).click()
    _until(
        lambda: studio.scene_path == files.BUNDLED_DIR / "collision_avoidance.json",
        what="the file opened",
    )
    _settle(studio, client)
    assert studio.plan.scene == studio.scene and studio.plan.ok
    assert "collision_avoidance.json" in page.inner_text("body")
    assert studio.undo()
    _until(lambda: studio.snapshot() == before, what="undo of the open")
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}, "start": [5, 0, 0]}))
    page.locator("input[type=file]").first.set_input_files(str(bad))
    _until(lambda: studio.refusal and "bad.json" in studio.refusal, what="the refused upload")
    assert studio.snapshot() == before, "a refused file leaves the scene untouched"
    _until(
        lambda: "outside bounds" in _input(page, "Status").input_value(),
        what="the message on the page",
    )
    _open_folder(page, "Scene files")
    _settle(studio, client)


def test_the_plots_show_and_their_cursor_follows_the_timeline(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    _open_folder(page, "Plots")
    charts = page.locator(".uplot")
    _until(lambda: charts.count() == 6, what="six charts")
    t_end = float(studio.plan.samples.t[-1])  # the charts' x axis runs over the samples
    for t in (1.0, 0.8 * t_end):
        studio.set_time(t)
        _settle(studio, client)
        _until(lambda t=t: _cursor_at(page, t / t_end), what=f"the cursor drawn at t = {t:.2f} s")
    assert (
        studio.plot_handles["base_velocity"]
        .data[-1][np.isfinite(studio.plot_handles["base_velocity"].data[-1])]
        .size
        == 2
    )
    _open_folder(page, "Plots")


def test_the_download_button_sends_the_plan_file(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    _open_folder(page, "Export")
    with page.expect_download(timeout=DEADLINE_S * 1000) as dl:
        page.get_by_role("button", name="Download plan (JSON)").click()
    path = dl.value.path()
    d = json.loads(open(path, encoding="utf-8").read())
    assert d["format"] == "aerial-pnp/plan@1" and dl.value.suggested_filename.endswith(".plan.json")
    _open_folder(page, "Export")


def _toast(page, words: str):
    """Wait until a toast saying ``words`` is visible on the page; return its text."""
    t = page.locator(".mantine-Notifications-root").get_by_text(words).first
    t.wait_for(state="visible", timeout=DEADLINE_S * 1000)
    return t.inner_text()


def test_save_shows_its_confirmation_on_the_page(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    before = studio.snapshot()
    studio.open_scene(
        studio.scene, None
    )  # no file: Save writes untitled.json into the studio's own folder
    target = studio.scenes_dir / files.UNTITLED
    show_toasts(page, True)
    try:
        _open_folder(page, "Scene files")
        page.get_by_role("button", name="Save scene").dispatch_event("click")
        assert _toast(page, f"saved {target}") == f"saved {target}"
        assert load_scene(target) == studio.scene and studio.scene_path == target
        _input(page, "Save as name").fill("/// ")
        page.get_by_role("button", name="Save as", exact=True).dispatch_event("click")
        assert "is not a usable file name" in _toast(page, "not saved")
        _open_folder(page, "Scene files")
    finally:
        show_toasts(page, False)
        assert studio.undo() and studio.snapshot() == before
        _settle(studio, client)


def test_typed_values_are_checked_like_a_scene_file_and_refusals_shown(studio, page_client):
    page, client = page_client
    _settle(studio, client)
    scene0 = studio.scene
    studio.session.selection.select(studio.scene, "block")  # the Edit fields edit the selection
    _settle(studio, client)
    yaw = _input(page, "Yaw [deg]")
    _until(yaw.is_enabled, what="the yaw field enabled for the selected block")
    yaw.fill("-105.5")
    _until(
        lambda: studio.scene.obstacle("block").yaw_deg == -105.5,
        what="a yaw to a tenth of a degree",
    )
    assert yaw.input_value() == "-105.5"
    yaw.fill("-1000000")
    _until(lambda: studio.scene.obstacle("block").yaw_deg == 80.0, what="the yaw normalised")
    _until(lambda: yaw.input_value() == "80", what="the field showing the normalised yaw")
    kept = studio.scene
    show_toasts(page, True)
    try:
        _input(page, "Size [m]", 2).fill("6")  # 6 m tall in a 3 m room (its centre stays inside)
        assert "the whole box must stay inside the room" in _toast(page, "would reach z")
        _until(
            lambda: "edit refused: obstacles[0].size" in _input(page, "Status").input_value(),
            what="the refusal in the status line",
        )
        assert studio.scene is kept
        _open_folder(page, "Parameters")
        _input(page, "base_v_max [m/s]").fill("1000000000")
        words = f"1e+09 m/s is outside its range, {parameters.range_of('base_v_max').words('m/s')}"
        assert words in _toast(page, "params.base_v_max")
        assert studio.scene is kept and studio.scene.params == {}
        _open_folder(page, "Parameters")
    finally:
        show_toasts(page, False)
        studio.set_scene(scene0)
        _settle(studio, client)
