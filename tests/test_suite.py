"""``aerial-pnp suite`` (planner_core/suite.py, suite_journal.py, suite_summary.py,
suite_report.py): the records and the summary, the report, resuming after a kill, refusing
corrupted or foreign files, the Dask paths (a real 2-worker local cluster, an existing cluster),
parameter sweeps and bad options. Tiny rooms and at most two tasks keep it quick."""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planner_core.cli import EXIT_INVALID, EXIT_OK, main
from planner_core.output import TERMINATED_EXIT

SEED = "11"
SMALL = ["--room", "4.5", "--max-tasks", "2"]
REPO = Path(__file__).resolve().parent.parent


def suite(argv: list[str], capsys, quiet: bool = True) -> tuple[int, str, str]:
    """Exit code, standard output and standard error of ``aerial-pnp [-q] suite ARGV`` in this
    process."""
    from planner_core.cli import configure_logging

    capsys.readouterr()
    try:
        rc = main((["-q"] if quiet else []) + ["suite", *argv])
    except SystemExit as e:  # argparse's errors
        rc = e.code
    finally:
        configure_logging()  # the default again for the tests after this one
    out = capsys.readouterr()
    return rc, out.out, out.err


def results(folder: Path) -> dict:
    return json.loads((folder / "results.json").read_text(encoding="utf-8"))


def strip(records: list[dict]) -> list[dict]:
    """Records without their timing (wall-clock times, worker, run): what must not depend on where
    they ran."""
    return [{k: v for k, v in r.items() if k != "timing"} for r in records]


def journal_lines(folder: Path) -> list[str]:
    return (folder / "journal.jsonl").read_text(encoding="utf-8").splitlines()


@pytest.fixture(scope="module")
def serial(tmp_path_factory, simple_scene_path) -> Path:
    """A serial suite: 3 generated scenes and one scene file, full planner and no avoidance."""
    import contextlib
    import io

    out = tmp_path_factory.mktemp("serial") / "suite"
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(
            [
                "-q",
                "suite",
                "--n",
                "3",
                "--seed",
                SEED,
                "--out",
                str(out),
                *SMALL,
                "--ablate",
                "avoidance",
                str(simple_scene_path),
            ]
        )
    assert rc == EXIT_OK, err.getvalue()
    return out


def copy_of(folder: Path, tmp_path: Path) -> Path:
    dst = tmp_path / "copy"
    shutil.copytree(folder, dst)
    return dst


def args_of(folder: Path, simple_scene_path) -> list[str]:
    return [
        "--n",
        "3",
        "--seed",
        SEED,
        "--out",
        str(folder),
        *SMALL,
        "--ablate",
        "avoidance",
        str(simple_scene_path),
    ]


