"""Fixtures of the studio's tests: scenes of their own (a simple room, one pick), a studio server
on a free port per module, a session-wide headless Chromium (Debian's, via Playwright), and
helpers to classify the pixels of a render and to drag a gizmo with the real mouse."""

from __future__ import annotations

import math
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from deadlines import FIRST_PLAN_DEADLINE_S

CHROMIUM = Path("/usr/lib/chromium/chromium")

# Property tests: random examples on a developer's machine, the same fixed ones in CI (CI=true),
# so that a submission's CI run cannot fail on an example nobody has seen.
try:
    import os as _os

    from hypothesis import settings as _hsettings

    _hsettings.register_profile("ci", derandomize=True, print_blob=True)
    if _os.environ.get("CI"):
        _hsettings.load_profile("ci")
except ImportError:  # hypothesis is a test dependency; without it the property tests fail on import
    pass


# ----------------------------------------------------------------------------- user folder
def _temporary_folder_in(tmp_path_factory, variable: str, name: str):
    """Point ``variable`` at a fresh temporary folder for the whole session, then restore it."""
    import os

    folder = tmp_path_factory.mktemp(name)
    old = os.environ.get(variable)
    os.environ[variable] = str(folder)
    yield folder
    if old is None:
        os.environ.pop(variable, None)
    else:
        os.environ[variable] = old


@pytest.fixture(scope="session", autouse=True)
def user_scenes_folder(tmp_path_factory):
    """Saves and autosaves of every test (and of the commands they start) go to a temporary
    folder, never to ~/.aerial-pnp/scenes."""
    yield from _temporary_folder_in(tmp_path_factory, "AERIAL_PNP_SCENES", "user-scenes")


@pytest.fixture(scope="session", autouse=True)
def cache_folder(tmp_path_factory):
    """The revised workspace's disk cache of every test (and of the commands they start) goes to a
    temporary folder, never to the user's cache."""
    yield from _temporary_folder_in(tmp_path_factory, "AERIAL_PNP_CACHE", "cache")


# ----------------------------------------------------------------------------- scenes
def simple_scene_dict(**over) -> dict:
    """A 6 x 6 x 3 m room: start at x = -2, one pick at x = +2, a block in between."""
    d = {
        "format": "aerial-pnp/scene@1",
        "title": "studio test: one pick behind a block",
        "bounds": {"min": [-3.0, -3.0, 0.0], "max": [3.0, 3.0, 3.0]},
        "resolution": 0.1,
        "start": [-2.0, 0.0, 1.5],
        "end": [-2.0, 0.0, 1.5],
        "tasks": [{"kind": "pick", "position": [2.0, 0.0, 1.0], "yaw_deg": 0.0, "name": "object"}],
        "obstacles": [
            {
                "name": "block",
                "center": [0.0, 0.0, 1.4],
                "size": [0.6, 1.2, 1.2],
                "yaw_deg": 0.0,
                "kind": "obstacle",
            }
        ],
        "params": {},
    }
    d.update(over)
    return d


@pytest.fixture(scope="session")
def simple_scene():
    from planner_core.scene import parse_scene

    return parse_scene(simple_scene_dict(), "<test scene>")


@pytest.fixture(scope="session")
def ok_plan(simple_scene):
    """The simple scene's plan (plans are immutable: one for the whole session)."""
    from planner_core.pipeline import plan

    p = plan(simple_scene)
    assert p.ok, p.failure
    return p


@pytest.fixture(scope="session")
def failed_plan(simple_scene):
    """The simple scene with its block moved onto the way: a failed plan."""
    from planner_core.pipeline import plan
    from studio import editing

    p = plan(editing.move(simple_scene, "block", (2.0, 0.0, 1.5)))
    assert not p.ok
    return p


@pytest.fixture(scope="module")
def drawer():
    """The studio's layer drawer against a real viser server with no browser."""
    import viser

    from studio import layers

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield layers.LayerDrawer(srv.scene)
    srv.stop()


@pytest.fixture(scope="session")
def simple_scene_path(tmp_path_factory, simple_scene) -> Path:
    from planner_core.scene import save_scene

    p = tmp_path_factory.mktemp("scenes") / "simple.json"
    save_scene(simple_scene, p)
    return p


# ----------------------------------------------------------------------------- browser
@pytest.fixture(scope="session")
def browser():
    """Headless Debian Chromium. Missing browser = a failure that says how to install it."""
    if not CHROMIUM.exists():
        pytest.fail(
            f"{CHROMIUM} is missing: the browser tests need Debian's Chromium. Install it with "
            f"`sudo apt-get install chromium` or `make chromium` (never `playwright install`).",
            pytrace=False,
        )
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.fail(
            "the Python package playwright is missing: pip install -e '.[test]'", pytrace=False
        )
    from studio import browser as sb

    with sync_playwright() as pw:
        b = sb.launch(pw)
        yield b
        b.close()


@pytest.fixture(scope="module")
def studio(simple_scene, simple_scene_path, tmp_path_factory):
    """A studio on a free loopback port, on the simple scene, with its first plan drawn; its user
    folder (saves, autosave) is its own, so no module finds another one's autosave."""
    from studio.app import StudioServer

    st = StudioServer(simple_scene, simple_scene_path, scenes_dir=tmp_path_factory.mktemp("user"))
    st.start("127.0.0.1", 0)
    assert st.wait_drawn(timeout=FIRST_PLAN_DEADLINE_S), "the first plan was not drawn"
    yield st
    st.stop()


