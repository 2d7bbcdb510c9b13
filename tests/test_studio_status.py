"""The status panel's sections (studio.status): ``details_markdown`` is its sections in order,
each section's words, and the size of the status and soak modules (issue 10: one small function
per section, no studio module over about 400 lines)."""

from __future__ import annotations

import ast
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import pytest

from studio import status, status_bar

STUDIO = Path(__file__).resolve().parent.parent / "studio"
SPLIT_MODULES = ("status.py", "status_bar.py", "soak.py", "soak_edits.py")
MAX_FUNCTION_LINES = 50
MAX_MODULE_LINES = 400


def test_the_panel_of_an_ok_plan_is_its_sections_in_order(ok_plan):
    sections = [
        status.headline_words(ok_plan, 3),
        status.timings_words(ok_plan.timings_ms),
        status.collision_loop_words(ok_plan),
        "**Base choice:** " + "; ".join(status.base_choice_words(m) for m in ok_plan.manipulations),
        *status.verifier_words(ok_plan),
    ]
    assert status.details_markdown(ok_plan, 3) == "\n\n".join(sections)
    assert status.details_markdown(ok_plan, 3, refused="bad") == "\n\n".join(
        [status.refused_words("bad"), *sections]
    )
    assert status.details_markdown(ok_plan, 3, no_avoidance=ok_plan).endswith(
        "\n\n" + status.without_avoidance_words(ok_plan)
    )


def test_the_panel_of_a_failed_plan_starts_with_its_failure(failed_plan):
    md = status.details_markdown(failed_plan, 4)
    assert md.startswith("\n\n".join(status.failure_words(failed_plan, 4, False)))
    assert status.failure_words(failed_plan, 4, True)[-1] == status.DIMMED_LAST_GOOD
    assert status.failure_words(failed_plan, 4, False)[-1] == status.DIMMED_FAILED


def test_the_failure_names_every_offending_object(failed_plan):
    f = replace(failed_plan.failure, obstacle="wall", task=2, point=(1.0, -2.345, 3.0))
    words = status.failure_words(replace(failed_plan, failure=f), 4, False)
    assert words[0] == f"**Plan 4: FAILED** at stage **{f.stage}** ({status.stage_words(f.stage)})."
    assert words[1] == f"Cause: {f.reason}"
    assert words[2] == (
        "Offending: obstacle **wall** (red); task **task-2** (red ring); "
        "point [1.00, -2.35, 3.00] (red ball)."
    )
    none = replace(failed_plan.failure, obstacle=None, task=None, point=None)
    assert not any(
        w.startswith("Offending")
        for w in status.failure_words(replace(failed_plan, failure=none), 4, False)
    )


def test_the_timings_follow_the_pipeline_then_the_rest_then_the_total():
    t = {"zzz": 1.0, "path": 2.25, "total": 9.0, "grid": 0.05}
    assert status.timings_words(t) == (
        "**Timings [ms]:** grid 0.1 · path 2.2 · zzz 1.0 · **total 9.0**"
    )
    assert status.timings_words({"grid": 1.0}) == "**Timings [ms]:** grid 1.0"


def test_the_verifier_section_lists_the_failed_checks_with_their_figures(ok_plan):
    v = {"ok": False, "checks": {"a": {"ok": True}, "b": {"ok": False, "margin": 0.0123456}}}
    text, *rest = status.verifier_words(replace(ok_plan, verification=v))
    assert text == ("**Verifier: FAILED** (1 of 2 checks passed): ✓ a\n- ✗ b (margin 0.01235)")
    assert rest == []
    assert status.verifier_words(replace(ok_plan, verification=None)) == ["**Verifier:** not run"]


def test_the_status_and_soak_modules_stay_small():
    for name in SPLIT_MODULES:
        text = (STUDIO / name).read_text(encoding="utf-8")
        assert len(text.splitlines()) <= MAX_MODULE_LINES, name
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef):
                lines = node.end_lineno - node.lineno + 1
                assert lines <= MAX_FUNCTION_LINES, f"{name}: {node.name} is {lines} lines"


def test_the_soak_keeps_its_entry_points_and_its_edits_cover_every_kind():
    from studio import soak, soak_edits

    assert soak.run_soak and soak.main and issubclass(soak.Soak, soak_edits.Edits)
    for kind in soak.KINDS:
        assert callable(getattr(soak_edits.Edits, f"_{kind}")), kind


# ----------------------------------------------------------------------------- the status bar
def test_numbers_are_rounded_for_people():
    q = status_bar.quantity
    assert q(0.0597814, "m") == "60 mm" and q(-0.012, "m", signed=True) == "-12 mm"
    assert q(1.04, "s", signed=True) == "+1.0 s" and q(-1e-15, "s") == "0.0 s"
    assert q(-0.0004, "m", signed=True) == "0 mm", "no minus sign on a zero"
    assert q(0.2909, "m/s") == "0.29 m/s" and q(3.6019, "deg") == "3.6 deg"
    assert q(0.05821, "tolerances") == "0.058 tolerance" and q(0.0, "problems") == "0 problems"
    assert [status_bar.sig(x) for x in (0.0036, 94.2, 100.0, 1.0, 12345.0)] == [
        "0.0036",
        "94",
        "100",
        "1.0",
        "12000",
    ]
    assert status_bar.percent(4.8e-12) == "0 %" and status_bar.percent(0.3612) == "36 %"


