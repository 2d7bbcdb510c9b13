"""``aerial-pnp verify`` against wrong plans (issue 16): each edit of the issue's table, applied by
hand to a verified plan file of aerial_retrieval, is rejected (exit 3) by the check it breaks, from
the plan file alone; the good plans verify (exit 0); a file that is not a plan is refused (exit 2).

Every command runs in-process (``cli.main``) except one real subprocess of ``.venv/bin/aerial-pnp``.
"""

from __future__ import annotations

import copy
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planner_core.cli import main
from planner_core.pipeline import plan
from planner_core.scene import load_scene
from planner_core.verify import CHECK_NAMES, verify_plan_file

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"
AERIAL_PNP = Path(sys.executable).parent / "aerial-pnp"


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> dict:
    """The verified plan of aerial_retrieval, as its file's JSON."""
    p = plan(load_scene(SCENES / "aerial_retrieval.json"))
    assert p.ok, p.failure
    path = tmp_path_factory.mktemp("plans") / "aerial_retrieval.plan.json"
    p.save(path)
    return json.loads(path.read_text())


def write(tmp_path: Path, d: dict, name: str = "plan.json") -> Path:
    path = tmp_path / name
    path.write_text(json.dumps(d, allow_nan=False))
    return path


def verify_cli(path: Path, capsys, *extra: str) -> tuple[int, str, str]:
    """``aerial-pnp verify PATH`` in-process: exit code, standard output, standard error."""
    code = main(["verify", str(path), *extra])
    out = capsys.readouterr()
    return code, out.out, out.err


def rejected_by(out: str) -> set[str]:
    """The checks a rejection names (``  name: worst ... at t = ...: detail``)."""
    return {line.split(":")[0].strip() for line in out.splitlines()[1:] if line.startswith("  ")}


def times(d: dict) -> np.ndarray:
    return np.array(d["samples"]["t"])


def arm_window(d: dict) -> tuple[float, float]:
    m = d["manipulations"][0]
    return m["t_B"], m["t_retracted"]


def assert_rejected(tmp_path: Path, d: dict, capsys, *checks: str) -> set[str]:
    code, out, _ = verify_cli(write(tmp_path, d), capsys)
    assert code == 3, out
    named = rejected_by(out)
    assert set(checks) <= named, out
    for name in named:  # each with its worst value and its time
        line = next(x for x in out.splitlines() if x.startswith(f"  {name}:"))
        assert "worst " in line
    return named


# ----------------------------------------------------------------------------- good plans
def test_the_good_plan_verifies(good, tmp_path, capsys):
    code, out, err = verify_cli(write(tmp_path, good), capsys)
    assert code == 0 and "verified, all 21 checks pass" in out and not err
    assert (
        tuple(good["verification"]["checks"]) == CHECK_NAMES
    )  # the plan's own report lists every check


@pytest.mark.parametrize("scene", sorted(p.stem for p in SCENES.glob("*.json")))
def test_every_bundled_scenes_plan_verifies_from_its_file(scene, tmp_path):
    p = plan(load_scene(SCENES / f"{scene}.json"))
    assert p.ok, p.failure
    path = tmp_path / "plan.json"
    p.save(path)
    report = verify_plan_file(path)
    assert report["ok"], {k: c["detail"] for k, c in report["checks"].items() if not c["ok"]}
    assert (
        report["checks"]["base_trajectory"]["ok"]
        and "segments" in report["checks"]["base_trajectory"]["detail"]
    )


