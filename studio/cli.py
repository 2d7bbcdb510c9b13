"""The ``aerial-pnp`` console script: the planning commands of ``planner_core.cli`` plus the
studio's."""

from __future__ import annotations

import sys

from planner_core import cli as core_cli


def _register(sub) -> None:
    from . import commands  # a broken import must fail loudly, not drop the studio's subcommands

    commands.register(sub)


def main(argv: list[str] | None = None) -> int:
    return core_cli.main(argv, extra=_register)


if __name__ == "__main__":
    sys.exit(main())
