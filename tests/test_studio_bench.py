"""The edit-loop benchmark's verdict (``studio.bench``): issue 12's targets, each of them binding.
The run itself is a benchmark (``python -m studio.bench``), not a test."""

from __future__ import annotations

from dataclasses import replace

from studio.bench import SceneFigures, format_table

MEETS = SceneFigures(
    scene="aerial_transport",
    target="block-1",
    plans_ok=True,
    single_p50_ms=40.0,
    single_p95_ms=90.0,
    drag_p50_ms=60.0,
    drag_p95_ms=95.0,
    drag_rate_hz=21.0,
    drag_end_ms=80.0,
    plan_p50_ms=30.0,
    draw_p50_ms=20.0,
    with_browser=True,
)


def test_each_target_decides_the_verdict():
    assert MEETS.meets_targets
    for field, worse in (
        ("single_p95_ms", 101.0),
        ("drag_p95_ms", 101.0),
        ("drag_rate_hz", 19.0),
        ("drag_end_ms", 101.0),
    ):
        assert not replace(MEETS, **{field: worse}).meets_targets, field


def test_the_table_states_the_targets_and_the_release_figure():
    text = format_table([MEETS, replace(MEETS, drag_end_ms=250.0)])
    assert "p95 <= 100 ms, >= 20 replans/s, release -> final plan <= 100 ms" in text
    rows = text.splitlines()[2:]
    assert "meets targets" in rows[0] and "80.0" in rows[0]
    assert "MISSES targets" in rows[1] and "250.0" in rows[1]