# ----------------------------------------------------------------------------- helpers
def wxyz_to_matrix(wxyz) -> np.ndarray:
    w, x, y, z = (float(v) for v in wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def project(client, p) -> np.ndarray:
    """World point -> pixel (u, v) of the client's canvas (viser cameras use OpenCV axes)."""
    cam = client.camera
    R = wxyz_to_matrix(cam.wxyz)
    pc = R.T @ (np.asarray(p, float) - np.asarray(cam.position, float))
    H, W = cam.image_height, cam.image_width
    f = (H / 2.0) / math.tan(cam.fov / 2.0)
    return np.array([f * pc[0] / pc[2] + W / 2.0, f * pc[1] / pc[2] + H / 2.0])


def page_point(page, client, p) -> tuple[float, float]:
    box = page.locator("canvas").first.bounding_box()
    u, v = project(client, p)
    return (
        box["x"] + u * box["width"] / client.camera.image_width,
        box["y"] + v * box["height"] / client.camera.image_height,
    )


def drag_gizmo(
    page, client, studio, name: str, axis: int, metres: float, steps: int = 12, pause: float = 0.06
):
    """Drag the translation arrow ``axis`` (0 x, 1 y, 2 z) of gizmo ``name`` by about ``metres``
    with the real mouse: press near the arrow's tip, move in steps, release."""
    page.bring_to_front()  # a background page gets few animation frames: its mouse events crawl
    g = studio.gizmos.handle(name)
    c = np.array(g.position, float)
    R = wxyz_to_matrix(g.wxyz)
    d = R[:, axis]
    grab = (
        c + 0.88 * g.scale * d
    )  # beyond the rotation arcs (which meet the arrows nearer the centre)
    a = np.array(page_point(page, client, grab))
    b = np.array(page_point(page, client, grab + metres * d))
    page.mouse.move(*a)
    page.mouse.down()
    for k in range(1, steps + 1):
        page.mouse.move(*(a + (b - a) * k / steps))
        time.sleep(pause)
    page.mouse.up()


def render(client, scale: float = 0.5) -> np.ndarray:
    """The canvas (no GUI) as RGB uint8, the transparent background composited on white."""
    H = int(client.camera.image_height * scale)
    W = int(client.camera.image_width * scale)
    img = client.get_render(H, W, transport_format="png", timeout=60)
    rgb = img[..., :3].astype(float)
    a = img[..., 3:4].astype(float) / 255.0 if img.shape[-1] == 4 else 1.0
    return np.round(rgb * a + 255.0 * (1.0 - a)).astype(np.uint8)


def ramp_mask(img: np.ndarray, lo, hi, tol: float = 45.0) -> np.ndarray:
    """Pixels within ``tol`` (RGB distance) of the colour ramp from ``lo`` to ``hi``."""
    p = img.reshape(-1, 3).astype(float)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    d = hi - lo
    s = np.clip((p - lo) @ d / (d @ d), 0.0, 1.0)
    dist = np.linalg.norm(p - (lo + s[:, None] * d), axis=1)
    return (dist < tol).reshape(img.shape[:2])


def color_mask(img: np.ndarray, color, tol: float = 40.0) -> np.ndarray:
    return np.linalg.norm(img.astype(float) - np.asarray(color, float), axis=-1) < tol


def corridor_mask(img: np.ndarray) -> np.ndarray:
    """Teal tint of the translucent corridor over a light background: green and blue above red,
    green at least as strong as blue."""
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (g - r > 8) & (b - r > 5) & (g >= b - 4) & (r > 120)


def calibrate(studio, client, colors: dict) -> dict:
    """How the browser shows each colour of ``colors`` on a line: viser's renderer maps the colours
    of lines (unlit) through its colour pipeline, so the tests compare pixels against these.

    Draws a thick bar per colour 1.5 m in front of the camera, renders with every layer and the
    gizmos hidden (a corridor edge nearer than the bars, or a gizmo, would cross them), reads the
    bar centres."""
    shown = {k: on for k, on in studio.toggles.items() if on}
    for k in shown:
        studio.set_toggle(k, False)
    studio.gizmos.set_visible(False)  # drawn over everything: the selection's may cross a bar
    try:
        return _calibrate(studio, client, colors)
    finally:
        studio.gizmos.set_visible(studio.view.show_gizmos)
        for k in shown:
            studio.set_toggle(k, True)


def _calibrate(studio, client, colors: dict) -> dict:
    cam = client.camera
    R = wxyz_to_matrix(cam.wxyz)
    ahead = np.asarray(cam.position, float) + 1.5 * R[:, 2]
    names = list(colors)
    segs, cols = [], []
    for k, name in enumerate(names):
        y = (k - (len(names) - 1) / 2.0) * 0.06
        a, b = ahead + y * R[:, 1] - 0.15 * R[:, 0], ahead + y * R[:, 1] + 0.15 * R[:, 0]
        segs.append([a, b])
        cols.append([colors[name], colors[name]])
    h = studio.server.scene.add_line_segments(
        "/calibration", np.array(segs), np.array(cols, dtype=np.uint8), thickness=0.03
    )
    try:
        from studio.browser import barrier

        barrier(client)
        img = render(client, scale=1.0)
    finally:
        h.remove()
    out = {}
    for (a, b), name in zip(segs, names):
        u, v = project(client, 0.5 * (np.asarray(a) + np.asarray(b)))
        patch = img[int(v) - 1 : int(v) + 2, int(u) - 3 : int(u) + 4].reshape(-1, 3)
        out[name] = np.median(patch, axis=0)
    return out


@pytest.fixture(scope="session")
def helpers():
    return SimpleNamespace(
        project=project,
        page_point=page_point,
        drag_gizmo=drag_gizmo,
        render=render,
        ramp_mask=ramp_mask,
        color_mask=color_mask,
        corridor_mask=corridor_mask,
        simple_scene_dict=simple_scene_dict,
        calibrate=calibrate,
    )
