"""Output files (planner_core.output and the ``--out`` / ``--csv`` of the command line).

Every refused path is refused *before* planning (the tests give a scene that would take seconds
to plan, or one that cannot be read at all, and check that nothing else happened), with exit 2
and one line naming the option, the path and the problem. Writes are atomic, go through
symlinks, get the usual permissions and leave no temporary file on any exit path, SIGTERM
included; a refused or failed run replaces an older plan at ``--out``.
"""

from __future__ import annotations

import json
import os
import signal
import stat
import subprocess
import time
from pathlib import Path

import pytest
from cli_run import run_cli

from planner_core.cli import EXIT_FAILED, EXIT_INVALID, EXIT_OK
from planner_core.errors import OutputError
from planner_core.output import (
    STALE_TEMPORARY_S,
    TERMINATED_EXIT,
    Terminated,
    atomic_write_text,
    check_output_path,
    sweep_stale_temporaries,
    terminate_cleanly,
)

REPO = Path(__file__).resolve().parent.parent
RETRIEVAL = REPO / "scenes" / "aerial_retrieval.json"
PYTHON = REPO / ".venv" / "bin" / "python"


_run = run_cli


def _scene(tmp_path: Path, name: str = "scene.json") -> Path:
    p = tmp_path / name
    p.write_text(RETRIEVAL.read_text(encoding="utf-8"), encoding="utf-8")
    return p


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def _empty_room(tmp_path: Path) -> Path:
    """A scene without obstacles: plans in well under a second."""
    d = {
        "bounds": {"min": [-3, -3, 0], "max": [3, 3, 3]},
        "start": [-2, 0, 1.5],
        "tasks": [{"kind": "pick", "position": [2, 0, 1.0]}],
    }
    p = tmp_path / "empty-room.json"
    p.write_text(json.dumps(d), encoding="utf-8")
    return p


# -------------------------------------------------------------------------- refused before planning


def _refused(tmp_path, out: str, *words: str, scene: Path | None = None):
    import planner_core.pipeline as pipeline
    import planner_core.scene as scene_mod

    scene = scene or _scene(tmp_path)
    before = scene.read_bytes()
    mp = pytest.MonkeyPatch()
    calls = []
    mp.setattr(pipeline, "plan", lambda *a, **k: calls.append("plan"))
    mp.setattr(scene_mod, "load_scene", lambda *a, **k: calls.append("load"))
    try:
        rc, stdout, stderr = _run(["plan", str(scene), "--out", out])
    finally:
        mp.undo()
    assert calls == []  # refused before reading the scene, let alone planning it
    assert rc == EXIT_INVALID, (stdout, stderr)
    assert stdout == ""
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("aerial-pnp: --out "), lines[0]
    for w in words:
        assert w in lines[0], lines[0]
    assert scene.read_bytes() == before
    return lines[0]


def test_out_that_is_a_folder_is_refused(tmp_path):
    (tmp_path / "plans").mkdir()
    _refused(tmp_path, str(tmp_path / "plans"), str(tmp_path / "plans"), "is a folder")
    _refused(tmp_path, str(tmp_path / "plans") + "/", "is a folder")


def test_out_under_a_missing_folder_is_refused(tmp_path):
    _refused(tmp_path, str(tmp_path / "nowhere" / "p.json"), "nowhere", "does not exist")
    assert not (tmp_path / "nowhere").exists()


def test_out_under_a_regular_file_is_refused(tmp_path):
    (tmp_path / "afile").write_text("x", encoding="utf-8")
    _refused(tmp_path, str(tmp_path / "afile" / "p.json"), "afile", "is a file, not a folder")
    _refused(
        tmp_path, str(tmp_path / "afile" / "deeper" / "p.json"), "afile", "is a file, not a folder"
    )


def test_empty_out_is_refused(tmp_path):
    _refused(tmp_path, "", "--out '': the path is empty")


def test_out_in_a_folder_that_cannot_be_written_is_refused(tmp_path):
    # /proc takes no new files, for root too (a chmod'ed folder does not stop root).
    _refused(tmp_path, "/proc/plan.json", "/proc", "cannot write in the folder")
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        try:
            _refused(
                tmp_path, str(ro / "p.json"), "cannot write in the folder", "Permission denied"
            )
        finally:
            ro.chmod(0o755)


def test_out_that_is_a_device_is_refused(tmp_path):
    _refused(tmp_path, "/dev/null", "not a regular file")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    _refused(tmp_path, str(fifo), "not a regular file")


