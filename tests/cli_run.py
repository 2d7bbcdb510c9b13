"""Run the command line in-process for the tests: ``run_cli(argv) -> (exit code, stdout,
stderr)``."""

from __future__ import annotations

import contextlib
import io

from planner_core.cli import main


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(argv)
    return rc, out.getvalue(), err.getvalue()
