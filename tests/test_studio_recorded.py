"""Recorded plans (``studio.recorded``) and the recordings that explain themselves
(``studio.recording``), without a browser: a plan file reads back as the very plan that was saved
(its file content, bit for bit); a bad file (not JSON, a scene file, a newer format, a refused
run, a malformed field) is refused with a message naming the file and the problem; the studio
shows a recorded plan without planning, says so, keeps it on a refused file, and replans from its
scene at the first edit; the File list shows the open file; ``aerial-pnp studio --plan``; and the
recording's title, legend and phase label."""

from __future__ import annotations

import base64
import json
import re
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from planner_core.errors import SceneError
from studio import files, recorded, recording

REPO = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-c", "import sys; from studio.cli import main; sys.exit(main())"]


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory, ok_plan) -> Path:
    p = tmp_path_factory.mktemp("plans") / "simple.plan.json"
    ok_plan.save(p)
    return p


def _plan_dict(plan_file: Path) -> dict:
    return json.loads(plan_file.read_text())


# ----------------------------------------------------------------------------- reading
def test_a_plan_file_reads_back_as_the_plan_that_was_saved(plan_file, ok_plan):
    r = recorded.read_plan(plan_file)
    assert isinstance(r, recorded.RecordedPlan) and r.source == "simple.plan.json"
    assert json.loads(json.dumps(r.to_dict())) == _plan_dict(plan_file)
    assert r.scene == ok_plan.scene and r.ok and r.duration == ok_plan.duration
    assert r.samples is not None and r.samples.t.shape == ok_plan.samples.t.shape
    assert abs(r.samples.base_position - ok_plan.samples.base_position).max() < 1e-6  # 7 digits
    assert (
        recorded.status_note(r) == "recorded plan from simple.plan.json (read-only until you edit)"
    )
    assert recorded.status_note(ok_plan) is None
    assert recorded.status_line("ok: plan 1", ok_plan) == "ok: plan 1"
    assert recorded.status_line("ok: plan 1", r).endswith("; ok: plan 1")


def test_a_failed_plan_reads_back_with_its_failure(tmp_path, failed_plan):
    path = tmp_path / "failed.plan.json"
    failed_plan.save(path)
    r = recorded.read_plan(path)
    assert not r.ok and r.failure == failed_plan.failure
    assert json.loads(json.dumps(r.to_dict())) == json.loads(path.read_text())


def test_an_upload_reads_as_the_file_does(plan_file):
    r = recorded.parse_plan_upload("mine.plan.json", plan_file.read_bytes())
    assert r.source == "mine.plan.json"
    assert json.loads(json.dumps(r.to_dict())) == _plan_dict(plan_file)


def _bad_plans(plan_file: Path) -> dict[str, tuple[bytes, str]]:
    """name -> (content, what the message must say)."""
    d = _plan_dict(plan_file)
    newer = dict(d, format="aerial-pnp/plan@2")
    refused = dict(d, scene=None, failure={"stage": "scene", "reason": "start outside bounds"})
    broken = json.loads(json.dumps(d))
    broken["samples"]["t"] = "soon"
    scene = (REPO / "scenes" / "bin_pick.json").read_bytes()
    return {
        "text.json": (b"this is not json", "not valid JSON"),
        "binary.json": (b"\xff\xfe\x00", "not UTF-8"),
        "list.json": (b"[1, 2]", "a JSON list, not an object"),
        "scene.json": (scene, "this is a scene file, not a plan file"),
        "newer.plan.json": (json.dumps(newer).encode(), "'aerial-pnp/plan@2' is a plan format"),
        "other.json": (b'{"format": "something/else@1"}', "not a plan file"),
        "refused.plan.json": (json.dumps(refused).encode(), "start outside bounds"),
        "broken.plan.json": (json.dumps(broken).encode(), "samples"),
    }


def test_bad_plan_files_are_refused_with_what_is_wrong(plan_file, tmp_path):
    for name, (content, words) in _bad_plans(plan_file).items():
        path = tmp_path / name
        path.write_bytes(content)
        with pytest.raises(SceneError) as e:
            recorded.read_plan(path)
        assert words in str(e.value) and str(path) in str(e.value), (name, str(e.value))
        with pytest.raises(SceneError) as e:
            recorded.parse_plan_upload(name, content)
        assert words in str(e.value) and f"<upload {name}>" in str(e.value), (name, str(e.value))
        assert str(tmp_path) not in str(e.value), "an upload's message names the upload"


