"""Export of a plan as a 100 Hz CSV table (planner_core.export, ``aerial-pnp export``)."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from cli_run import run_cli

from planner_core.cli import EXIT_INVALID, EXIT_OK, main
from planner_core.export import COLUMNS, PHASE_CODES, table_from_plan_dict
from planner_core.plan import PLAN_FORMAT

REPO = Path(__file__).resolve().parent.parent
RETRIEVAL = REPO / "scenes" / "aerial_retrieval.json"
CONSOLE = REPO / ".venv" / "bin" / "aerial-pnp"
LEGACY_HEADER = (
    "t,px,py,pz,vx,vy,vz,ax,ay,az,yaw,"
    "ee_px,ee_py,ee_pz,ee_vx,ee_vy,ee_vz,ee_ax,ee_ay,ee_az,q1,q2,q3"
)
HEADER = (
    LEGACY_HEADER + ",yaw_rate,phase,gripper"
)  # appended: the first 23 columns keep their places


_run = run_cli


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("export") / "retrieval.plan.json"
    rc, stdout, stderr = _run(["plan", str(RETRIEVAL), "--out", str(out)])
    assert rc == EXIT_OK, stdout + stderr
    return out


@pytest.fixture(scope="module")
def exported(plan_file, tmp_path_factory):
    csv_path = tmp_path_factory.mktemp("csv") / "out.csv"
    rc, stdout, stderr = _run(["export", str(plan_file), "--csv", str(csv_path)])
    return rc, stdout, stderr, csv_path


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(encoding="utf-8", newline="") as f:
        rows = list(csv.reader(ln for ln in f if not ln.startswith("#")))
    return rows[0], np.array(rows[1:], dtype=float)


def _synthetic_plan(duration: float, dt: float = 0.005) -> dict:
    """A plan file's minimum for export: samples of linear functions of t, so interpolation is
    exact."""
    t = np.append(np.arange(0.0, duration - 1e-9, dt), duration)
    col = lambda k: np.column_stack([k * t, k * t + 1.0, -k * t]).tolist()  # noqa: E731
    return {
        "format": PLAN_FORMAT,
        "samples": {
            "dt": dt,
            "t": t.tolist(),
            "base_position": col(1.0),
            "base_velocity": col(2.0),
            "base_acceleration": col(3.0),
            "base_yaw": (0.5 * t).tolist(),
            "ee_position": col(4.0),
            "ee_velocity": col(5.0),
            "ee_acceleration": col(6.0),
            "joint_angles": col(0.1),
        },
    }


# --------------------------------------------------------------------------- the real plan


def test_export_exits_0_and_writes_the_header(exported):
    rc, stdout, stderr, csv_path = exported
    assert rc == EXIT_OK, stderr
    assert stderr == ""
    lines = csv_path.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("# aerial-pnp plan table; frame ENU: world frame z-up, x east")
    assert lines[1].startswith("# units: s, m") and lines[2] == HEADER, "the file states its frame"
    assert ",".join(COLUMNS) == HEADER
    n = len(lines) - 3
    assert stdout.strip() == f"{csv_path}: {n} rows at 100 Hz"


def test_export_rows_are_every_10_ms_over_the_plan(exported, plan_file):
    _, _, _, csv_path = exported
    header, table = _read_csv(csv_path)
    assert len(header) == table.shape[1] == 26
    t = table[:, 0]
    k = np.arange(len(t))
    assert np.all(np.abs(t - 0.01 * k) < 5e-7)  # exactly 0.01 s steps (to the 6 decimals written)
    duration = json.loads(plan_file.read_text(encoding="utf-8"))["samples"]["t"][-1]
    assert t[0] == 0.0
    assert duration - 1e-9 <= t[-1] < duration + 0.01  # the last tick holds the final rest state
    assert len(t) == int(np.ceil(duration / 0.01 - 1e-9)) + 1
    assert np.all(np.isfinite(table))


def test_export_values_match_the_plan_samples(exported, plan_file):
    """The plan samples at 0.01 s too, so each row is the sample at the same time."""
    _, _, _, csv_path = exported
    _, table = _read_csv(csv_path)
    s = json.loads(plan_file.read_text(encoding="utf-8"))["samples"]
    n = min(len(table), len(s["t"]) - 1)  # the plan's last sample may fall between ticks
    table = table[:n, :23]
    ref = np.column_stack(
        [np.asarray(s["t"][:n])]
        + [
            np.asarray(s[k][:n], float).reshape(n, -1)
            for k in (
                "base_position",
                "base_velocity",
                "base_acceleration",
                "base_yaw",
                "ee_position",
                "ee_velocity",
                "ee_acceleration",
                "joint_angles",
            )
        ]
    )
    assert np.allclose(table, ref, atol=2e-6)
    assert table[0, 1:4] == pytest.approx([0.0, 0.0, 2.0])  # px py pz start at the scene's start


# --------------------------------------------------------------------------- the resampling


@pytest.mark.parametrize("duration", [0.05, 0.047, 1.0, 2.3456])
def test_table_resamples_at_exact_steps(duration):
    d = _synthetic_plan(duration)
    table = table_from_plan_dict(d)
    t = table[:, 0]
    assert np.allclose(np.diff(t), 0.01, atol=1e-12)
    assert t[0] == 0.0 and duration - 1e-9 <= t[-1] < duration + 0.01
    assert len(t) == int(np.ceil(duration / 0.01 - 1e-9)) + 1
    # linear samples: the interpolation is exact (and holds the end past it)
    table, t = table[t <= duration + 1e-12], t[t <= duration + 1e-12]
    assert (
        np.allclose(table[:, 1], t)
        and np.allclose(table[:, 2], t + 1.0)
        and np.allclose(table[:, 10], 0.5 * t)
    )
    assert np.allclose(table[:, 20:23], np.column_stack([0.1 * t, 0.1 * t + 1.0, -0.1 * t]))


def test_export_synthetic_plan_file(tmp_path):
    plan = tmp_path / "p.json"
    plan.write_text(json.dumps(_synthetic_plan(0.1)), encoding="utf-8")
    out = tmp_path / "p.csv"
    rc, stdout, _ = _run(["export", str(plan), "--csv", str(out)])
    assert rc == EXIT_OK
    lines = [ln for ln in out.read_text(encoding="utf-8").splitlines() if not ln.startswith("#")]
    assert lines[0] == HEADER
    assert [ln.split(",")[0] for ln in lines[1:]] == [f"{0.01 * k:.6f}" for k in range(11)]
    assert "11 rows" in stdout


# ------------------------------------------------------------------ the appended columns, the frame


def test_phase_and_gripper_follow_the_plan(exported, plan_file):
    _, _, _, csv_path = exported
    _, table = _read_csv(csv_path)
    d = json.loads(plan_file.read_text(encoding="utf-8"))
    s, (m,) = d["samples"], d["manipulations"]  # aerial retrieval: one pick
    t, phase, gripper = (
        table[:, 0],
        table[:, COLUMNS.index("phase")],
        table[:, COLUMNS.index("gripper")],
    )
    n = min(len(table), len(s["t"]))
    assert [PHASE_CODES[p] for p in s["phase"][:n]] == phase[:n].astype(
        int
    ).tolist()  # samples at 0.01 s too
    assert set(phase.astype(int)) == {
        PHASE_CODES[p] for p in ("flying", "reaching", "gripping", "retracting")
    }
    assert np.all(gripper[t < m["t_G"] - 1e-6] == 0) and np.all(gripper[t >= m["t_G"]] == 1)
    assert np.all(
        phase[(t >= m["t_G"] + 0.005) & (t < m["t_G"] + m["t_grip"] - 0.005)]
        == PHASE_CODES["gripping"]
    )


def test_yaw_rate_is_the_derivative_of_the_yaw(exported):
    _, _, _, csv_path = exported
    _, table = _read_csv(csv_path)
    yaw, rate = np.unwrap(table[:, COLUMNS.index("yaw")]), table[:, COLUMNS.index("yaw_rate")]
    assert np.allclose(np.gradient(yaw, 0.01), rate, atol=2e-3)


def test_synthetic_plan_yaw_rate_and_a_plan_without_phases():
    table = table_from_plan_dict(_synthetic_plan(1.0))
    assert np.allclose(table[:, 23], 0.5)  # yaw = 0.5 t
    assert np.all(table[:, 24] == -1) and np.all(
        table[:, 25] == 0
    )  # no phases stated, no task: open


def test_gripper_of_a_place_first_plan_starts_closed():
    d = _synthetic_plan(1.0)
    d["manipulations"] = [{"kind": "place", "t_G": 0.3}, {"kind": "pick", "t_G": 0.7}]
    g = table_from_plan_dict(d)[:, 25]
    t = np.arange(len(g)) / 100
    assert np.all(g[t < 0.3 - 1e-9] == 1) and np.all(g[(t >= 0.3 - 1e-9) & (t < 0.7 - 1e-9)] == 0)
    assert np.all(g[t >= 0.7 - 1e-9] == 1)


def test_ned_swaps_x_and_y_negates_z_and_turns_the_yaw():
    d = _synthetic_plan(1.0)
    enu, ned = table_from_plan_dict(d), table_from_plan_dict(d, frame="ned")
    for j in (1, 4, 7, 11, 14, 17):  # every position, velocity and acceleration triple
        assert np.array_equal(ned[:, j], enu[:, j + 1]) and np.array_equal(ned[:, j + 1], enu[:, j])
        assert np.array_equal(ned[:, j + 2], -enu[:, j + 2])
    expected = np.angle(np.exp(1j * (np.pi / 2 - enu[:, 10])))
    assert np.allclose(np.exp(1j * ned[:, 10]), np.exp(1j * expected)) and np.all(
        np.abs(ned[:, 10]) <= np.pi
    )
    assert np.array_equal(ned[:, 23], -enu[:, 23])
    assert np.array_equal(ned[:, [0, 20, 21, 22, 24, 25]], enu[:, [0, 20, 21, 22, 24, 25]])
    with pytest.raises(ValueError):
        table_from_plan_dict(d, frame="nwu")


def test_cli_frame_and_comment(tmp_path):
    plan = tmp_path / "p.json"
    plan.write_text(json.dumps(_synthetic_plan(0.1)), encoding="utf-8")
    rc, stdout, stderr = _run(["export", str(plan), "--csv", "-", "--frame", "ned"])
    stdout_ned = stdout
    assert rc == EXIT_OK and "11 rows" in stderr
    lines = stdout.splitlines()
    assert lines[0].startswith("# aerial-pnp plan table; frame NED: x north, y east, z down")
    assert lines[1].startswith("# units: s, m") and lines[2] == HEADER
    rows = list(csv.reader(ln for ln in lines if not ln.startswith("#")))
    assert [float(x) for x in rows[1][1:4]] == [1.0, 0.0, 0.0]  # ENU (0, 1, 0) is NED (1, 0, 0)
    assert [float(x) for x in rows[2][1:4]] == [1.01, 0.01, 0.01]  # ENU (0.01, 1.01, -0.01)
    rc, stdout, _ = _run(["export", str(plan), "--csv", "-", "--no-comment"])
    assert rc == EXIT_OK and stdout.splitlines()[0] == HEADER  # asked: row 0 is the header
    rc, old_style, _ = _run(["export", str(plan), "--csv", "-", "--frame", "ned", "--comment"])
    assert rc == EXIT_OK and old_style == stdout_ned, "--comment (older command lines): the default"
    err = io.StringIO()
    with pytest.raises(SystemExit) as usage, contextlib.redirect_stderr(err):  # argparse's
        main(["export", str(plan), "--mcap", str(tmp_path / "x.mcap"), "--no-comment"])
    assert usage.value.code == 2 and "--no-comment apply to --csv only" in err.getvalue()


# --------------------------------------------------------------------------- bad input


def test_export_of_a_scene_file_exits_2(tmp_path):
    out = tmp_path / "out.csv"
    rc, stdout, stderr = _run(["export", str(RETRIEVAL), "--csv", str(out)])
    assert rc == EXIT_INVALID
    assert stdout == ""
    assert (
        stderr.strip()
        == f"aerial-pnp: {RETRIEVAL}: format: not a plan file (expected '{PLAN_FORMAT}')"
    )
    assert not out.exists()


def test_export_failure_leaves_an_existing_csv_alone(tmp_path):
    out = tmp_path / "out.csv"
    out.write_text("old\n", encoding="utf-8")
    rc, _, _ = _run(["export", str(RETRIEVAL), "--csv", str(out)])
    assert rc == EXIT_INVALID
    assert out.read_text(encoding="utf-8") == "old\n"


@pytest.mark.parametrize(
    "text,words", [("{not json", "cannot read plan"), ('{"format": "x"}', "not a plan file")]
)
def test_export_of_a_non_plan_file_exits_2(text, words, tmp_path):
    plan = tmp_path / "plan.json"
    plan.write_text(text, encoding="utf-8")
    rc, _, stderr = _run(["export", str(plan), "--csv", str(tmp_path / "o.csv")])
    assert rc == EXIT_INVALID
    assert str(plan) in stderr and words in stderr and "Traceback" not in stderr


def test_export_of_a_missing_file_exits_2(tmp_path):
    rc, _, stderr = _run(
        ["export", str(tmp_path / "absent.json"), "--csv", str(tmp_path / "o.csv")]
    )
    assert rc == EXIT_INVALID
    assert "absent.json" in stderr and "cannot read plan" in stderr


def test_export_of_a_plan_without_samples_exits_2(tmp_path):
    plan = tmp_path / "failed.plan.json"
    plan.write_text(
        json.dumps({"format": PLAN_FORMAT, "status": "failed", "samples": None}), encoding="utf-8"
    )
    rc, _, stderr = _run(["export", str(plan), "--csv", str(tmp_path / "o.csv")])
    assert rc == EXIT_INVALID
    assert "samples" in stderr and "no end-effector samples" in stderr


def test_export_of_a_plan_without_samples_names_the_file(tmp_path):
    plan = tmp_path / "failed.plan.json"
    plan.write_text(
        json.dumps({"format": PLAN_FORMAT, "status": "failed", "samples": None}), encoding="utf-8"
    )
    _, _, stderr = _run(["export", str(plan), "--csv", str(tmp_path / "o.csv")])
    assert str(plan) in stderr


@pytest.mark.parametrize(
    "content",
    [
        [1, 2, 3],
        {"format": PLAN_FORMAT, "samples": {"ee_position": [[0, 0, 0]]}},
    ],
    ids=["list", "samples without t"],
)
def test_export_of_a_malformed_plan_exits_2(content, tmp_path):
    plan = tmp_path / "odd.json"
    plan.write_text(json.dumps(content), encoding="utf-8")
    rc, _, stderr = _run(["export", str(plan), "--csv", str(tmp_path / "o.csv")])
    assert rc == EXIT_INVALID
    assert str(plan) in stderr


def test_console_script_export_of_a_non_plan_has_no_traceback(tmp_path):
    r = subprocess.run(
        [str(CONSOLE), "export", str(RETRIEVAL), "--csv", str(tmp_path / "o.csv")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == EXIT_INVALID
    assert "Traceback" not in r.stdout + r.stderr
    assert "not a plan file" in r.stderr and str(RETRIEVAL) in r.stderr