@pytest.mark.parametrize("spelling", ["same", "dotted", "relative", "symlink", "hardlink"])
def test_out_that_is_the_input_scene_is_refused(spelling, tmp_path, monkeypatch):
    scene = _scene(tmp_path)
    (tmp_path / "sub").mkdir()
    out = {
        "same": str(scene),
        "dotted": str(tmp_path / "sub" / ".." / "." / "scene.json"),
        "relative": "scene.json",
        "symlink": str(tmp_path / "link.json"),
        "hardlink": str(tmp_path / "hard.json"),
    }
    if spelling == "symlink":
        (tmp_path / "link.json").symlink_to(scene)
    if spelling == "hardlink":
        os.link(scene, tmp_path / "hard.json")
    monkeypatch.chdir(tmp_path)
    _refused(tmp_path, out[spelling], "is the input file", "would replace the input", scene=scene)


def test_export_csv_onto_its_plan_file_is_refused(tmp_path):
    plan = tmp_path / "p.json"
    plan.write_text('{"format": "aerial-pnp/plan@1"}', encoding="utf-8")
    rc, _, stderr = _run(["export", str(plan), "--csv", str(plan)])
    assert rc == EXIT_INVALID
    assert (
        stderr.strip()
        == f"aerial-pnp: --csv {plan}: is the input file {plan}; writing it would replace the input"
    )
    assert plan.read_text(encoding="utf-8") == '{"format": "aerial-pnp/plan@1"}'


@pytest.mark.parametrize(
    "out,words",
    [("", "the path is empty"), ("DIR", "is a folder"), ("DIR/none/x.csv", "does not exist")],
)
def test_export_csv_paths_are_refused(out, words, tmp_path):
    rc, _, stderr = _run(["export", str(RETRIEVAL), "--csv", out.replace("DIR", str(tmp_path))])
    assert rc == EXIT_INVALID
    assert (
        stderr.startswith("aerial-pnp: --csv ")
        and words in stderr
        and len(stderr.strip().splitlines()) == 1
    )


def test_check_output_path_raises_output_error(tmp_path):
    with pytest.raises(OutputError) as e:
        check_output_path("--out", str(tmp_path))
    assert (e.value.option, e.value.path) == ("--out", str(tmp_path))
    assert check_output_path("--out", "-") == "-"
    assert check_output_path("--out", str(tmp_path / "new.json")) == str(tmp_path / "new.json")
    assert list(tmp_path.iterdir()) == []  # the probe of the folder leaves nothing


# --------------------------------------------------------------------------- what is written


def test_out_dash_writes_the_plan_to_stdout_and_the_summary_to_stderr(tmp_path):
    scene = _empty_room(tmp_path)
    rc, stdout, stderr = _run(["plan", str(scene), "--out", "-"])
    assert rc == EXIT_OK
    d = json.loads(stdout)
    assert (d["format"], d["status"]) == ("aerial-pnp/plan@1", "ok")
    assert ": OK" in stderr and "plan written" not in stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty-room.json"]


def test_export_csv_dash_writes_the_table_to_stdout(tmp_path):
    scene = _empty_room(tmp_path)
    plan = tmp_path / "p.json"
    assert _run(["plan", str(scene), "--out", str(plan)])[0] == EXIT_OK
    rc, stdout, stderr = _run(["export", str(plan), "--csv", "-"])
    assert rc == EXIT_OK
    assert stdout.startswith("# aerial-pnp plan table") and "rows at 100 Hz" in stderr
    assert stdout.splitlines()[2].startswith("t,px,py,pz,")


def test_a_refused_scene_replaces_an_older_plan(tmp_path):
    scene = _empty_room(tmp_path)
    out = tmp_path / "p.json"
    assert _run(["plan", str(scene), "--out", str(out)])[0] == EXIT_OK
    assert json.loads(out.read_text(encoding="utf-8"))["status"] == "ok"
    scene.write_text('{"bounds": 1}', encoding="utf-8")
    rc, _, stderr = _run(["plan", str(scene), "--out", str(out)])
    assert rc == EXIT_INVALID and "bounds" in stderr
    d = json.loads(out.read_text(encoding="utf-8"))
    assert d["status"] == "failed" and d["failure"]["stage"] == "scene" and d["samples"] is None
    assert d["failure"]["details"]["field"] == "bounds"


def test_a_failed_plan_replaces_an_older_plan(tmp_path):
    scene = _empty_room(tmp_path)
    out = tmp_path / "p.json"
    assert _run(["plan", str(scene), "--out", str(out)])[0] == EXIT_OK
    d = json.loads(scene.read_text(encoding="utf-8"))
    d["obstacles"] = [{"name": "cover", "center": [2, 0, 1.0], "size": [0.3, 0.3, 0.3]}]
    scene.write_text(json.dumps(d), encoding="utf-8")
    rc, _, _ = _run(["plan", str(scene), "--out", str(out)])
    assert rc == EXIT_FAILED
    assert json.loads(out.read_text(encoding="utf-8"))["status"] == "failed"