# ------------------------------------------------------------------------- records, summary, report
def test_a_small_suite_writes_its_records_summary_and_report(serial):
    data = results(serial)
    recs = data["records"]
    assert data["format"] == "aerial-pnp/suite-results@1"
    assert [(r["scene"], r["configuration"]) for r in recs] == [
        (s, c)
        for s in ("gen-00000", "gen-00001", "gen-00002", "file-simple")
        for c in ("full", "no-avoidance")
    ]
    for r in recs:
        assert (serial / r["file"]).is_file()
        assert r["status"] in ("ok", "failed") and (r["failure"] is None) == (r["status"] == "ok")
        assert r["timing"]["planning_ms"] > 0 and "verify" in r["timing"]["stages_ms"]
        if r["status"] == "ok":
            assert (
                r["verified"]
                and r["flight_s"] > 0
                and r["bound_ratio"] >= 1.0
                and r["min_clearance_m"] >= 0
            )
    full = [r for r in recs if r["configuration"] == "full"]
    assert all(r["status"] == "ok" for r in full), [r["failure"] for r in full]
    assert sum(r["collision_iterations"] for r in full) > 0
    # no avoidance: one EE QP, no loop; where the arm would hit something it fails at "collision"
    for r in recs:
        if r["configuration"] == "no-avoidance" and r["failure"]:
            assert r["failure"]["stage"] in ("collision", "verify") and r["colliding_tasks"] + len(
                r["failed_checks"]
            )
    s = data["summary"]["configurations"]
    assert set(s) == {"full", "no-avoidance"}
    f = s["full"]
    times = [r["timing"]["planning_ms"] for r in full]
    assert f["records"] == 4 and f["ok"] == 4 and f["success_rate"] == 1.0
    assert f["planning_ms"]["p50"] == pytest.approx(np.percentile(times, 50), abs=1e-3)
    assert f["planning_ms"]["p95"] == pytest.approx(np.percentile(times, 95), abs=1e-3)
    assert f["planning_ms"]["max"] == pytest.approx(max(times), abs=1e-3)
    assert f["bound_ratio"]["p50"] == pytest.approx(
        np.median([r["bound_ratio"] for r in full]), abs=1e-6
    )
    assert f["min_clearance_m"]["min"] == pytest.approx(
        min(r["min_clearance_m"] for r in full), abs=1e-6
    )
    na = s["no-avoidance"]
    assert sum(na["failures_by_stage"].values()) == na["records"] - na["ok"]
    assert sum(na["failures_by_cause"].values()) == na["records"] - na["ok"]
    assert data["summary"]["against_full"]["no-avoidance"]["scenes"] == 4
    assert data["identity"]["seed"] == int(SEED) and data["machine"]["cpus"] >= 1
    # the scenes are ordinary scene files
    from planner_core.scene import load_scene

    assert (
        len(list((serial / "scenes").glob("*.json"))) == 3
    )  # the scene file given is linked, not copied
    assert recs[-1]["file"] == str(Path(recs[-1]["source"]).resolve())
    load_scene(serial / "scenes" / "gen-00002.json")
    # the journal: its header and one line per record
    assert len(journal_lines(serial)) == 1 + len(recs)


def test_the_report_is_self_contained(serial):
    page = (serial / "report.html").read_text(encoding="utf-8")
    assert page.startswith("<!doctype html>") and page.count("<svg") >= 5
    assert "<script" not in page and "<link" not in page and "src=" not in page
    assert "http://" not in page.replace('xmlns="http://www.w3.org/2000/svg"', "")
    assert "https://" not in page
    for words in (
        "Success rate against clutter density",
        "Planning time against clutter density",
        "Failures by stage and cause",
        "Flight time over the time-optimal bound",
        "Minimum clearance",
        "Collision-loop iterations",
        "scenes/gen-00000.json",
    ):
        assert words in page
    for r in results(serial)["records"]:  # every failure is listed, with a link to its scene file
        if r["failure"]:
            assert f"href='{r['file']}'" in page


def test_a_rerun_plans_nothing_and_a_larger_n_only_the_new_scenes(
    serial, tmp_path, capsys, simple_scene_path
):
    folder = copy_of(serial, tmp_path)
    before = results(folder)["records"]
    rc, out, err = suite(args_of(folder, simple_scene_path), capsys)
    assert rc == EXIT_OK, err
    assert "0 planned now, 8 from the journal" in out
    assert results(folder)["records"] == before  # timings too: nothing was planned again
    argv = args_of(folder, simple_scene_path)
    argv[1] = "4"
    rc, out, err = suite(argv, capsys)
    assert rc == EXIT_OK and "2 planned now, 8 from the journal" in out, out + err
    assert [r["scene"] for r in results(folder)["records"]].count("gen-00003") == 2


def test_the_progress_bar_is_drawn_on_a_terminal_and_counts_what_is_reused(
    serial, tmp_path, simple_scene_path
):
    import contextlib
    import io

    from planner_core.cli import configure_logging

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    folder = copy_of(serial, tmp_path)
    lines = journal_lines(folder)
    (folder / "journal.jsonl").write_text(
        "\n".join(lines[:-1]) + "\n", encoding="utf-8"
    )  # one record to plan again
    argv = args_of(folder, simple_scene_path)
    err = Tty()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        rc = main(["suite", *argv])
    configure_logging()
    assert rc == EXIT_OK
    assert "\rsuite [" in err.getvalue() and " 8/8 " in err.getvalue()
    assert " 1/8 " not in err.getvalue()  # the reused records were counted before the first step


