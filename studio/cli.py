"""The ``aerial-pnp`` console script: the planning commands of ``planner_core.cli`` plus the studio's."""

from __future__ import annotations

import sys

from planner_core import cli as core_cli


def _register(sub) -> None:
    try:
        from . import commands
    except ImportError:  # the studio's commands are added as they are built
        return
    commands.register(sub)


def main(argv: list[str] | None = None) -> int:
    return core_cli.main(argv, extra=_register)


if __name__ == "__main__":
    sys.exit(main())