# ----------------------------------------------------------------------- the table
@pytest.mark.parametrize("also_the_manipulation", [False, True])
def test_yaw_30_degrees_off_through_reach_grip_and_retract(
    good, tmp_path, capsys, also_the_manipulation
):
    """The samples' yaw turned 30 degrees over [t_B, t_retracted] (and, in the second case, the
    manipulation's stated yaw with it: then the task's tolerance, 0 degrees, rejects it)."""
    d = copy.deepcopy(good)
    t0, t1 = arm_window(d)
    t = times(d)
    yaw = np.array(d["samples"]["base_yaw"])
    inside = (t >= t0 - 1e-9) & (t <= t1 + 1e-9)
    yaw[inside] += math.radians(30.0)
    d["samples"]["base_yaw"] = yaw.tolist()
    if also_the_manipulation:
        d["manipulations"][0]["yaw"] += math.radians(30.0)
    assert_rejected(tmp_path, d, capsys, "yaw")
    report = verify_plan_file(tmp_path / "plan.json")
    assert report["checks"]["yaw"]["worst"] == pytest.approx(
        30.0, abs=0.01
    )  # [deg] over the tolerance


def test_ee_15_cm_below_its_top_point_while_flying(good, tmp_path, capsys):
    """For most of the flight (a second after the start to a second before the reach, and after the
    retract likewise) the EE hangs 15 cm lower: the gripper 0.64 m under the base."""
    d = copy.deepcopy(good)
    t0, t1 = arm_window(d)
    t = times(d)
    low = ((t > 1.0) & (t < t0 - 1.0)) | ((t > t1 + 1.0) & (t < t[-1] - 1.0))
    p_E = np.array(d["samples"]["ee_position"])
    p_E[low, 2] -= 0.15
    d["samples"]["ee_position"] = p_E.tolist()
    named = assert_rejected(tmp_path, d, capsys, "arm_retracted", "gripper_in_sphere")
    assert "ee_derivatives" in named  # (the drop is a jump)
    report = verify_plan_file(tmp_path / "plan.json")
    assert report["checks"]["arm_retracted"]["worst"] == pytest.approx(0.15 - 1e-4, abs=1e-5)
    assert report["checks"]["gripper_in_sphere"]["worst"] > 0.1  # past the 0.5 m sphere


@pytest.mark.parametrize("factor", [1.53, 2.0])
def test_the_plan_played_faster_with_its_stated_velocities(good, tmp_path, capsys, factor):
    """Every time divided by ``factor`` (samples, manipulations, corridor, the curve's knots), the
    stated velocities and accelerations left as they were: the positions say otherwise, and the
    speed derived from them is over the limit."""
    d = copy.deepcopy(good)
    s = d["samples"]
    s["t"] = (np.array(s["t"]) / factor).tolist()
    s["dt"] /= factor
    for m in d["manipulations"]:
        for key in (
            "t_B",
            "t_G",
            "t_grip",
            "t_retracted",
            "t_approach",
            "t_depart",
            "t_cone_reach",
            "t_cone_retract",
        ):
            if m.get(key) is not None:
                m[key] /= factor
    for c in d["corridor"]:
        c["t_start"] /= factor
        c["t_end"] /= factor
    d["base_trajectory"]["knots"] = (np.array(d["base_trajectory"]["knots"]) / factor).tolist()
    named = assert_rejected(
        tmp_path, d, capsys, "base_derivatives", "ee_derivatives", "base_velocity"
    )
    assert "base_trajectory" not in named  # the same curve, played faster: its positions agree
    report = verify_plan_file(tmp_path / "plan.json")
    v = report["checks"]["base_velocity"]
    assert "from the positions" in v["detail"] or "curve" in v["detail"]
    true_speed = 0.5 + v["worst"]
    assert true_speed == pytest.approx(
        factor * (0.5 + good["verification"]["checks"]["base_velocity"]["worst"]), rel=1e-3
    )


def test_ee_jumps_2_cm_sideways_during_the_reach(good, tmp_path, capsys):
    d = copy.deepcopy(good)
    m = d["manipulations"][0]
    k = int(np.searchsorted(times(d), 0.5 * (m["t_B"] + m["t_G"])))
    d["samples"]["ee_position"][k][0] += 0.02
    assert_rejected(tmp_path, d, capsys, "ee_derivatives")