# --------------------------------------------------------------------------- a kill, then a rerun
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL])
def test_a_killed_suite_resumes_without_planning_again(serial, tmp_path, capsys, sig):
    """Killed while planning its second record (SIGTERM: exit 143; SIGKILL), the journal holds only
    whole, true records (a signal inside the compiled A* once became an "internal error" record);
    the rerun plans only the rest, and the records are those of a run never killed."""
    out = tmp_path / "killed"
    argv = ["--n", "4", "--seed", SEED, "--out", str(out), *SMALL]
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "planner_core.cli", "-q", "suite", *argv],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            if (out / "journal.jsonl").exists() and len(journal_lines(out)) >= 2:
                break
            if proc.poll() is not None:
                pytest.fail(f"the suite ended before it was killed: {proc.communicate()}")
            time.sleep(0.02)
        proc.send_signal(sig)
        rc = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    _, stderr = proc.communicate()
    assert rc == (TERMINATED_EXIT if sig == signal.SIGTERM else -signal.SIGKILL), stderr
    kept = [json.loads(line)["record"] for line in journal_lines(out)[1:]]
    assert 1 <= len(kept) < 4 and not (out / "results.json").exists()
    rc, text, err = suite(argv, capsys)
    assert rc == EXIT_OK, err
    assert f"{4 - len(kept)} planned now, {len(kept)} from the journal" in text
    recs = {r["key"]: r for r in results(out)["records"]}
    assert len(recs) == 4
    for r in kept:  # the killed run's records, as it wrote them (its run id, its timings)
        assert recs[r["key"]] == r
    assert len({r["timing"]["run"] for r in recs.values()}) == 2
    clean = [
        r
        for r in results(serial)["records"]
        if r["configuration"] == "full" and r["source"] == "generated"
    ]
    assert strip(clean) == strip(list(recs.values())[:3])


def test_a_signal_the_planner_swallows_still_stops_the_suite():
    """A handler's exception raised inside compiled code comes out as a SystemError that the
    pipeline reports as a failure: ``_interrupts_noted`` remembers the signal so the suite raises
    it anyway."""
    from planner_core.output import Terminated, terminate_cleanly
    from planner_core.suite import _interrupts_noted

    with terminate_cleanly(), _interrupts_noted() as interrupted:
        assert interrupted() is None
        try:  # as pipeline._attempt does with what the A* kernel raised
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1.0)
        except BaseException as e:
            assert isinstance(e, Terminated)
        assert isinstance(interrupted(), Terminated)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # both handlers restored


