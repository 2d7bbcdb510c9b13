"""The studio under load, short (studio.soak; ``python -m studio.soak`` runs the long one): two
browser pages make 50 random edits through the page (drags, typed sizes and yaws, invalid values,
undo and redo, parameters, file opens, obstacles added and removed); every event is handled, no
invalid edit gets in, the server raises nothing, memory stays bounded and both pages end on the
studio's final plan. The soak waits on the studio's counters and the pages' fields, never for a
fixed time."""

from __future__ import annotations

import math

from studio.soak import run_soak
from studio.soak_figures import ErrorsSeen

MEMORY_GROWTH_MB = 500.0
"""Most the server's resident memory may grow over the short soak (a plan is about 1 MB; the
plan cache keeps 64)."""
PEAK_MB = 3000.0


def test_a_short_soak_loses_nothing_raises_nothing_and_converges(browser):
    fig = run_soak(clients=2, edits=50, seed=7, browser=browser)
    report = fig.table() + "\n" + "\n".join(fig.notes) + "\n" + fig.first_exception
    assert fig.edits == 50 and fig.clients == 2, report
    assert {"move", "invalid", "undo", "param", "open"} <= set(fig.by_kind), report
    assert fig.refused >= fig.by_kind["invalid"], "every invalid edit was refused"
    assert fig.lost == 0 and fig.driver_errors == 0, report
    assert fig.invalid_accepted == 0, report
    assert fig.exceptions == 0, report
    assert fig.converged, report
    assert fig.plans_drawn > 1
    assert math.isfinite(fig.child_peak_mb) and 0 < fig.child_peak_mb < PEAK_MB, report
    assert 0 < fig.server_peak_mb < PEAK_MB, report
    assert fig.server_rss_mb[-1] - fig.server_rss_mb[0] < MEMORY_GROWTH_MB, report


def test_the_soak_counts_tracebacks_and_logged_errors_as_server_exceptions(capsys):
    import logging
    import sys
    import traceback

    with ErrorsSeen() as seen:
        try:
            raise KeyError("in a callback")
        except KeyError:
            traceback.print_exc()  # how viser and the studio's threads report what they caught
        logging.getLogger("websockets.server").error("connection handler failed")
        logging.getLogger("studio").warning("a warning is no exception")
        print("plain output", file=sys.stderr)
    assert seen.count == 2
    assert "KeyError: 'in a callback'" in seen.first
    assert sys.stderr is not seen and seen not in logging.getLogger().handlers
