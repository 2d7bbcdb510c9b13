"""The ``aerial-pnp`` planning commands (planner_core.cli): workspace, plan, bench.

Exit codes: 0 done, 2 invalid input, 3 planning failed. One paper scene is planned once for the
module (``plan_run``); the failing scenes fail in early stages and are quick.
"""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
from cli_run import run_cli

from planner_core.cli import EXIT_FAILED, EXIT_INVALID, EXIT_OK, main
from planner_core.params import PAPER_W_MAX, PAPER_W_MIN

REPO = Path(__file__).resolve().parent.parent
RETRIEVAL = REPO / "scenes" / "aerial_retrieval.json"
CONSOLE = REPO / ".venv" / "bin" / "aerial-pnp"


_run = run_cli


def _strict_json(text: str):
    """Decode JSON refusing NaN and Infinity (a plan file must be standard JSON)."""

    def bad(c):
        raise ValueError(f"non-standard JSON constant {c}")

    return json.loads(text, parse_constant=bad)


@pytest.fixture(scope="module")
def plan_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "retrieval.plan.json"
    rc, stdout, stderr = _run(["plan", str(RETRIEVAL), "--out", str(out)])
    return rc, stdout, stderr, out


@pytest.fixture(scope="module")
def plan_dict(plan_run):
    return _strict_json(plan_run[3].read_text(encoding="utf-8"))


def _retrieval() -> dict:
    return json.loads(RETRIEVAL.read_text(encoding="utf-8"))


def _covered_scene() -> dict:
    """The retrieval scene with a box over the object: the grasp cannot be done."""
    d = _retrieval()
    d["obstacles"].append({"name": "cover", "center": [0.0, -2.0, 1.24], "size": [0.2, 0.2, 0.2]})
    return d


def _walled_scene() -> dict:
    """A pick whose area is walled in (floor to ceiling), the grasp pose itself clear of the
    walls."""
    return {
        "title": "walled in",
        "bounds": {"min": [-3.0, -3.0, 0.0], "max": [3.0, 3.0, 3.0]},
        "resolution": 0.1,
        "start": [0.0, 2.0, 1.5],
        "tasks": [{"kind": "pick", "position": [0.0, -1.0, 1.0], "name": "object"}],
        "obstacles": [
            {"name": "wall-north", "center": [0.0, 0.05, 1.5], "size": [2.2, 0.1, 3.0]},
            {"name": "wall-south", "center": [0.0, -2.05, 1.5], "size": [2.2, 0.1, 3.0]},
            {"name": "wall-east", "center": [1.05, -1.0, 1.5], "size": [0.1, 2.2, 3.0]},
            {"name": "wall-west", "center": [-1.05, -1.0, 1.5], "size": [0.1, 2.2, 3.0]},
        ],
    }


def _write(tmp_path: Path, name: str, d) -> Path:
    p = tmp_path / name
    p.write_text(d if isinstance(d, str) else json.dumps(d), encoding="utf-8")
    return p


# --------------------------------------------------------------------------- workspace


def test_workspace_json_matches_the_paper(capsys):
    rc = main(["workspace", "--json"])
    out, err = capsys.readouterr()
    assert rc == EXIT_OK and err == ""
    d = json.loads(out)
    assert d["verified"] is True
    assert d["n_unreachable"] == 0
    for got, paper in ((d["w_min"], PAPER_W_MIN), (d["w_max"], PAPER_W_MAX)):
        assert len(got) == 3
        assert all(abs(g - w) <= 0.025 for g, w in zip(got, paper)), (got, paper)
    assert all(lo < hi for lo, hi in zip(d["w_min"], d["w_max"]))
    assert d["volume"] == pytest.approx(math.prod(d["size"]))


# --------------------------------------------------------------------------- plan: success


def test_plan_exits_0_and_reports(plan_run):
    rc, stdout, stderr, out = plan_run
    assert rc == EXIT_OK, stdout + stderr
    assert stderr == ""
    assert ": OK" in stdout.splitlines()[0]
    assert f"plan written to {out}" in stdout
    assert "collision-free" in stdout and "all checks pass" in stdout


