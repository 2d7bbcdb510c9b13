"""Recorded plans and self-explaining recordings in a real browser (headless Debian Chromium,
Playwright): a studio started as ``aerial-pnp studio --plan PLAN.json`` starts it shows that plan
as recorded (the same plan, counter and trajectory; the status says it is recorded and read-only;
nothing is planned); *Open plan from computer...* (a real click and the file chooser) shows
another one; bad files (not JSON, a scene file, a newer format) are refused with what is wrong and
change nothing; the first edit replans from the plan's scene; and a recording opened from
``file://`` shows its title and its legend. One studio and one page for the module."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from page_waits import offline, went_online

from studio import palette as P
from studio import recorded, recording
from studio.browser import barrier, open_studio, wait_panel_value

REPO = Path(__file__).resolve().parent.parent
VIEW = (880, 600)
DEADLINE_MS = 60_000
STATUS_HAS_JS = """([label, words]) => {
  const xp = `//label[normalize-space()='${label}']` +
    `/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input`;
  const el = document.evaluate(
    xp, document, null, XPathResult.FIRST_ORDERED_NODE_TYPE, null
  ).singleNodeValue;
  return el !== null && words.every((w) => el.value.includes(w));
}"""


def _wait_has(page, label: str, *words: str) -> None:
    """Wait until the sidebar's input ``label`` shows every one of ``words``."""
    page.wait_for_function(STATUS_HAS_JS, arg=[label, list(words)], timeout=DEADLINE_MS)


def _value(page, label: str) -> str:
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,"
        f"'mantine-Flex-root')][1]//input"
    ).first.input_value()


class CountingPlanner:
    def __init__(self) -> None:
        from planner_core.pipeline import plan

        self.calls, self._plan = 0, plan

    def __call__(self, scene, **kw):
        self.calls += 1
        return self._plan(scene, **kw)


@pytest.fixture(scope="module")
def plans(tmp_path_factory, ok_plan, simple_scene):
    """Two plan files (the simple scene's, and with its block moved) and three bad files."""
    from planner_core.pipeline import plan
    from studio import editing

    folder = tmp_path_factory.mktemp("plans")
    first, other = folder / "simple.plan.json", folder / "other.plan.json"
    ok_plan.save(first)
    moved = plan(editing.move(simple_scene, "block", (0.0, 0.6, 1.4)))
    assert moved.ok
    moved.save(other)
    newer = json.loads(first.read_text())
    newer["format"] = "aerial-pnp/plan@2"
    bad = {
        "notes.json": (b"{ this is not JSON", "not valid JSON"),
        "bin_pick.json": ((REPO / "scenes" / "bin_pick.json").read_bytes(), "a scene file"),
        "newer.plan.json": (json.dumps(newer).encode(), "'aerial-pnp/plan@2'"),
    }
    for name, (content, _) in bad.items():
        (folder / name).write_bytes(content)
    return first, other, {folder / name: words for name, (_, words) in bad.items()}


@pytest.fixture(scope="module")
def started(plans, tmp_path_factory):
    """The studio as ``aerial-pnp studio --plan simple.plan.json`` starts it (its parser and its
    loader), planning in this process with a counting planner."""
    import argparse

    from studio import commands
    from studio.app import StudioServer

    parser = argparse.ArgumentParser(prog="aerial-pnp")
    commands.register(parser.add_subparsers())
    args = parser.parse_args(["studio", "--plan", str(plans[0]), "--port", "0"])
    scene, path, rec = commands._load(args)
    planner = CountingPlanner()
    st = StudioServer(
        scene,
        path,
        recorded=rec,
        planner=planner,
        scenes_dir=tmp_path_factory.mktemp("user"),
        toggles={"corridor": False, "manipulation": False, "approach_tubes": False},
    )
    st.start("127.0.0.1", 0)
    assert st.wait_drawn(timeout=60)
    yield st, planner
    st.stop()


@pytest.fixture(scope="module")
def page_client(browser, started):
    st, _ = started
    page, client = open_studio(browser, st, *VIEW)
    page.get_by_text("Scene files", exact=True).first.click()  # open the folder
    yield page, client
    page.close()