def test_base_jumps_3_cm_during_the_grip(good, tmp_path, capsys):
    d = copy.deepcopy(good)
    m = d["manipulations"][0]
    k = int(np.searchsorted(times(d), m["t_G"] + 0.5 * m["t_grip"]))
    d["samples"]["base_position"][k][1] += 0.03
    assert_rejected(tmp_path, d, capsys, "base_derivatives", "grip_base_at_rest", "base_trajectory")


def test_jumps_with_the_stated_velocities_halved(good, tmp_path, capsys):
    """The issue's row: both jumps, and every stated velocity halved (so that the jumps' speeds do
    not show in them)."""
    d = copy.deepcopy(good)
    m = d["manipulations"][0]
    t = times(d)
    s = d["samples"]
    s["ee_position"][int(np.searchsorted(t, 0.5 * (m["t_B"] + m["t_G"])))][0] += 0.02
    s["base_position"][int(np.searchsorted(t, m["t_G"] + 0.5 * m["t_grip"]))][1] += 0.03
    for key in ("base_velocity", "ee_velocity"):
        s[key] = (0.5 * np.array(s[key])).tolist()
    assert_rejected(tmp_path, d, capsys, "base_derivatives", "ee_derivatives", "grip_base_at_rest")


def test_stated_velocities_halved_alone(good, tmp_path, capsys):
    d = copy.deepcopy(good)
    for key in ("base_velocity", "ee_velocity"):
        d["samples"][key] = (0.5 * np.array(d["samples"][key])).tolist()
    named = assert_rejected(tmp_path, d, capsys, "base_derivatives", "ee_derivatives")
    assert named == {"base_derivatives", "ee_derivatives"}


@pytest.mark.parametrize("how", ["key removed", "empty list"])
def test_the_manipulation_list_left_out(good, tmp_path, capsys, how):
    d = copy.deepcopy(good)
    if how == "key removed":
        del d["manipulations"]
    else:
        d["manipulations"] = []
    named = assert_rejected(tmp_path, d, capsys, "tasks")
    assert "arm_retracted" in named  # without a manipulation the arm must stay retracted
    detail = verify_plan_file(tmp_path / "plan.json")["checks"]["tasks"]["detail"]
    assert "0 manipulations for 1 tasks" in detail


def test_the_base_control_points_moved_half_a_metre(good, tmp_path, capsys):
    d = copy.deepcopy(good)
    d["base_trajectory"]["control_points"] = (
        np.array(d["base_trajectory"]["control_points"]) + [0.5, 0.0, 0.0]
    ).tolist()
    named = assert_rejected(tmp_path, d, capsys, "base_trajectory")
    assert named == {"base_trajectory"}  # the samples themselves are untouched
    assert verify_plan_file(tmp_path / "plan.json")["checks"]["base_trajectory"][
        "worst"
    ] == pytest.approx(0.5 - 1e-5, abs=1e-6)


# ------------------------------------------------------------------------ more wrong plans
def test_the_manipulation_moved_off_its_task(good, tmp_path, capsys):
    d = copy.deepcopy(good)
    d["manipulations"][0]["position"][0] += 0.05
    assert "tasks" in assert_rejected(tmp_path, d, capsys, "tasks", "grasp_hold")


def test_a_grip_shorter_than_the_gripper_needs(good, tmp_path, capsys):
    d = copy.deepcopy(good)
    d["manipulations"][0]["t_grip"] = 0.5
    assert_rejected(tmp_path, d, capsys, "tasks")


def test_a_plan_that_ends_elsewhere(good, tmp_path, capsys):
    """Verified against a scene whose end is 1 m away: ``--scene`` replaces the embedded one."""
    scene = copy.deepcopy(good["scene"])
    scene["end"] = [scene["end"][0] + 1.0, scene["end"][1], scene["end"][2]]
    scene_path = write(tmp_path, scene, "scene.json")
    code, out, _ = verify_cli(write(tmp_path, good), capsys, "--scene", str(scene_path))
    assert code == 3 and rejected_by(out) == {"start_end"}, out