def test_plan_file_header(plan_dict):
    d = plan_dict
    assert d["format"] == "aerial-pnp/plan@1"
    assert d["status"] == "ok"
    assert d["failure"] is None
    assert d["no_avoidance"] is False
    assert d["scene"] == json.loads(json.dumps(_retrieval()))


def test_plan_file_timings_and_params(plan_dict):
    t = plan_dict["timings_ms"]
    for k in ("path", "corridor", "base_trajectory", "ee_trajectory", "total"):
        assert isinstance(t[k], (int, float)) and t[k] >= 0.0, k
    assert t["total"] >= max(v for k, v in t.items() if k != "total")
    p = plan_dict["params"]
    assert (p["base_v_max"], p["base_a_max"]) == (0.5, 1.0)
    for got, paper in ((p["w_min"], PAPER_W_MIN), (p["w_max"], PAPER_W_MAX)):
        assert all(abs(g - w) <= 0.025 for g, w in zip(got, paper))


def test_plan_file_manipulations(plan_dict):
    ms = plan_dict["manipulations"]
    assert len(ms) == 1
    m = ms[0]
    for k in (
        "kind",
        "position",
        "yaw",
        "base_position",
        "t_B",
        "t_G",
        "t_grip",
        "collision_iterations",
        "collision_free",
        "collision_length_m",
        "mirror_points",
    ):
        assert k in m, k
    assert m["kind"] == "pick"
    assert m["position"] == pytest.approx([0.0, -2.0, 1.24])
    assert m["yaw"] == 0.0
    assert len(m["base_position"]) == 3
    assert m["base_position"][2] > m["position"][2]  # the base hovers above the object
    assert 0.0 < m["t_B"] < m["t_G"]
    assert m["t_grip"] == 1.0
    assert m["collision_iterations"] >= 1
    assert m["collision_free"] is True
    assert m["collision_length_m"] == 0.0
    assert all(len(q) == 3 for q in m["mirror_points"])


def test_plan_file_corridor(plan_dict):
    spans = plan_dict["corridor"]
    assert spans
    for c in spans:
        for k in ("A", "b", "t_start", "t_end", "kind"):
            assert k in c, k
        assert len(c["A"]) == len(c["b"]) >= 4
        assert all(len(row) == 3 for row in c["A"])
        assert 0.0 <= c["t_start"] <= c["t_end"]
        assert c["kind"] in ("moving", "approach", "manipulation")
    assert {c["kind"] for c in spans} == {"moving", "approach", "manipulation"}
    duration = plan_dict["samples"]["t"][-1]
    assert min(c["t_start"] for c in spans) == 0.0
    assert max(c["t_end"] for c in spans) == pytest.approx(duration, abs=1e-6)


def test_plan_file_samples(plan_dict):
    s = plan_dict["samples"]
    for k in (
        "dt",
        "t",
        "base_position",
        "base_velocity",
        "base_acceleration",
        "base_yaw",
        "ee_position",
        "ee_velocity",
        "ee_acceleration",
        "joint_angles",
    ):
        assert k in s, k
    assert s["dt"] == 0.01
    n = len(s["t"])
    assert n > 100
    assert s["t"][0] == 0.0
    steps = [b - a for a, b in zip(s["t"], s["t"][1:])]
    assert all(abs(h - 0.01) < 1e-6 for h in steps[:-1])
    assert 0.0 < steps[-1] <= 0.01 + 1e-6
    for k in (
        "base_position",
        "base_velocity",
        "base_acceleration",
        "ee_position",
        "ee_velocity",
        "ee_acceleration",
        "joint_angles",
    ):
        assert len(s[k]) == n and all(len(v) == 3 for v in s[k]), k
    assert len(s["base_yaw"]) == n
    assert s["base_position"][0] == pytest.approx([0.0, 0.0, 2.0])
    assert s["base_position"][-1] == pytest.approx([0.0, 0.0, 2.0], abs=1e-6)
    assert s["base_velocity"][0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-6)
    assert all(q is not None for row in s["joint_angles"] for q in row)  # IK solved everywhere