def _upload_plan(page, path: Path) -> None:
    """Click *Open plan from computer...* and choose ``path`` in the file chooser."""
    with page.expect_file_chooser(timeout=DEADLINE_MS) as chooser:
        page.get_by_role("button", name="Open plan from computer...").click()
    chooser.value.set_files(str(path))


def test_the_plan_given_on_the_command_line_shows_as_recorded(started, page_client, plans, helpers):
    st, planner = started
    page, client = page_client
    rec = recorded.read_plan(plans[0])
    assert isinstance(st.plan, recorded.RecordedPlan) and st.plan.to_dict() == rec.to_dict()
    assert planner.calls == 0, "nothing was planned"
    total = rec.timings_ms["total"]
    _wait_has(
        page,
        "Status",
        "recorded plan from simple.plan.json (read-only until you edit)",
        f"ok: plan 1 in {total:.0f} ms, {rec.duration:.1f} s of flight",
    )
    wait_panel_value(page, "Plans drawn", "1", timeout=60)
    wait_panel_value(page, "File", "(plan simple.plan.json)", timeout=60)
    shown = helpers.calibrate(st, client, {"slow": P.BASE_SLOW, "fast": P.BASE_FAST})
    barrier(client)
    img = helpers.render(client, scale=1.0)
    base = helpers.ramp_mask(img, shown["slow"], shown["fast"], tol=25)
    assert base.sum() > 100, f"the recorded base trajectory is drawn: {base.sum()} pixels"


def test_open_plan_from_computer_shows_another_recorded_plan(started, page_client, plans):
    st, planner = started
    page, _ = page_client
    _upload_plan(page, plans[1])
    _wait_has(page, "Status", "recorded plan from other.plan.json (read-only until you edit)")
    wait_panel_value(page, "Plans drawn", "2", timeout=60)
    wait_panel_value(page, "File", "(plan other.plan.json)", timeout=60)
    assert st.plan.to_dict() == recorded.read_plan(plans[1]).to_dict()
    assert st.scene == st.plan.scene and planner.calls == 0


def test_bad_plan_files_are_refused_and_change_nothing(started, page_client, plans):
    st, planner = started
    page, _ = page_client
    for path, words in plans[2].items():
        before, plan, counter = st.snapshot(), st.plan, st.plan_counter
        _upload_plan(page, path)
        _wait_has(page, "Status", path.name, words)
        assert st.snapshot() == before and st.plan is plan and st.plan_counter == counter
    assert planner.calls == 0


def test_the_first_edit_replans_from_the_plans_scene(started, page_client):
    st, planner = started
    page, _ = page_client
    shown = st.plan
    assert st.apply_edit("block", (0.0, -0.6, 1.4))  # the code path of a gizmo drag
    assert st.wait_drawn(timeout=60)
    assert planner.calls == 1 and st.plan is not shown and st.plan.scene == st.scene
    assert st.scene.tasks == shown.scene.tasks, "replanned from the recorded plan's scene"
    _wait_has(page, "Status", "ok: plan 3")
    assert "recorded plan" not in _value(page, "Status")
    wait_panel_value(page, "File", "(no file)", timeout=60)


def test_a_recording_from_a_file_shows_its_title_and_legend(browser, ok_plan, tmp_path):
    target = tmp_path / "simple.html"
    recording.write_recording(ok_plan, target, rate_hz=2.0)
    page = browser.new_page(viewport={"width": 900, "height": 600})
    requests = offline(page)
    try:
        page.goto(target.as_uri())
        page.locator("canvas").first.wait_for(timeout=DEADLINE_MS)
        panel = page.locator(f"#{recording.OVERLAY_ID}")
        title = panel.locator("summary")
        title.wait_for(state="visible", timeout=DEADLINE_MS)
        assert title.inner_text().strip() == ok_plan.scene.title
        for meaning in ("base trajectory", "end-effector trajectory", "object to pick"):
            assert panel.get_by_text(meaning).first.is_visible(), meaning
        assert panel.get_by_text("Plan ok").is_visible()
        box = panel.bounding_box()
        assert box is not None and box["width"] > 150 and box["height"] > 150
    finally:
        page.close()
    assert not went_online(requests)
