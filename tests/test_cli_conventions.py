"""Command-line conventions (issue 13): ``--version``, ``-v``/``-q`` through ``logging``, progress
on a terminal only, bundled scenes by name, ``-`` for standard output."""

from __future__ import annotations

import contextlib
import io
import json
import logging
import subprocess
from pathlib import Path

import pytest

from planner_core import __version__, bundled
from planner_core.cli import EXIT_INVALID, EXIT_OK, configure_logging, main
from planner_core.progress import Progress

REPO = Path(__file__).resolve().parent.parent
CONSOLE = REPO / ".venv" / "bin" / "aerial-pnp"


@pytest.fixture
def run(capsys):
    """``run(argv)``: the exit code, standard output and standard error of ``main(argv)``."""

    def _main(argv: list[str]) -> tuple[int, str, str]:
        capsys.readouterr()
        rc = main(argv)
        captured = capsys.readouterr()
        return rc, captured.out, captured.err

    return _main


@pytest.fixture(autouse=True)
def _restore_logging():
    yield
    configure_logging()  # the default again for the tests after this one


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


# -------------------------------------------------------------------------- version, bundled scenes


def test_version(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0 and capsys.readouterr().out.strip() == f"aerial-pnp {__version__}"


def test_the_version_is_the_packages():
    from importlib.metadata import version

    assert version("aerial-pnp-studio") == __version__


def test_the_bundled_scenes_are_found_in_the_source_tree():
    assert bundled.bundled_scenes_dir() == (REPO / "scenes").resolve()
    assert (
        bundled.bundled_scene("aerial_transport")
        == bundled.bundled_scene("aerial_transport.json")
        == (REPO / "scenes" / "aerial_transport.json").resolve()
    )
    for name in (
        "nope",
        "",
        "../scenes/aerial_transport",
        "scenes/aerial_transport.json",
        ".autosave",
    ):
        assert bundled.bundled_scene(name) is None


def test_a_file_wins_over_a_bundled_scene_of_the_same_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "yawed_pick.json").write_text("{}", encoding="utf-8")
    assert bundled.resolve_scene("yawed_pick.json") == Path("yawed_pick.json")
    assert bundled.resolve_scene("yawed_pick") == bundled.bundled_scene("yawed_pick")
    assert bundled.resolve_scene("missing.json") == Path("missing.json")


def test_check_a_bundled_scene_by_name_from_another_folder(tmp_path, monkeypatch, run):
    monkeypatch.chdir(tmp_path)
    rc, out, _ = run(["check", "bin_pick"])
    assert rc == EXIT_OK and out.startswith("bin_pick: valid (")
    rc, _, err = run(["check", "no_such_scene"])
    assert rc == EXIT_INVALID and "no_such_scene: cannot read file" in err


# --------------------------------------------------------------------------- logging


def test_verbose_logs_the_steps_and_quiet_only_errors(run):
    scene = str(REPO / "scenes" / "yawed_pick.json")
    rc, out, err = run(["plan", scene, "-v"])
    assert rc == EXIT_OK and f"aerial-pnp: INFO: planning {scene}" in err
    assert "Yawed pick" in out  # the summary is the command's output, not a log
    rc, out, err = run(["-q", "check", scene])
    assert rc == EXIT_OK and err == ""


def test_the_levels(capsys):
    for argv, level in (
        (["check", "x"], logging.WARNING),
        (["-v", "check", "x"], logging.INFO),
        (["check", "x", "-vv"], logging.DEBUG),
        (["check", "x", "-q"], logging.ERROR),
        (["-q", "check", "x", "-v"], logging.ERROR),
    ):
        main(argv)
        assert logging.getLogger("planner_core").level == level, argv
        assert logging.getLogger("studio").level == level, argv
    assert logging.getLogger().level == logging.ERROR  # other libraries: warnings unless -q
    capsys.readouterr()


def test_one_handler_however_often_configured():
    for _ in range(3):
        configure_logging(1)
    from planner_core.cli import _StderrHandler

    assert sum(isinstance(h, _StderrHandler) for h in logging.getLogger().handlers) == 1


def test_the_library_never_configures_logging():
    """Only planner_core/cli.py touches handlers or levels; the other modules only log."""
    words = ("basicConfig", "addHandler", "setLevel", "logging.config")
    offenders = [
        p.name
        for p in (REPO / "planner_core").glob("*.py")
        if p.name != "cli.py" and any(w in p.read_text(encoding="utf-8") for w in words)
    ]
    assert offenders == []


# --------------------------------------------------------------------------- progress


def test_progress_draws_on_a_terminal_and_clears_its_line():
    tty = _Tty()
    with Progress(4, "bench", stream=tty) as bar:
        bar.step("a")
        bar.step("b")
    text = tty.getvalue()
    assert "bench [" in text and "2/4" in text and text.endswith("\r")
    assert "\n" not in text


def test_progress_is_silent_off_a_terminal_and_when_disabled(caplog):
    pipe, tty = io.StringIO(), _Tty()
    with caplog.at_level(logging.INFO, "planner_core"):
        with Progress(2, "demos", stream=pipe) as bar:
            bar.step("x.html")
        with Progress(2, "demos", enabled=False, stream=tty) as bar:
            bar.step("y.html")
    assert pipe.getvalue() == "" and tty.getvalue() == ""
    assert [r.getMessage().split(" (")[0] for r in caplog.records] == [
        "demos: 1/2 x.html",
        "demos: 1/2 y.html",
    ]


def test_bench_shows_progress_on_a_terminal_unless_quiet(monkeypatch):
    scene = str(REPO / "scenes" / "yawed_pick.json")
    for quiet, drawn in ((False, True), (True, False)):
        err = _Tty()
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(["bench", scene, "--runs", "1", "--json"] + (["-q"] if quiet else []))
        assert rc == EXIT_OK
        assert ("bench [" in err.getvalue()) is drawn, err.getvalue()
        assert json.loads(out.getvalue())["scenes"]["yawed_pick"]["runs"] == 1


def test_demos_report_each_file_to_the_bar(monkeypatch, tmp_path):
    from studio import demos

    steps = []
    monkeypatch.setattr(
        demos.recording, "write_recording", lambda p, target: target.write_text("x") or 1
    )
    monkeypatch.setattr(
        demos.browser,
        "check_browser",
        lambda: (_ for _ in ()).throw(demos.browser.BrowserMissing("x")),
    )

    class _P:
        ok, duration, failure, status = True, 1.0, None, "ok"

    monkeypatch.setattr("planner_core.pipeline.plan", lambda scene: _P())
    res = demos.make_demos(tmp_path, step=steps.append)
    assert (
        steps == [f"{Path(n).stem}.html" for n in demos.PAPER_SCENES]
        and res.code == demos.EXIT_INVALID
    )


# --------------------------------------------------------------------------- standard output


def test_console_script_plan_to_stdout_pipes_valid_json(tmp_path):
    r = subprocess.run(
        [str(CONSOLE), "plan", "yawed_pick", "--out", "-", "-q"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert r.returncode == EXIT_OK, r.stderr
    assert json.loads(r.stdout)["status"] == "ok"
    assert not (tmp_path / "-").exists()