def test_plan_file_verification(plan_dict):
    v = plan_dict["verification"]
    assert v["ok"] is True
    assert v["checks"] and all(c["ok"] for c in v["checks"].values())
    assert v["min_clearance_m"] > 0.0


# --------------------------------------------------------------------------- plan: invalid input


def test_plan_malformed_scene_exits_2(tmp_path):
    d = _retrieval()
    d["obstacles"][0]["size"] = [1.8, "thin", 2.5]
    path = _write(tmp_path, "bad.json", d)
    out = tmp_path / "bad.plan.json"
    rc, stdout, stderr = _run(["plan", str(path), "--out", str(out)])
    assert rc == EXIT_INVALID
    assert stdout == ""
    assert (
        stderr.strip()
        == f"aerial-pnp: {path}: obstacles[0].size[1]: Input should be a valid number (got 'thin')"
    )
    d = _strict_json(
        out.read_text(encoding="utf-8")
    )  # a refused run leaves a failed plan, never an old one
    assert (d["format"], d["status"], d["scene"], d["samples"]) == (
        "aerial-pnp/plan@1",
        "failed",
        None,
        None,
    )
    assert d["failure"]["stage"] == "scene"
    assert d["failure"]["details"] == {
        "file": str(path),
        "field": "obstacles[0].size[1]",
        "problem": "Input should be a valid number (got 'thin')",
    }


def test_plan_invalid_json_exits_2(tmp_path):
    path = _write(tmp_path, "broken.json", '{"bounds": ')
    rc, stdout, stderr = _run(["plan", str(path)])
    assert rc == EXIT_INVALID
    assert str(path) in stderr and "not valid JSON" in stderr and "Traceback" not in stderr


def test_plan_missing_file_exits_2(tmp_path):
    rc, _, stderr = _run(["plan", str(tmp_path / "absent.json")])
    assert rc == EXIT_INVALID
    assert "absent.json" in stderr and "cannot read file" in stderr


# --------------------------------------------------------------------------- plan: failures


def test_plan_with_the_object_covered_exits_3_naming_the_cover(tmp_path):
    path = _write(tmp_path, "covered.json", _covered_scene())
    out = tmp_path / "covered.plan.json"
    rc, stdout, stderr = _run(["plan", str(path), "--out", str(out)])
    assert rc == EXIT_FAILED
    assert stderr == ""
    head = stdout.splitlines()[0]
    assert "FAILED at stage 'collision'" in head  # the shape at the grasp pose itself meets it
    assert "(task 0)" in head and "obstacle 'cover'" in head
    d = _strict_json(
        out.read_text(encoding="utf-8")
    )  # a failed plan is still written, for the studio
    assert d["status"] == "failed"
    f = d["failure"]
    assert (f["stage"], f["obstacle"], f["task"]) == ("collision", "cover", 0)
    assert f["details"]["under_the_gripper"] == ["cover"]
    assert (
        d["manipulations"][0]["collision_free"] is False
    )  # the best attempt is kept, for the views


def test_plan_walled_in_goal_exits_3(tmp_path):
    path = _write(tmp_path, "walled.json", _walled_scene())
    out = tmp_path / "walled.plan.json"
    rc, stdout, stderr = _run(["plan", str(path), "--out", str(out)])
    assert rc == EXIT_FAILED
    head = stdout.splitlines()[0]
    assert "FAILED at stage 'path'" in head
    assert (
        "no path from start to the hover point above the pick at [0.00, -1.00, 1.00]" in head
    )  # the leg
    assert "enclosed by obstacles" in head  # the cause
    for wall in ("wall-north", "wall-south", "wall-east", "wall-west"):
        assert f'"{wall}"' in head
    f = _strict_json(out.read_text(encoding="utf-8"))["failure"]
    assert f["stage"] == "path"
    assert f["details"]["leg"] == 0
    assert set(f["details"]["enclosing_obstacles"]) == {
        "wall-north",
        "wall-south",
        "wall-east",
        "wall-west",
    }


