"""The status panel's sections (studio.status): ``details_markdown`` is its sections in order,
each section's words, and the size of the status and soak modules (issue 10: one small function
per section, no studio module over about 400 lines)."""

from __future__ import annotations

import ast
from dataclasses import replace
from pathlib import Path

from studio import status

STUDIO = Path(__file__).resolve().parent.parent / "studio"
SPLIT_MODULES = ("status.py", "soak.py", "soak_edits.py")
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