# ----------------------------------------------------------------------------- in the studio
class CountingPlanner:
    """The planner, in this process, counting its calls."""

    def __init__(self) -> None:
        from planner_core.pipeline import plan

        self.calls = 0
        self._plan = plan
        self._lock = threading.Lock()

    def __call__(self, scene, **kw):
        with self._lock:
            self.calls += 1
        return self._plan(scene, **kw)


@pytest.fixture()
def recorded_studio(plan_file, tmp_path):
    from studio.app import StudioServer

    r = recorded.read_plan(plan_file)
    planner = CountingPlanner()
    st = StudioServer(
        r.scene, None, recorded=r, planner=planner, gizmos=False, scenes_dir=tmp_path / "user"
    )
    st.start("127.0.0.1", 0)
    assert st.wait_drawn(timeout=60)
    yield st, r, planner
    st.stop()


def test_the_studio_shows_a_recorded_plan_without_planning(recorded_studio):
    st, r, planner = recorded_studio
    assert st.plan is r and st.shown_plan() is r and st.plan_counter == 1
    assert planner.calls == 0, "a recorded plan is shown, not planned"
    assert st.status_text.startswith(
        "recorded plan from simple.plan.json (read-only until you edit); ok: plan 1"
    )
    assert st.gui.status.status.value == st.status_text
    assert st.gui.files.file.value == "(plan simple.plan.json)"
    assert st.scene == r.scene and st.scene_path is None


def test_the_no_avoidance_comparison_keeps_the_recorded_plan(recorded_studio):
    st, r, planner = recorded_studio
    st.set_toggle("no_avoidance", True)
    assert st.wait_drawn(timeout=60)
    assert st.plan is r and planner.calls == 1, "only the comparison was planned"
    assert st.no_avoidance_plan is not None and st.no_avoidance_plan.no_avoidance
    assert "recorded plan from simple.plan.json" in st.status_text


def test_a_bad_plan_file_leaves_the_studio_as_it_was(recorded_studio, plan_file):
    st, r, planner = recorded_studio
    before = st.snapshot()
    for name, (content, words) in _bad_plans(plan_file).items():
        assert not st.open_plan_upload(name, content)
        assert st.wait_synced()
        assert words in st.status_text and name in st.status_text, st.status_text
        assert st.snapshot() == before and st.plan is r
    assert planner.calls == 0


def test_the_first_edit_replans_from_the_plans_scene(recorded_studio):
    st, r, planner = recorded_studio
    assert st.apply_edit("block", (0.0, 0.4, 1.4))
    assert st.wait_drawn(timeout=60)
    assert planner.calls == 1 and st.plan is not r and st.plan.scene == st.scene
    assert st.scene != r.scene and st.scene.tasks == r.scene.tasks
    assert "recorded plan" not in st.status_text and st.status_text.startswith("ok: plan 2")
    assert st.gui.files.file.value == files.NO_FILE
    assert st.undo() and st.wait_drawn(timeout=60)
    assert st.scene == r.scene, "undo goes back to the recorded plan's scene"


def test_opening_a_plan_file_replaces_the_scene_and_undo_goes_back(
    plan_file, simple_scene, simple_scene_path, tmp_path
):
    from studio.app import StudioServer

    planner = CountingPlanner()
    st = StudioServer(
        simple_scene, simple_scene_path, planner=planner, gizmos=False, scenes_dir=tmp_path
    )
    st.start("127.0.0.1", 0)
    try:
        assert st.wait_drawn(timeout=60) and planner.calls == 1
        assert st.gui.files.file.value == "(simple.json)", "the File list shows the open file"
        assert st.open_file(files.BUNDLED_DIR / "bin_pick.json") and st.wait_drawn(timeout=60)
        assert st.gui.files.file.value == "bundled/bin_pick.json"
        assert st.open_plan(plan_file) and st.wait_drawn(timeout=60)
        assert planner.calls == 2 and isinstance(st.plan, recorded.RecordedPlan)
        assert st.plan.to_dict() == recorded.read_plan(plan_file).to_dict()
        assert "recorded plan from simple.plan.json" in st.status_text
        assert st.undo() and st.wait_drawn(timeout=60)
        assert st.scene_path == files.BUNDLED_DIR / "bin_pick.json"
        assert st.gui.files.file.value == "bundled/bin_pick.json"
        assert not st.open_plan(tmp_path / "missing.plan.json")
        assert st.wait_synced() and "missing.plan.json" in st.status_text
    finally:
        st.stop()


