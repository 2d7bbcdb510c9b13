"""The status panel's words: outcome, failure (stage and cause), timings per stage, collision-loop
iterations, each manipulation's base choice, the verifier's checks and its minimum clearance per
phase. Pure functions of a ``Plan``; no viser here."""

from __future__ import annotations

from typing import Any

from planner_core.errors import STAGES
from planner_core.plan import Plan

from .status_bar import margin_rows, margins

STAGE_WORDS = {
    "scene": "reading the scene",
    "workspace": "the arm's workspace",
    "grasp": "choosing the grasp base positions",
    "grid": "the occupancy grid",
    "path": "the A* path search",
    "corridor": "the flight corridor",
    "base_trajectory": "the base trajectory",
    "ee_trajectory": "the end-effector trajectory",
    "collision": "the arm's collision loop",
    "verify": "the independent verification",
    "studio": "the studio",
}


def stage_words(stage: str) -> str:
    return STAGE_WORDS.get(stage, stage.replace("_", " "))


def one_line(plan: Plan | None, counter: int, error: str | None = None) -> str:
    """A short status line, e.g. ``ok: plan 4 in 83 ms`` or ``FAILED at grasp: ...``."""
    if error is not None:
        return f"FAILED in the planner (internal error): {error}"
    if plan is None:
        return "planning..."
    total = plan.timings_ms.get("total")
    took = f" in {total:.0f} ms" if total is not None else ""
    if plan.ok:
        return f"ok: plan {counter}{took}, {plan.duration:.1f} s of flight"
    f = plan.failure
    if f is None:
        return f"FAILED: plan {counter}{took}"
    return f"FAILED at {f.stage}: {f.reason}"


def _fmt_check(name: str, c: Any) -> str:
    if not isinstance(c, dict):
        return f"- {'✓' if c else '✗'} {name}"
    mark = "✓" if c.get("ok") else "✗"
    extra = []
    for k, v in c.items():
        if k == "ok":
            continue
        if isinstance(v, float):
            extra.append(f"{k} {v:.4g}")
        elif isinstance(v, (int, str, bool)) and len(str(v)) < 30:
            extra.append(f"{k} {v}")
    more = f" ({', '.join(extra[:3])})" if extra else ""
    return f"- {mark} {name}{more}"


def _m(x) -> str:
    return "-" if x is None else f"{float(x):.3f} m"


def base_choice_words(m) -> str:
    """One manipulation's base choice: why (``"default"`` or the base-helps step's sentence), the
    offset and yaw when they are not the default, and the clearances of the swept ways in and
    out."""
    bc = getattr(m, "base_choice", None) or {}
    reason = str(bc.get("reason") or "default")
    out = f"task-{m.index} ({m.kind}): {reason}"
    more = []
    offset = bc.get("offset")
    if offset is not None and any(abs(float(x)) > 1e-12 for x in offset):
        more.append("offset [" + ", ".join(f"{float(x):.2f}" for x in offset) + "]")
    if bc.get("yaw_deg") is not None:
        more.append(f"yaw {float(bc['yaw_deg']):.1f} deg")
    if bc.get("direction_rank"):
        more.append(f"approach direction no. {int(bc['direction_rank']) + 1}")
    if "approach_clearance_m" in bc or "depart_clearance_m" in bc:
        more.append(
            f"rotor disk swept clear by {_m(bc.get('approach_clearance_m'))} in, "
            f"{_m(bc.get('depart_clearance_m'))} out"
        )
    if bc.get("note"):
        more.append(str(bc["note"]))
    return out + (f" ({'; '.join(more)})" if more else "")


def clearance_words(verification) -> str | None:
    """``min clearance: flying 0.099 m, near task 0.017 m`` from ``min_clearance_by_phase``."""
    if not isinstance(verification, dict):
        return None
    by = verification.get("min_clearance_by_phase")
    if not isinstance(by, dict):
        return None
    return (
        f"**Min clearance:** flying (sphere) {_m(by.get('flying'))} · near task (rotor disk "
        f"+ shape polyhedron) {_m(by.get('near_task'))}"
    )


# ----------------------------------------------------------------------------- the panel's sections
DIMMED_LAST_GOOD = "The last good plan stays on screen, dimmed."
DIMMED_FAILED = "No good plan yet: what the planner computed before failing is drawn dimmed."
NO_EE_YET = (
    "_The end-effector trajectory is not in this plan yet: the arm is drawn at its rest point._"
)


def refused_words(refused: str) -> str:
    """The refused edit's reason, and that the scene stayed as it was."""
    return f"**Edit refused:** {refused}  \nThe scene was kept as it was.\n"


def headline_words(plan: Plan, counter: int) -> str:
    """An ok plan's headline: its duration [s], the flight time [s] against the time-optimal
    bound when the quality figures have one, and how many manipulations."""
    q = plan.quality or {}
    ratio = (
        f" ({q['flight_s']:.1f} s flying, {q['bound_ratio']:.2f} x the time-optimal bound)"
        if q.get("bound_ratio")
        else ""
    )
    return (
        f"**Plan {counter}: ok**, {plan.duration:.2f} s in all{ratio}, "
        f"{len(plan.manipulations)} manipulation(s)."
    )


