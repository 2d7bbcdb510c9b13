"""The reviewers' recording of a plan, one HTML file that explains itself (``aerial-pnp demos``).

It is drawn as ``exports.record_html`` draws its recording (a viser server of its own on a free
loopback port, no browser: the scene and the plan once with the studio's ``LayerDrawer``, then
viser's scene serializer records the robot at ``rate_hz`` with ``insert_sleep`` between poses),
and says what it shows, since viser records the scene and not its GUI:

- a label over the robot that follows it with the time and the phase then (``phase_text``:
  flying, approaching, reaching, gripping, retracting, departing, and the task), a scene node
  whose text changes along the recording's timeline;
- a panel over the page (``overlay_html``, HTML added to the player's page, no script): the
  scene's title and description, the plan's outcome, the legend of the layers drawn
  (``legend.legend_markdown``, the rows of ``palette.LEGEND``) and how to use the player. It can
  be folded away (a ``<details>`` element).
"""

from __future__ import annotations

import html
from pathlib import Path

import numpy as np

from planner_core.plan import Plan
from planner_core.scene import atomic_write_text

from . import palette as P
from .exports import RECORDED_LAYERS, RECORDING_HZ
from .palette import Swatch

OVERLAY_ID = "aerial-pnp-recording"
"""The id of the page's panel (the browser tests find it by it)."""
PHASE_LABEL = "/recording/phase"
PHASE_LIFT_M = 0.45
"""The phase label sits this far [m] above the base."""
OVERLAY_CSS = (
    "position:fixed;top:10px;left:10px;z-index:1000;max-width:360px;max-height:80vh;"
    "overflow:auto;background:rgba(255,255,255,0.93);color:#222;padding:8px 12px;"
    "border-radius:6px;box-shadow:0 1px 6px rgba(0,0,0,0.35);"
    "font:13px/1.35 system-ui,-apple-system,'Segoe UI',sans-serif"
)


def task_words(plan: Plan, index: int) -> str:
    """``task-0 (pick object)``: a manipulation's task as the studio's labels name it."""
    tasks = plan.scene.tasks
    if not 0 <= index < len(tasks):
        return f"task-{index}"
    t = tasks[index]
    return f"task-{index} ({t.kind}" + (f" {t.name})" if t.name else ")")


def phase_text(plan: Plan, t: float) -> str:
    """The phase label at ``t`` [s]: ``12.4 s: reaching task-0 (pick object)``; the flight near
    a task is ``approaching`` before the arm reaches and ``departing`` after it retracted."""
    from .timeline import near_task_at, phase_at

    phase = phase_at(plan, t)
    m = near_task_at(plan, t)
    if m is None:
        return f"{t:.1f} s: {phase}"
    if phase == "flying":
        phase = "approaching" if t < m.t_B else "departing"
    return f"{t:.1f} s: {phase} {task_words(plan, m.index)}"


def outcome_words(plan: Plan) -> str:
    """One line on the plan: ok and its flight time, or where it failed."""
    if plan.ok:
        return f"Plan ok: {plan.duration:.1f} s of flight, checked by the verifier."
    f = plan.failure
    why = f"{f.stage}: {f.reason}" if f is not None else plan.status
    return f"Plan FAILED ({why}); the last state planned is shown, dimmed."


def legend_swatches(plan: Plan, layers: tuple[str, ...] = RECORDED_LAYERS) -> list[Swatch]:
    """The rows of ``palette.LEGEND`` for what the recording of ``plan`` shows: the layers
    ``layers`` and the name labels, without the rows of things it does not hold (an obstacle kind
    or a task kind the scene has none of, the approach without a manipulation, the violations of
    a plan that passed) or of the studio alone (the selection's outline)."""
    from .legend import visible_swatches
    from .plots import violation_points

    scene = plan.scene
    kinds = {o.kind for o in scene.obstacles}
    tasks = {t.kind for t in scene.tasks}
    out = [("obstacles", P.SELECTION)]  # (layer, colour) of the rows left out
    out += [("obstacles", c) for kind, c in P.OBSTACLE.items() if kind not in kinds]
    out += [
        ("tasks", c) for kind, c in (("pick", P.OBJECT), ("place", P.TARGET)) if kind not in tasks
    ]
    if not plan.manipulations:
        out += [("approach", P.APPROACH), ("approach", P.DEPART), ("tasks", P.YAW_ARROW)]
    if not violation_points(plan):
        out.append(("violations", P.FAILURE))
    rows = visible_swatches({key: True for key in (*layers, "labels")})
    return [w for w in rows if not any(_is(w, layer, c) for layer, c in out)]


