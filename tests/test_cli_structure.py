"""Tests of the pieces ``cli.build_parser`` is made of: one function per subcommand, listed in
order, each with the verbosity flags; the suite's typed options; the summary's lines."""

from __future__ import annotations

import argparse
import ast
import inspect

import pytest

from planner_core import cli
from planner_core.plan import Verification

COMMANDS = "workspace schema check plan bench export verify suite reproduce".split()


def _sub(p: argparse.ArgumentParser) -> argparse._SubParsersAction[argparse.ArgumentParser]:
    return next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))


def test_the_parser_lists_the_commands_in_order_after_the_extra_ones():
    assert list(_sub(cli.build_parser()).choices) == COMMANDS

    def extra(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
        sub.add_parser("first")

    assert list(_sub(cli.build_parser(extra)).choices) == ["first", *COMMANDS]


@pytest.mark.parametrize("command", COMMANDS)
def test_each_command_has_its_own_parser_function_and_the_verbosity_flags(command):
    sub = argparse.ArgumentParser().add_subparsers()
    getattr(cli, f"_{command}_parser")(sub)
    assert list(sub.choices) == [command]
    flags = {s for a in cli.build_parser()._actions for s in a.option_strings}
    assert {"-v", "-q"} <= flags
    parser = _sub(cli.build_parser()).choices[command]
    (verbose,) = [a for a in parser._actions if "-v" in a.option_strings]
    assert verbose.default is argparse.SUPPRESS  # never overrides ``aerial-pnp -v <command>``


def test_typed_checks_the_kind_and_the_range():
    parse = cli._typed(int, 1, 4)
    assert parse("3") == 3
    for text, words in (("x", "'x' is not an integer"), ("5", "5 is not within 1 to 4")):
        with pytest.raises(argparse.ArgumentTypeError, match=words):
            parse(text)
    with pytest.raises(argparse.ArgumentTypeError, match="is not a number"):
        cli._typed(float)("one")
    with pytest.raises(argparse.ArgumentTypeError, match="nan is not within None to None"):
        cli._typed(float)("nan")


def test_suite_errors_are_one_line(capsys):
    p = argparse.ArgumentParser(prog="x")
    p.add_argument("--a", required=True)
    cli._one_line_errors(p)
    with pytest.raises(SystemExit) as e:
        p.parse_args(["--a", "1", "--b"])
    assert e.value.code == cli.EXIT_INVALID
    assert capsys.readouterr().err == (
        "aerial-pnp: suite: unrecognized arguments: --b (see aerial-pnp suite --help)\n"
    )


def test_the_verifier_line():
    v = Verification(
        {
            "ok": False,
            "checks": {"collision": {"ok": False}, "limits": {"ok": True}},
            "min_clearance_m": 0.1234,
            "min_clearance_by_phase": {"near_task": 0.1234, "flight": None},
        }
    )
    assert (
        cli._verifier_line(v)
        == "  verifier: FAILED collision; min clearance 0.123 m (near task 0.123 m)"
    )
    v = Verification({"ok": True, "checks": {}, "min_clearance_m": None})
    assert cli._verifier_line(v) == "  verifier: all checks pass; no obstacles"


def test_no_function_of_cli_py_is_over_50_lines():
    tree = ast.parse(inspect.getsource(cli))
    long = [
        (f.name, f.end_lineno - f.lineno + 1)
        for f in ast.walk(tree)
        if isinstance(f, ast.FunctionDef) and f.end_lineno - f.lineno + 1 > 50
    ]
    assert long == []