def test_each_check_shows_its_worst_value_against_its_limit(ok_plan):
    by = {m.name: m for m in status_bar.margins(ok_plan)}
    checks = ok_plan.verification["checks"]
    assert set(by) == {k for k, c in checks.items() if c.get("worst") is not None}
    v = by["base_velocity"]
    assert v.limit == ok_plan.params.base_v_max
    assert v.value == pytest.approx(v.limit + checks["base_velocity"]["worst"])
    assert v.margin == -checks["base_velocity"]["worst"] and v.ratio == v.margin / v.limit
    limit, slack = f"{ok_plan.params.base_v_max:.2f}", status_bar.quantity(v.margin, "m/s")
    assert status_bar.margin_words(v) == (
        f"base_velocity: {v.value:.2f} / {limit} m/s (margin {slack}, "
        f"{status_bar.percent(v.ratio)})"
    )
    c = by["collision"]
    assert c.value == checks["collision"]["worst"] and c.limit == 0.0
    assert status_bar.margin_words(c) == f"collision: {c.value * 1e3:.0f} mm clearance (limit 0 mm)"
    d = by["base_derivatives"]  # counted in tolerances: error / tolerance - 1
    assert d.limit == 1.0 and d.ratio == -checks["base_derivatives"]["worst"]
    assert status_bar.margin_words(by["tasks"]) == "tasks: 0 problems"
    assert status_bar.margin_words(by["base_in_corridor"]).startswith("base_in_corridor: margin ")
    rows = status_bar.margin_rows(ok_plan)
    assert len(rows) == len(by) and all(r.startswith("- ✓ ") for r in rows)
    text = status.verifier_words(ok_plan)[0]
    assert "\n".join(rows) in text, "the details list every check with its margin"


def test_the_bar_names_the_failed_check_else_the_tightest(ok_plan):
    tight = status_bar.tightest(ok_plan)
    rated = [m for m in status_bar.margins(ok_plan) if m.ratio is not None]
    assert tight is not None and tight.ratio == min(m.ratio for m in rated)
    checks = dict(ok_plan.verification["checks"])
    checks["collision"] = {"ok": False, "worst": -0.012, "at_t": 3.0, "detail": "hit"}
    bad = replace(ok_plan, verification={**ok_plan.verification, "ok": False, "checks": checks})
    t = status_bar.tightest(bad)
    assert t is not None and t.name == "collision" and not t.ok
    assert "failed: collision: -12 mm clearance (limit 0 mm)" in status_bar.bar_items(bad)


def test_the_bar_shows_verdict_flight_clearance_and_planning_time(ok_plan, failed_plan):
    items = status_bar.bar_items(ok_plan)
    c = ok_plan.verification["min_clearance_m"]
    assert items[:3] == ["ok", f"flight {ok_plan.duration:.1f} s", f"clearance {c * 1e3:.0f} mm"]
    assert items[-1] == f"planned in {ok_plan.timings_ms['total']:.0f} ms"
    assert status_bar.bar_items(failed_plan)[0] == f"FAILED at {failed_plan.failure.stage}"
    assert status_bar.bar_items(None) == ["planning..."]
    assert status_bar.bar_items(ok_plan, error="boom") == ["FAILED: planner error"]
    html = status_bar.bar_html(ok_plan, 7, None, refused="a <b> box")
    assert f'id="{status_bar.BAR_ID}"' in html and 'data-plan="7"' in html
    assert f'data-flight="{ok_plan.duration:.1f}"' in html and 'data-ok="1"' in html
    assert "position:sticky;top:0" in html and "overflow:clip" in html
    assert "edit refused: a &lt;b&gt; box" in html, "the reason is escaped"


def test_the_change_line_says_plus_or_minus_against_the_previous_plan(ok_plan):
    v = ok_plan.verification
    slower = SimpleNamespace(
        ok=True,
        samples=ok_plan.samples,
        base=ok_plan.base,
        duration=ok_plan.duration + 1.26,
        verification={**v, "min_clearance_m": 0.05},
    )
    dc = (0.05 - v["min_clearance_m"]) * 1e3
    assert status_bar.change_words(slower, ok_plan) == (
        f"vs previous: flight +1.3 s, clearance {dc:+.0f} mm"
    )
    assert status_bar.change_words(ok_plan, slower).startswith("vs previous: flight -1.3 s")
    assert status_bar.change_words(ok_plan, None) == "vs previous: none yet"
    assert status_bar.change_words(ok_plan, ok_plan) == "vs previous: none yet"
    none = replace(ok_plan, verification={**v, "min_clearance_m": None})
    assert status_bar.change_words(none, ok_plan).endswith("clearance -")
    assert "change" not in status_bar.change_words(None, ok_plan)