# --------------------------------------------------------------------------- untrusted files
def test_an_unfinished_last_line_is_dropped_and_that_record_alone_planned_again(
    serial, tmp_path, capsys, simple_scene_path
):
    folder = copy_of(serial, tmp_path)
    lines = journal_lines(folder)
    # what a kill during a write leaves: the last record cut short, no newline
    (folder / "journal.jsonl").write_text(
        "\n".join(lines[:-1]) + "\n" + lines[-1][: len(lines[-1]) // 2], encoding="utf-8"
    )
    rc, out, err = suite(args_of(folder, simple_scene_path), capsys)
    assert rc == EXIT_OK and "1 planned now, 7 from the journal" in out, out + err
    assert len(journal_lines(folder)) == len(lines)
    assert all(line.endswith("}") for line in journal_lines(folder))


def test_a_corrupted_record_is_not_trusted(serial, tmp_path, capsys, simple_scene_path):
    folder = copy_of(serial, tmp_path)
    lines = journal_lines(folder)
    line = json.loads(lines[3])
    line["record"]["flight_s"] = 1.0  # valid JSON, a plausible value: only the checksum can tell
    lines[3] = json.dumps(line)
    (folder / "journal.jsonl").write_text("\n".join(lines) + "\n", encoding="utf-8")
    rc, out, err = suite(
        args_of(folder, simple_scene_path), capsys, quiet=False
    )  # the warning is shown
    assert rc == EXIT_OK
    assert "line 4: checksum mismatch" in err and "journal.jsonl.corrupt-1" in err
    assert "1 planned now, 7 from the journal" in out
    assert (folder / "journal.jsonl.corrupt-1").read_text(encoding="utf-8").splitlines()[
        3
    ] == lines[3]
    fixed = {r["key"]: r for r in results(folder)["records"]}
    assert fixed[line["key"]]["flight_s"] != 1.0


@pytest.mark.parametrize(
    "content,words",
    [
        ("not a journal\n", "is not a suite journal"),
        (
            '{"format": "aerial-pnp/suite-journal@1", "identity": {}, "sha256": "0"}\n',
            "fails its checksum",
        ),
    ],
)
def test_a_foreign_or_broken_journal_is_refused_and_left_alone(tmp_path, capsys, content, words):
    folder = tmp_path / "d"
    folder.mkdir()
    (folder / "journal.jsonl").write_text(content, encoding="utf-8")
    rc, out, err = suite(["--n", "1", "--seed", SEED, "--out", str(folder), *SMALL], capsys)
    assert rc == EXIT_INVALID and words in err and len(err.strip().splitlines()) == 1
    assert (folder / "journal.jsonl").read_text(encoding="utf-8") == content
    assert not (folder / "results.json").exists()


def test_another_suites_folder_is_refused(serial, tmp_path, capsys):
    folder = copy_of(serial, tmp_path)
    before = (folder / "journal.jsonl").read_bytes()
    rc, out, err = suite(["--n", "3", "--seed", "12", "--out", str(folder), *SMALL], capsys)
    assert rc == EXIT_INVALID and "belongs to another suite (seed 11 (this run: 12))" in err
    assert (folder / "journal.jsonl").read_bytes() == before


def test_results_json_edited_is_moved_aside_and_rewritten(
    serial, tmp_path, capsys, simple_scene_path
):
    folder = copy_of(serial, tmp_path)
    data = results(folder)
    data["summary"]["configurations"]["full"]["success_rate"] = 0.5
    edited = json.dumps(data)
    (folder / "results.json").write_text(edited, encoding="utf-8")
    rc, out, err = suite(args_of(folder, simple_scene_path), capsys)
    assert rc == EXIT_OK and "0 planned now" in out
    assert (folder / "results.json.corrupt-1").read_text(encoding="utf-8") == edited
    assert results(folder)["summary"]["configurations"]["full"]["success_rate"] == 1.0
    from planner_core.suite_journal import check_results_file

    assert check_results_file(folder, results(folder)["identity"]) is None  # its checksum holds


def test_a_foreign_results_json_is_never_replaced(tmp_path, capsys):
    folder = tmp_path / "d"
    folder.mkdir()
    (folder / "results.json").write_text('{"hello": 1}', encoding="utf-8")
    rc, out, err = suite(["--n", "1", "--seed", SEED, "--out", str(folder), *SMALL], capsys)
    assert rc == EXIT_INVALID and "is not a suite results file" in err
    assert (folder / "results.json").read_text(encoding="utf-8") == '{"hello": 1}'
    assert not (folder / "journal.jsonl").exists()  # refused before anything was written


def test_two_suites_never_write_one_folder(tmp_path, capsys):
    from planner_core.suite import SuiteOptions, identity
    from planner_core.suite_journal import Journal

    folder = tmp_path / "d"
    folder.mkdir()
    argv = ["--n", "1", "--seed", SEED, "--out", str(folder), *SMALL]
    with Journal(
        folder, identity(SuiteOptions(out=folder, n=1, seed=int(SEED), room=4.5, max_tasks=2))
    ):
        rc, out, err = suite(argv, capsys)
    assert rc == EXIT_INVALID and "another aerial-pnp suite is writing in this folder" in err


# --------------------------------------------------------------------------- Dask
def test_two_local_dask_workers_give_the_serial_records(
    serial, tmp_path, capsys, simple_scene_path
):
    folder = tmp_path / "dask"
    rc, out, err = suite(
        [
            "--n",
            "2",
            "--seed",
            SEED,
            "--out",
            str(folder),
            *SMALL,
            "--ablate",
            "avoidance",
            str(simple_scene_path),
            "--workers",
            "2",
        ],
        capsys,
    )
    assert rc == EXIT_OK, err
    mine, theirs = results(folder)["records"], results(serial)["records"]
    assert strip(mine) == strip(theirs[:4] + theirs[6:])  # gen-00000, gen-00001 and the scene file
    workers = {r["timing"]["worker"] for r in mine}
    assert f"{socket.gethostname()}:{os.getpid()}" not in workers  # planned in other processes
    assert results(folder)["run"]["workers"] == 2


def test_an_existing_cluster_gets_the_same_work_on_loopback_only(serial, tmp_path, capsys):
    import psutil
    from distributed import Client

    from planner_core.suite import local_cluster

    cluster = local_cluster(1)
    try:
        me = psutil.Process()
        listening = [
            c.laddr
            for p in [me, *me.children(recursive=True)]
            for c in p.net_connections("inet")
            if c.status == psutil.CONN_LISTEN
        ]
        assert listening and all(a.ip == "127.0.0.1" for a in listening), listening
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        folder = tmp_path / "remote"
        rc, out, err = suite(
            [
                "--n",
                "1",
                "--seed",
                SEED,
                "--out",
                str(folder),
                *SMALL,
                "--ablate",
                "avoidance",
                "--scheduler",
                cluster.scheduler_address,
            ],
            capsys,
        )
        assert rc == EXIT_OK, err
        with Client(cluster) as c:
            (worker_pid,) = c.run(os.getpid).values()
    finally:
        cluster.close()
    mine = results(folder)["records"]
    assert strip(mine) == strip(results(serial)["records"][:2])
    assert {r["timing"]["worker"].rsplit(":", 1)[1] for r in mine} == {str(worker_pid)}


def test_a_scheduler_nobody_listens_at_is_one_line(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # free once closed
    rc, out, err = suite(
        ["--n", "1", "--out", str(tmp_path / "d"), "--scheduler", f"tcp://127.0.0.1:{port}"], capsys
    )
    assert rc == EXIT_INVALID and "cannot connect" in err and len(err.strip().splitlines()) == 1


# --------------------------------------------------------------------------- sweeps and options
def test_a_sweep_plans_the_cartesian_product_with_its_overrides(tmp_path, capsys):
    folder = tmp_path / "sweep"
    rc, out, err = suite(
        [
            "--n",
            "1",
            "--seed",
            SEED,
            "--out",
            str(folder),
            *SMALL,
            "--max-tasks",
            "1",
            "--sweep",
            "base_v_max=0.5,1.0",
            "--sweep",
            "r_S=0.45,0.5",
        ],
        capsys,
    )
    assert rc == EXIT_OK, err
    recs = results(folder)["records"]
    assert [r["params"] for r in recs] == [
        {"base_v_max": v, "r_S": r} for v in (0.5, 1.0) for r in (0.45, 0.5)
    ]
    assert [r["configuration"] for r in recs][0] == "full base_v_max=0.5 r_S=0.45"
    assert len({r["key"] for r in recs}) == 4
    ok = [r for r in recs if r["status"] == "ok"]
    slow = [r["bound_s"] for r in ok if r["params"]["base_v_max"] == 0.5]
    fast = [r["bound_s"] for r in ok if r["params"]["base_v_max"] == 1.0]
    assert slow and fast and min(slow) > max(fast)  # the override reached the planner


@pytest.mark.parametrize(
    "argv,words",
    [
        (["--out", "{d}"], "nothing to plan"),
        (["--n", "-1", "--out", "{d}"], "argument --n: -1 is not within 0 to 100000"),
        (["--n", "x", "--out", "{d}"], "argument --n: 'x' is not an integer"),
        (["--n", "2"], "the following arguments are required: --out"),
        (
            ["--n", "1", "--out", "{d}", "--ablate", "shape-model"],
            "no switch for its near-task shape model",
        ),
        (["--n", "1", "--out", "{d}", "--ablate", "speed"], "is not an ablation"),
        (["--n", "1", "--out", "{d}", "--sweep", "r_S=abc"], "r_S='abc': not a number"),
        (["--n", "1", "--out", "{d}", "--sweep", "nope=1"], "'nope' is not a planner parameter"),
        (
            ["--n", "1", "--out", "{d}", "--sweep", "r_S=9"],
            "r_S=9: Input should be less than or equal to 5",
        ),
        (["--n", "1", "--out", "{d}", "--sweep", "base_a_max=12"], "must be below gravity"),
        (["--n", "1", "--out", "{d}", "--sweep", "collision_max_iterations=2.5"], "not an integer"),
        (["--n", "1", "--out", "{d}", "--sweep", "r_S=0.5", "--sweep", "r_S=0.4"], "swept twice"),
        (
            ["--n", "1", "--out", "{d}", "--workers", "0"],
            "argument --workers: 0 is not within 1 to 256",
        ),
        (
            ["--n", "1", "--out", "{d}", "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
            "not allowed with",
        ),
        (["--n", "1", "--out", "{d}", "--scheduler", "127.0.0.1:8786"], "give tcp://HOST:PORT"),
        (["--n", "1", "--out", "{d}", "--density", "2"], "argument --density: 2 is not within"),
        (["--n", "1", "--out", "{d}", "--room", "3"], "argument --room: 3 is not within"),
        (["--n", "1", "--out", "{d}", "--max-tasks", "5"], "argument --max-tasks: 5 is not within"),
        (["--n", "1", "--out", "{f}"], "is a file, not a folder"),
        (["--n", "1", "--out", "{d}/missing/deeper"], "does not exist"),
        (["--out", "{d}", "{bad}"], "bad.json"),
        (["--n", "1", "--out", "{d}", "--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_bad_options_are_one_line_and_exit_2_before_any_work(tmp_path, capsys, argv, words):
    (tmp_path / "file").write_text("x", encoding="utf-8")
    (tmp_path / "bad.json").write_text('{"bounds": 1}', encoding="utf-8")
    subs = {
        "d": str(tmp_path / "d"),
        "f": str(tmp_path / "file"),
        "bad": str(tmp_path / "bad.json"),
    }
    rc, out, err = suite([a.format(**subs) for a in argv], capsys)
    assert rc == EXIT_INVALID, (out, err)
    assert words in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "d").exists()  # refused before any work: not even the folder was made


# --------------------------------------------------------------------------- the OMPL peer
def test_a_peer_plans_the_same_scenes_side_by_side_and_resumes_apart(serial, tmp_path, capsys):
    """``--peer ompl``: the peer's records beside ours in the same results.json (planner "ompl",
    its own keys in the same journal), both in the report's tables; a rerun plans nothing, one
    without ``--peer`` keeps ours alone, and the peer's records come back from the journal."""
    pytest.importorskip("ompl")
    folder = tmp_path / "peer"
    argv = ["--n", "2", "--seed", SEED, "--out", str(folder), *SMALL]
    rc, out, err = suite([*argv, "--peer", "ompl"], capsys)
    assert rc == EXIT_OK, err
    data = results(folder)
    recs = data["records"]
    assert [(r["scene"], r["configuration"], r["planner"]) for r in recs] == [
        (s, c, p)
        for s in ("gen-00000", "gen-00001")
        for c, p in (("full", "ours"), ("ompl:rrtconnect", "ompl"))
    ]
    assert strip(recs[0::2]) == strip(results(serial)["records"][0:4:2])  # ours as ever
    peer = recs[1::2]
    assert all(r["status"] == "ok" and r["verified"] for r in peer), [r["failure"] for r in peer]
    assert len({r["key"] for r in recs}) == 4 and len(journal_lines(folder)) == 5
    s = data["summary"]
    assert set(s["configurations"]) == {"full", "ompl:rrtconnect"}
    vs = s["against_ours"]["ompl:rrtconnect"]
    assert vs["scenes"] == 2 and vs["both_ok"] == 2 and vs["against"] == "full"
    assert vs["flight_s_p50"][1] == pytest.approx(np.median([r["flight_s"] for r in peer]))
    page = (folder / "report.html").read_text(encoding="utf-8")
    assert "Peers against our planner on the same scenes" in page and "ompl:rrtconnect" in page
    assert data["suite"]["peers"] == ["ompl:rrtconnect"]
    rc, out, err = suite([*argv, "--peer", "ompl"], capsys)
    assert rc == EXIT_OK and "0 planned now, 4 from the journal" in out, out + err
    rc, out, err = suite(argv, capsys)  # ours alone: the peer's records stay in the journal
    assert rc == EXIT_OK and "0 planned now, 2 from the journal" in out, out + err
    assert [r["planner"] for r in results(folder)["records"]] == ["ours", "ours"]
    rc, out, err = suite([*argv, "--peer", "ompl"], capsys)
    assert rc == EXIT_OK and "0 planned now, 4 from the journal" in out, out + err
    assert results(folder)["records"] == recs  # the same records, timings too


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--peer", "prm"], "'prm' is not a peer; choose from ompl, ompl:rrtconnect, ompl:bitstar"),
        (["--peer", "ompl,ompl:rrtconnect"], "names ompl:rrtconnect twice"),
        (["--peer", "ompl", "--peer-time", "0"], "argument --peer-time: 0 is not within"),
    ],
)
def test_bad_peer_options_are_one_line(tmp_path, capsys, argv, words):
    rc, out, err = suite(["--n", "1", "--out", str(tmp_path / "d"), *argv], capsys)
    assert rc == EXIT_INVALID and words in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "d").exists()


def test_a_peer_without_ompl_says_what_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ompl", None)  # what ``import ompl`` meets without it
    rc, out, err = suite(["--n", "1", "--out", str(tmp_path / "d"), "--peer", "ompl"], capsys)
    assert rc == EXIT_INVALID and len(err.strip().splitlines()) == 1, err
    assert "install ompl (pip install 'aerial-pnp-studio[peers]')" in err
    assert not (tmp_path / "d").exists()  # refused before any work


# --------------------------------------------------------------------------- aerial-pnp reproduce
def test_reproduce_writes_the_paper_side_by_side_for_one_example(tmp_path, capsys):
    out = tmp_path / "reproduction.md"
    capsys.readouterr()
    rc = main(["-q", "reproduce", "--examples", "1", "--runs", "1", "--out", str(out)])
    assert rc == EXIT_OK, capsys.readouterr().err
    page = out.read_text(encoding="utf-8")
    assert "## Example 1: `scenes/collision_avoidance.json` (paper Sec. VI-A" in page
    assert "Example 2" not in page and "Intel NUC i7" in page and "load average" in page
    cells = [
        [c.strip() for c in line.strip().strip("|").split(" | ")]
        for line in page.splitlines()
        if line.startswith("| ")
    ]
    rows = {c[0]: c[1:] for c in cells}
    paper, ours = rows["path + corridor + base trajectory [ms]"]
    assert paper == "46.3" and float(ours) > 0
    paper, ours = rows["collision stretch without avoidance [m]"]
    assert paper == "0.26" and float(ours.split()[0]) > 0  # the arm hits the ledge without the loop
    assert rows["collision stretch with avoidance [m]"][1].startswith("0.000 (collision-free)")
    assert rows["revised workspace w_min [m] (body frame, z up)"][0] == "[-0.060, -0.060, -0.600]"


def test_reproduce_refuses_bad_examples(tmp_path, capsys):
    rc = main(["-q", "reproduce", "--examples", "4", "--out", str(tmp_path / "r.md")])
    assert rc == EXIT_INVALID and not (tmp_path / "r.md").exists()