def test_walled_scene_grasp_pose_is_clear(tmp_path):
    """The walled scene fails for the path, not the grasp: the grasp stage (which checks the entry
    point's sphere and the arm's shape at the grasp pose) passed and produced the waypoints."""
    from planner_core.pipeline import plan
    from planner_core.scene import parse_scene

    d = _walled_scene()
    p = plan(parse_scene(d))
    assert p.failure.stage == "path"
    assert p.manipulations == ()
    # start, hover point; departure point, end: the grasp passed
    assert p.waypoints is not None and len(p.waypoints) == 4


def test_console_script_planning_failure_has_no_traceback(tmp_path):
    path = _write(tmp_path, "walled.json", _walled_scene())
    r = subprocess.run(
        [str(CONSOLE), "plan", str(path)], capture_output=True, text=True, timeout=120
    )
    assert r.returncode == EXIT_FAILED
    assert "Traceback" not in r.stdout + r.stderr
    assert "FAILED at stage 'path'" in r.stdout and "no path from start" in r.stdout


# --------------------------------------------------------------------------- bench


def test_bench_json(capsys):
    rc = main(["bench", "--runs", "2", "--json", str(RETRIEVAL)])
    out, err = capsys.readouterr()
    assert rc == EXIT_OK and err == ""
    report = json.loads(out)
    assert list(report["scenes"]) == ["aerial_retrieval"]
    r = report["scenes"]["aerial_retrieval"]
    assert r["runs"] == 2 and r["status"] == "ok"
    med = r["median_ms"]
    for k in ("path", "corridor", "base_trajectory", "ee_trajectory", "total"):
        assert isinstance(med[k], (int, float)) and med[k] >= 0.0, k
    assert (
        med["total"]
        >= med["path"] + med["corridor"] + med["base_trajectory"] + med["ee_trajectory"] - 1e-3
    )
    assert r["collision_iterations"] >= 1


def test_bench_invalid_scene_exits_2(tmp_path, capsys):
    path = _write(tmp_path, "bad.json", {"bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}})
    rc = main(["bench", "--runs", "1", "--json", str(path)])
    _, err = capsys.readouterr()
    assert rc == EXIT_INVALID
    assert f"{path}: start: required field is missing" in err


# --------------------------------------------------------------------------- issue 17 regressions


def _empty_room() -> dict:
    return {
        "title": "no obstacles",
        "bounds": {"min": [-3.0, -3.0, 0.0], "max": [3.0, 3.0, 3.0]},
        "start": [-2.0, 0.0, 1.5],
        "tasks": [{"kind": "pick", "position": [2.0, 0.0, 1.0]}],
    }


def test_plan_without_obstacles_prints_its_summary_and_writes_standard_json(tmp_path):
    """Finding 1: the summary printing failed on the empty clearance (TypeError, exit 1), and the
    plan file on the unbounded clearances of the approach (infinity is not JSON)."""
    path = _write(tmp_path, "empty.json", _empty_room())
    out = tmp_path / "empty.plan.json"
    rc, stdout, stderr = _run(["plan", str(path), "--out", str(out)])
    assert rc == EXIT_OK, stdout + stderr
    assert stderr == ""
    assert stdout.splitlines()[0] == "no obstacles: OK"
    assert "verifier: all checks pass; no obstacles" in stdout
    d = _strict_json(out.read_text(encoding="utf-8"))
    assert d["status"] == "ok" and d["verification"]["min_clearance_m"] is None
    assert d["manipulations"][0]["base_choice"]["approach_clearance_m"] is None  # unbounded: null


def test_console_script_prints_names_any_terminal_can_show(tmp_path):
    """A title no ASCII terminal can show is escaped, not a UnicodeEncodeError."""
    path = _write(tmp_path, "caf\u00e9.json", {**_empty_room(), "title": "caf\u00e9 \u2192 \u4e2d"})
    r = subprocess.run(
        [str(CONSOLE), "plan", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**__import__("os").environ, "PYTHONIOENCODING": "ascii"},
        errors="replace",
    )
    assert r.returncode == EXIT_OK, r.stderr
    assert "Traceback" not in r.stderr
    assert r.stdout.splitlines()[0] == "caf\\xe9 \\u2192 \\u4e2d: OK"