def test_a_symlink_at_out_is_written_through(tmp_path):
    scene = _empty_room(tmp_path)
    (tmp_path / "store").mkdir()
    target = tmp_path / "store" / "current.json"
    target.write_text("old\n", encoding="utf-8")
    link = tmp_path / "latest.json"
    link.symlink_to(target)
    assert _run(["plan", str(scene), "--out", str(link)])[0] == EXIT_OK
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert json.loads(target.read_text(encoding="utf-8"))["status"] == "ok"
    assert _temporaries(tmp_path) == [] and _temporaries(tmp_path / "store") == []


def test_a_dangling_symlink_creates_its_target(tmp_path):
    target = tmp_path / "t.txt"
    link = tmp_path / "l.txt"
    link.symlink_to(target)
    atomic_write_text(link, "hello\n")
    assert link.is_symlink() and target.read_text(encoding="utf-8") == "hello\n"


def test_new_files_respect_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.json", "{}\n")
        os.umask(0o077)
        atomic_write_text(tmp_path / "b.json", "{}\n")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o644  # not mkstemp's 0600
    assert stat.S_IMODE((tmp_path / "b.json").stat().st_mode) == 0o600


def test_a_replaced_file_keeps_its_mode(tmp_path):
    p = tmp_path / "scene.json"
    p.write_text("{}\n", encoding="utf-8")
    p.chmod(0o640)
    atomic_write_text(p, '{"a": 1}\n')
    assert stat.S_IMODE(p.stat().st_mode) == 0o640 and p.read_text(encoding="utf-8") == '{"a": 1}\n'


def test_cli_plan_file_has_the_usual_permissions(tmp_path):
    scene = _empty_room(tmp_path)
    old = os.umask(0o022)
    try:
        assert _run(["plan", str(scene), "--out", str(tmp_path / "p.json")])[0] == EXIT_OK
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "p.json").stat().st_mode) == 0o644


def test_csv_and_scene_files_have_the_usual_permissions(tmp_path):
    """Every file the command line and the studio write, not just plans: 0644 under umask 022,
    0640 under 027 (the umask decides, never the temporary file's 0600)."""
    from planner_core.scene import load_scene, save_scene

    scene = _empty_room(tmp_path)
    assert _run(["plan", str(scene), "--out", str(tmp_path / "p.json")])[0] == EXIT_OK
    old = os.umask(0o022)
    try:
        assert (
            _run(["export", str(tmp_path / "p.json"), "--csv", str(tmp_path / "p.csv")])[0]
            == EXIT_OK
        )
        save_scene(load_scene(scene), tmp_path / "saved.json")
        os.umask(0o027)
        assert (
            _run(["export", str(tmp_path / "p.json"), "--csv", str(tmp_path / "q.csv")])[0]
            == EXIT_OK
        )
    finally:
        os.umask(old)
    modes = {
        n: stat.S_IMODE((tmp_path / n).stat().st_mode) for n in ("p.csv", "saved.json", "q.csv")
    }
    assert modes == {"p.csv": 0o644, "saved.json": 0o644, "q.csv": 0o640}


# --------------------------------------------------------------------------- temporary files


def _stale(folder: Path, name: str, age: float) -> Path:
    p = folder / name
    p.write_text("half a plan", encoding="utf-8")
    t = time.time() - age
    os.utime(p, (t, t))
    return p


def test_stale_temporaries_of_the_target_are_swept(tmp_path):
    old_ours = _stale(tmp_path, ".p.json.a1b2c3d4.tmp", STALE_TEMPORARY_S + 5)
    old_mkstemp = _stale(tmp_path, ".p.json.k_9xq2zt.tmp", STALE_TEMPORARY_S + 5)
    fresh = _stale(tmp_path, ".p.json.0f0f0f0f.tmp", 1.0)  # another writer, now
    other_target = _stale(tmp_path, ".q.json.a1b2c3d4.tmp", STALE_TEMPORARY_S + 5)
    not_ours = _stale(tmp_path, ".p.json.backup.tmp", STALE_TEMPORARY_S + 5)
    atomic_write_text(tmp_path / "p.json", "{}\n")
    assert not old_ours.exists() and not old_mkstemp.exists()
    assert fresh.exists() and other_target.exists() and not_ours.exists()
    assert sweep_stale_temporaries(tmp_path / "q.json") == 1