def _is(w: Swatch, layer: str, color) -> bool:
    """Whether the legend row ``w`` is the one of ``layer`` drawn in ``color`` (its first)."""
    return w.layer == layer and bool(w.colors) and np.array_equal(w.colors[0], color)


def legend_html(plan: Plan, layers: tuple[str, ...] = RECORDED_LAYERS) -> str:
    """The legend block: a swatch and its words per row (``legend_swatches``), then the speed
    colour bars of the trajectories (0 to the plan's top speed, in m/s)."""
    from .legend import LEGEND_ID, bar_html, plan_speeds, swatch_html

    rows = [
        f"<div>{swatch_html(w)}<b>{w.words}</b>: {w.meaning}</div>"
        for w in legend_swatches(plan, layers)
    ]
    speeds = plan_speeds(plan)
    for layer, lo, hi in P.SPEED_RAMPS:
        if layer in layers:
            rows.append(bar_html(layer, lo, hi, speeds.of(layer), True))
    return f'<div id="{LEGEND_ID}" style="font-size:12px">{"".join(rows)}</div>'


def overlay_html(plan: Plan, layers: tuple[str, ...] = RECORDED_LAYERS) -> str:
    """The page's panel: title, description, outcome, the legend of ``layers``, how to play."""
    scene = plan.scene
    title = html.escape(scene.title or "aerial-pnp plan")
    desc = html.escape(scene.description or "")
    legend = legend_html(plan, layers)
    help_ = (
        "The label over the robot gives the time and the phase. Play, pause and scrub below; "
        "drag to orbit, scroll to zoom."
    )
    return (
        f'<details id="{OVERLAY_ID}" open style="{OVERLAY_CSS}">'
        f'<summary style="cursor:pointer;font-weight:bold;font-size:15px">{title}</summary>'
        + (f'<p class="description" style="margin:6px 0">{desc}</p>' if desc else "")
        + f'<p class="outcome" style="margin:6px 0">{html.escape(outcome_words(plan))}</p>'
        f'<div style="margin:6px 0 2px;font-weight:bold">Legend</div>{legend}'
        f'<p style="margin:6px 0 0;color:#555">{help_}</p></details>'
    )


def with_overlay(page: str, overlay: str) -> str:
    """The player's page ``page`` with ``overlay`` added at the end of its body."""
    at = page.rfind("</body>")
    return page + overlay if at < 0 else page[:at] + overlay + page[at:]


def record_html(
    plan: Plan, rate_hz: float = RECORDING_HZ, layers: tuple[str, ...] = RECORDED_LAYERS
) -> str:
    """A self-contained HTML page replaying ``plan`` in real time, which says what it shows."""
    import viser

    from .layers import LAYERS, LayerDrawer
    from .plots import violation_points
    from .robot import robot_pose
    from .stage import quiet, set_up
    from .timeline import duration_of

    with quiet():
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        set_up(server, plan.scene)
        drawer = LayerDrawer(server.scene)
        for spec in LAYERS:
            drawer.set_visible(spec.key, spec.key in layers)
        drawer.draw_scene(plan.scene)
        drawer.draw_plan(plan, dimmed=not plan.ok)
        drawer.draw_violations(violation_points(plan))
        duration = duration_of(plan)
        label = server.scene.add_label(
            PHASE_LABEL, phase_text(plan, 0.0), font_screen_scale=1.2, anchor="bottom-center"
        )

        def pose_at(t: float) -> None:
            pose = robot_pose(plan, t)
            drawer.draw_robot(pose)
            label.text = phase_text(plan, t)
            if pose is not None:
                label.position = np.asarray(pose.position, float) + [0.0, 0.0, PHASE_LIFT_M]

        pose_at(0.0)
        rec = server.get_scene_serializer()
        n = max(1, int(np.ceil(duration * rate_hz)))
        for k in range(1, n + 1):
            rec.insert_sleep(1.0 / rate_hz)
            pose_at(min(k / rate_hz, duration))
        rec.insert_sleep(1.0)  # a moment at the end before the player loops
        return with_overlay(rec.as_html(), overlay_html(plan, layers))
    finally:
        with quiet():
            server.stop()


def write_recording(plan: Plan, path: str | Path, rate_hz: float = RECORDING_HZ) -> int:
    """Write the recording atomically; return its size in bytes."""
    page = record_html(plan, rate_hz)
    atomic_write_text(path, page)  # mode 0o666 less the umask, like any file a program writes
    return len(page.encode("utf-8"))