def test_the_arm_working_while_the_base_tilts_too_far(good, tmp_path, capsys):
    """The stated accelerations of the reach turned into a 1.5 m/s^2 sideways push (9 degrees of
    tilt): rejected by the tilt bound and by the positions, which say otherwise."""
    d = copy.deepcopy(good)
    t0, t1 = arm_window(d)
    t = times(d)
    a = np.array(d["samples"]["base_acceleration"])
    a[(t >= t0) & (t <= t1)] = [1.5, 0.0, 0.0]
    d["samples"]["base_acceleration"] = a.tolist()
    assert_rejected(tmp_path, d, capsys, "tilt", "base_derivatives")


def test_json_report(good, tmp_path, capsys):
    code, out, _ = verify_cli(write(tmp_path, good), capsys, "--json")
    report = json.loads(out)
    assert code == 0 and report["ok"] and tuple(report["checks"]) == CHECK_NAMES


# ------------------------------------------------------------------------- unreadable files
@pytest.mark.parametrize(
    "content, problem",
    [
        ("{", "not JSON"),
        ("[1, 2]", "not a plan file"),
        ('{"format": "aerial-pnp/scene@1"}', "format"),
        ('{"format": "aerial-pnp/plan@1"}', "scene"),
    ],
)
def test_an_unreadable_file_exits_2_with_one_line(tmp_path, capsys, content, problem):
    path = tmp_path / "plan.json"
    path.write_text(content)
    code, out, err = verify_cli(path, capsys)
    assert code == 2 and not out
    assert len(err.strip().splitlines()) == 1 and str(path) in err and problem in err, err


def test_a_field_of_the_wrong_shape_exits_2_naming_it(good, tmp_path, capsys):
    d = copy.deepcopy(good)
    d["samples"]["base_position"][3] = [0.0, 1.0]
    code, out, err = verify_cli(write(tmp_path, d), capsys)
    assert code == 2 and "samples.base_position" in err and len(err.strip().splitlines()) == 1, err


def test_a_missing_file_exits_2(tmp_path, capsys):
    code, _, err = verify_cli(tmp_path / "nothing.json", capsys)
    assert code == 2 and "nothing.json" in err and "cannot read" in err


# --------------------------------------------------------------------------- the command
def test_the_installed_command(good, tmp_path):
    """One real process of ``aerial-pnp verify``: the good plan (0), the yawed one (3), a broken
    file (2)."""
    assert AERIAL_PNP.exists(), AERIAL_PNP
    ok = write(tmp_path, good, "good.json")
    d = copy.deepcopy(good)
    t0, t1 = arm_window(d)
    d["samples"]["base_yaw"] = [
        y + (math.radians(30.0) if t0 <= t <= t1 else 0.0)
        for t, y in zip(d["samples"]["t"], d["samples"]["base_yaw"])
    ]
    bad = write(tmp_path, d, "yawed.json")
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    runs = {
        name: subprocess.run(
            [str(AERIAL_PNP), "verify", str(path)], capture_output=True, text=True, timeout=120
        )
        for name, path in (("good", ok), ("yawed", bad), ("broken", broken))
    }
    assert runs["good"].returncode == 0, runs["good"].stderr
    assert runs["yawed"].returncode == 3 and "  yaw: worst 29.99 deg" in runs["yawed"].stdout, runs[
        "yawed"
    ].stdout
    assert runs["broken"].returncode == 2 and "broken.json" in runs["broken"].stderr


def test_a_device_or_a_folder_is_refused_without_reading_it(tmp_path):
    from planner_core.verify import PlanFileError, read_plan_file

    for path in ("/dev/zero", tmp_path):
        with pytest.raises(PlanFileError) as e:
            read_plan_file(path)
        assert "not a regular file" in str(e.value)