def test_cli_run_sweeps_what_a_sigkill_left(tmp_path):
    scene = _empty_room(tmp_path)
    left = _stale(tmp_path, ".p.json.deadbeef.tmp", STALE_TEMPORARY_S + 5)
    rc, _, _ = _run(["plan", str(scene), "--out", str(tmp_path / "p.json")])
    assert rc == EXIT_OK and not left.exists() and _temporaries(tmp_path) == []


def test_sigterm_during_the_write_removes_the_temporary_file(tmp_path, monkeypatch):
    p = tmp_path / "p.json"
    p.write_text("old\n", encoding="utf-8")
    real_fsync = os.fsync

    def terminated_here(fd):  # SIGTERM arrives while the temporary file is half made
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.1)
        real_fsync(fd)

    monkeypatch.setattr(os, "fsync", terminated_here)
    with pytest.raises(Terminated):
        atomic_write_text(p, "new\n")
    assert p.read_text(encoding="utf-8") == "old\n"
    assert _temporaries(tmp_path) == []
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # the handler lasted the write only


def test_terminate_cleanly_keeps_an_applications_own_handler():
    seen = []
    old = signal.signal(signal.SIGTERM, lambda s, f: seen.append(s))
    try:
        with terminate_cleanly():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)
        assert seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, old)


_SLOW_WRITE = """
import os, sys, time
real = os.fsync
def slow(fd):
    open(sys.argv[3], "w").close()  # the temporary file is there: tell the test
    time.sleep(30)
    real(fd)
os.fsync = slow
from planner_core.cli import main
sys.exit(main(["plan", sys.argv[1], "--out", sys.argv[2]]))
"""


def _terminate_when_ready(tmp_path, script: str, midway=None) -> tuple[int, str, str, Path]:
    """Run ``script`` (a slowed-down ``aerial-pnp plan`` over an old plan file), SIGTERM it once it
    touches its ready file (after ``midway()``, checked at that moment), return code, stdout,
    stderr and the ``--out`` path."""
    scene = _empty_room(tmp_path)
    out = tmp_path / "p.json"
    out.write_text('{"status": "ok", "old": true}\n', encoding="utf-8")
    ready = tmp_path / "ready"
    proc = subprocess.Popen(
        [str(PYTHON), "-c", script, str(scene), str(out), str(ready)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=REPO,
    )
    try:
        deadline = time.time() + 120
        while not ready.exists() and time.time() < deadline and proc.poll() is None:
            time.sleep(0.05)  # polling for the condition (the ready file), not a fixed wait
        assert ready.exists(), proc.communicate(timeout=10)
        if midway is not None:
            midway()
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    return proc.returncode, stdout, stderr, out


def test_sigterm_of_the_command_line_leaves_no_temporary_file(tmp_path):
    def one_temporary():
        assert len(_temporaries(tmp_path)) == 1  # mid-write

    rc, _, stderr, out = _terminate_when_ready(tmp_path, _SLOW_WRITE, one_temporary)
    assert rc == TERMINATED_EXIT, stderr
    assert stderr.strip() == "aerial-pnp: terminated" and "Traceback" not in stderr
    assert _temporaries(tmp_path) == []
    assert json.loads(out.read_text(encoding="utf-8")) == {
        "status": "ok",
        "old": True,
    }  # intact, whole


_SLOW_PLAN = """
import sys, time
import planner_core.pipeline as pipeline
real = pipeline.plan
def slow(*a, **k):
    open(sys.argv[3], "w").close()  # planning has begun: tell the test
    time.sleep(30)
    return real(*a, **k)
pipeline.plan = slow
from planner_core.cli import main
sys.exit(main(["plan", sys.argv[1], "--out", sys.argv[2]]))
"""


def test_sigterm_while_planning_exits_143_and_leaves_the_old_plan(tmp_path):
    rc, stdout, stderr, out = _terminate_when_ready(tmp_path, _SLOW_PLAN)
    assert rc == TERMINATED_EXIT, stderr
    assert stderr.strip() == "aerial-pnp: terminated" and stdout == ""
    assert _temporaries(tmp_path) == []
    assert json.loads(out.read_text(encoding="utf-8")) == {"status": "ok", "old": True}


def test_write_failure_after_planning_exits_2_with_one_line(tmp_path, monkeypatch):
    scene = _empty_room(tmp_path)

    def full(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    rc, _, stderr = _run(["plan", str(scene), "--out", str(tmp_path / "p.json")])
    assert rc == EXIT_INVALID
    assert (
        stderr.strip()
        == f"aerial-pnp: --out {tmp_path / 'p.json'}: cannot be written: No space left on device"
    )
    assert _temporaries(tmp_path) == []