def failure_words(plan: Plan, counter: int, shown_is_last_good: bool) -> list[str]:
    """A failed plan's paragraphs: the headline with the stage, the cause, what it offended
    (drawn red) when known, and which plan is drawn dimmed."""
    f = plan.failure
    assert f is not None  # a plan that is not ok carries its failure
    out = [
        f"**Plan {counter}: FAILED** at stage **{f.stage}** ({stage_words(f.stage)}).",
        f"Cause: {f.reason}",
    ]
    where = []
    if f.obstacle:
        where.append(f"obstacle **{f.obstacle}** (red)")
    if f.task is not None:
        where.append(f"task **task-{f.task}** (red ring)")
    if f.point is not None:
        where.append("point [" + ", ".join(f"{float(x):.2f}" for x in f.point) + "] (red ball)")
    if where:
        out.append("Offending: " + "; ".join(where) + ".")
    out.append(DIMMED_LAST_GOOD if shown_is_last_good else DIMMED_FAILED)
    return out


def timings_words(t: dict[str, float]) -> str:
    """The time of each stage [ms], in the pipeline's order (``STAGES``), then any other timing,
    then the total."""
    keys = [k for k in STAGES if k in t] + [k for k in t if k not in STAGES and k != "total"]
    rows = " · ".join(f"{k} {t[k]:.1f}" for k in keys)
    return f"**Timings [ms]:** {rows}" + (f" · **total {t['total']:.1f}**" if "total" in t else "")


def collision_loop_words(plan: Plan) -> str:
    """Each manipulation's collision loop: its iterations, whether it ended collision-free and
    the obstacles it fought."""
    parts = []
    for m in plan.manipulations:
        free = {True: "collision-free", False: "still colliding", None: "not checked"}[
            m.collision_free
        ]
        s = f"task-{m.index} ({m.kind}): {m.collision_iterations} iteration(s), {free}"
        if m.colliding_obstacles:
            s += f", fought {', '.join(m.colliding_obstacles)}"
        parts.append(s)
    return "**Collision loop:** " + "; ".join(parts)


def verifier_words(plan: Plan) -> list[str]:
    """The verifier's verdict, the checks it passed (by name) and those it failed (a line each,
    with their figures), then the minimum clearance by phase; or that it did not run."""
    v = plan.verification
    if v is None:
        return ["**Verifier:** not run" + ("" if plan.ok else " (the plan failed before it)")]
    checks = v.get("checks", {}) if isinstance(v, dict) else {}
    head = "passed" if v.get("ok") else "FAILED"
    good = [k for k, c in checks.items() if (c.get("ok") if isinstance(c, dict) else c)]
    text = f"**Verifier: {head}**" + (
        f" ({len(good)} of {len(checks)} checks passed)" if checks else ""
    )
    rated = {m.name for m in margins(plan)}  # a line each: worst / limit (margin)
    if [k for k in good if k not in rated]:
        text += ": ✓ " + " · ✓ ".join(k for k in good if k not in rated)
    if rated:
        text += "; each check's worst value against its limit:"
    bad = [_fmt_check(k, c) for k, c in checks.items() if k not in good and k not in rated]
    lines = margin_rows(plan) + bad
    if lines:
        text += "\n" + "\n".join(lines)
    clear = clearance_words(v)
    return [text, clear] if clear else [text]


def without_avoidance_words(no_avoidance: Plan) -> str:
    """The plan made without collision avoidance: collision-free, or where it collides (each
    stretch's obstacle, length [m] and start time [s])."""
    frees = [m.collision_free for m in no_avoidance.manipulations]
    hits = [
        f"{st['obstacle']} ({float(st['length_m']):.2f} m at t {float(st['t_start']):.2f} s)"
        for m in no_avoidance.manipulations
        for st in getattr(m, "collision_stretches", ())
    ]
    if frees and all(x is True for x in frees):
        words = "collision-free"
    elif any(x is False for x in frees) or hits:
        words = "collides (grey line, red stretches)" + (": " + ", ".join(hits) if hits else "")
    else:
        words = "drawn in grey"
    return "**Without avoidance:** " + words


def details_markdown(
    plan: Plan | None,
    counter: int,
    *,
    shown_is_last_good: bool = False,
    error: str | None = None,
    refused: str | None = None,
    no_avoidance: Plan | None = None,
) -> str:
    """The status panel in Markdown, its sections joined by a blank line: a refused edit first;
    then the planner's error, or ``Planning...``, or the plan's headline (or failure), timings,
    collision loop and base choice, verifier, the plan without avoidance (``no_avoidance``) and
    a note when the end-effector trajectory is missing."""
    out = [refused_words(refused)] if refused else []
    if error is not None:
        out.append(f"**Planner error** (a bug, please report): `{error}`")
        if shown_is_last_good:
            out.append(DIMMED_LAST_GOOD)
        return "\n\n".join(out)
    if plan is None:
        return "\n\n".join([*out, "Planning..."])
    if plan.ok:
        out.append(headline_words(plan, counter))
    else:
        out += failure_words(plan, counter, shown_is_last_good)
    out.append(timings_words(plan.timings_ms))
    if plan.manipulations:
        out.append(collision_loop_words(plan))
        out.append(
            "**Base choice:** " + "; ".join(base_choice_words(m) for m in plan.manipulations)
        )
    out += verifier_words(plan)
    if no_avoidance is not None:
        out.append(without_avoidance_words(no_avoidance))
    if plan.samples is not None and plan.samples.ee_position is None:
        out.append(NO_EE_YET)
    return "\n\n".join(out)