# ----------------------------------------------------------------------------- command line
def _cli(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(
        CLI + list(args), cwd=REPO, capture_output=True, text=True, timeout=timeout
    )


def test_studio_plan_refuses_a_scene_too_and_bad_plan_files(plan_file, tmp_path):
    r = _cli("studio", "--plan", str(plan_file), "aerial_transport")
    assert r.returncode == 2 and "not allowed with" in r.stderr
    bad = tmp_path / "scene.json"
    bad.write_bytes((REPO / "scenes" / "bin_pick.json").read_bytes())
    r = _cli("studio", "--plan", str(bad), "--port", "0")
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("aerial-pnp studio: ") and "not a plan file" in r.stderr
    r = _cli("studio", "--plan", str(tmp_path / "none.plan.json"), "--port", "0")
    assert r.returncode == 2 and "none.plan.json" in r.stderr, r.stderr


def test_studio_plan_serves_the_recorded_plan(plan_file, tmp_path):
    import os
    import signal

    env = dict(os.environ, AERIAL_PNP_SCENES=str(tmp_path))
    proc = subprocess.Popen(
        CLI + ["studio", "--plan", str(plan_file), "--port", "0"],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = proc.stdout.readline()  # the studio says where it serves once it does
        assert f"recorded plan {plan_file} on http://127.0.0.1:" in line, line
        url = re.search(r"http://\S+", line).group(0)
        import urllib.request

        with urllib.request.urlopen(url, timeout=30) as page:
            assert page.status == 200
    finally:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err


# ----------------------------------------------------------------------------- recordings
def _messages(page: str) -> list:
    """The messages of a viser recording page: ``(time [s], message)``."""
    import msgspec
    import zstandard

    data = base64.b64decode(re.search(r'__VISER_EMBED_DATA__="([^"]+)"', page).group(1))
    inner = zstandard.ZstdDecompressor().decompress(data[8:], int.from_bytes(data[:8], "little"))
    n = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8 : 8 + n])["messages"]


def test_the_phase_text_follows_the_plan(ok_plan):
    m = ok_plan.manipulations[0]
    assert recording.phase_text(ok_plan, 0.0) == "0.0 s: flying"
    assert recording.task_words(ok_plan, 0) == "task-0 (pick object)"
    reach = 0.5 * (m.t_B + m.t_G)
    assert recording.phase_text(ok_plan, reach) == f"{reach:.1f} s: reaching task-0 (pick object)"
    grip = m.t_G + 0.5 * m.t_grip
    assert "gripping task-0" in recording.phase_text(ok_plan, grip)
    if m.t_approach is not None and m.t_approach < m.t_B - 0.2:
        t = 0.5 * (m.t_approach + m.t_B)
        assert "approaching task-0" in recording.phase_text(ok_plan, t)


def test_the_legend_holds_what_the_recording_shows(ok_plan):
    rows = {w.meaning for w in recording.legend_swatches(ok_plan)}
    assert {"base trajectory", "end-effector trajectory", "obstacle", "object to pick"} <= rows
    assert "screen" not in rows and "target to place on" not in rows, "nothing of the scene"
    assert not any("selected" in r for r in rows), "the studio's selection is not recorded"
    assert "failed verifier check (named)" not in rows, "the plan passed"
    assert "safe flight corridor" not in rows, "a layer the recording leaves out"


def test_the_overlay_escapes_the_scene_words(ok_plan):
    from planner_core.scene import parse_scene, scene_to_dict

    d = scene_to_dict(ok_plan.scene)
    d.update(title="<b>bold</b> & co", description='a "quoted" <script>x</script>')
    plan = type(ok_plan)(**{**ok_plan.__dict__, "scene": parse_scene(d, "<t>")})
    html = recording.overlay_html(plan)
    assert "&lt;b&gt;bold&lt;/b&gt; &amp; co" in html and "<script>" not in html
    assert f'id="{recording.OVERLAY_ID}"' in html and "Plan ok" in html


def test_a_recording_carries_its_title_legend_and_phase_along_the_timeline(ok_plan):
    page = recording.record_html(ok_plan, rate_hz=2.0)
    panel = page[page.index(f'<details id="{recording.OVERLAY_ID}"') :]
    assert ok_plan.scene.title in panel and "base trajectory" in panel
    assert page.rstrip().endswith("</html>"), "the panel is inside the page"
    texts = []
    for t, msg in _messages(page):
        if msg.get("name") == recording.PHASE_LABEL:
            text = msg.get("props", msg.get("updates", {})).get("text")
            if text:
                texts.append((t, text))
    assert len(texts) >= int(ok_plan.duration * 2.0), texts[:5]
    times = [t for t, _ in texts]
    assert times == sorted(times) and times[-1] - times[0] > 0.9 * ok_plan.duration
    phases = {text.split(": ", 1)[1].split(" task")[0] for _, text in texts}
    assert {"flying", "reaching", "retracting"} <= phases, phases
