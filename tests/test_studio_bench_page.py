"""The page-speed benchmark's figures (``studio.bench_page``): medians, targets and the table.
The browser run itself is a benchmark (``python -m studio.bench --page``), not a test."""

from __future__ import annotations

from studio.bench_page import (
    TARGET_FIRST_LOAD_S,
    TARGET_OPEN_S,
    TARGET_PARAM_REDRAW_MS,
    PageFigures,
    format_page,
)


def _figs(first=(2.0, 2.5, 9.0), opened=0.5, redraw=(100.0, 200.0, 900.0)) -> PageFigures:
    return PageFigures(
        first_load_s=list(first),
        open_s={"a": [opened, opened, 5.0], "b": [0.4, 0.6, 0.5]},
        param_redraw_ms=list(redraw),
        param_plan_ms=[50.0, 60.0, 70.0],
        viewport=(1280, 800),
    )


def test_medians_are_of_the_runs_not_their_means():
    m = _figs().medians()
    assert m["first_load_s"] == 2.5
    assert m["open_a_s"] == 0.5 and m["open_b_s"] == 0.5
    assert m["param_redraw_ms"] == 200.0 and m["param_plan_ms"] == 60.0


def test_each_target_can_fail_on_its_own():
    assert _figs().meets_targets
    assert not _figs(first=(TARGET_FIRST_LOAD_S + 1,) * 3).meets_targets
    assert not _figs(opened=TARGET_OPEN_S + 0.5).meets_targets
    assert not _figs(redraw=(TARGET_PARAM_REDRAW_MS + 1,) * 3).meets_targets


def test_table_names_every_figure_and_the_verdict():
    text = format_page(_figs())
    for words in ("first page load", "open a ", "open b ", "parameter edit", "meets targets"):
        assert words in text
    assert "MISSES targets" in format_page(_figs(first=(99.0,) * 3))
