"""The MCAP export (planner_core.mcap_export, ``aerial-pnp export --mcap``), read back with the MCAP
reader: channels, schemas, message counts, the decoded content against the plan, bad input."""

from __future__ import annotations

import io
import json
import math
import os
import pty
import stat
import subprocess
from pathlib import Path

import numpy as np
import pytest
from cli_run import run_cli
from mcap.reader import make_reader
from scipy.spatial.transform import Rotation

from planner_core import pipeline, scene
from planner_core.cli import EXIT_INVALID, EXIT_OK, main
from planner_core.frames import flatness_attitude
from planner_core.mcap_export import SCHEMAS, TOPICS, mcap_bytes, stamp
from planner_core.plan import PLAN_FORMAT, plan_json

REPO = Path(__file__).resolve().parent.parent
RETRIEVAL = REPO / "scenes" / "aerial_retrieval.json"
CONSOLE = REPO / ".venv" / "bin" / "aerial-pnp"


_run = run_cli


@pytest.fixture(scope="module")
def plan_file(tmp_path_factory) -> Path:
    p = pipeline.plan(scene.load_scene(RETRIEVAL))
    assert p.ok
    out = tmp_path_factory.mktemp("mcap") / "retrieval.plan.json"
    out.write_text(plan_json(p.to_dict()), encoding="utf-8")
    return out


@pytest.fixture(scope="module")
def plan(plan_file) -> dict:
    return json.loads(plan_file.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def exported(plan_file, tmp_path_factory):
    path = tmp_path_factory.mktemp("mcap-out") / "retrieval.mcap"
    rc, stdout, stderr = _run(["export", str(plan_file), "--mcap", str(path)])
    assert rc == EXIT_OK, stderr
    return path, stdout, stderr


def _read(data: bytes):
    """``(summary, metadata, {topic: [(log_time, publish_time, decoded message)]})``."""
    r = make_reader(io.BytesIO(data))
    by_topic: dict[str, list] = {}
    for _, channel, m in r.iter_messages(log_time_order=False):
        by_topic.setdefault(channel.topic, []).append(
            (m.log_time, m.publish_time, json.loads(m.data))
        )
    return r.get_summary(), list(r.iter_metadata()), by_topic


@pytest.fixture(scope="module")
def content(exported):
    return _read(exported[0].read_bytes())


def _matrix(q: dict) -> np.ndarray:
    return Rotation.from_quat([q["x"], q["y"], q["z"], q["w"]]).as_matrix()


def _xyz(v: dict) -> list[float]:
    return [v["x"], v["y"], v["z"]]


def _validate(value, schema: dict, where: str = "$") -> None:
    """The JSON Schema keywords the Foxglove schemas use: type, properties, required, items, oneOf
    of consts, minimum, maximum."""
    kind = schema.get("type")
    types = {
        "object": dict,
        "array": list,
        "string": str,
        "boolean": bool,
        "number": (int, float),
        "integer": int,
    }
    if kind is not None:
        assert isinstance(value, types[kind]) and (
            kind in ("boolean",) or not isinstance(value, bool)
        ), f"{where}: {value!r:.60} is not {kind}"
    if "oneOf" in schema:
        assert value in [o["const"] for o in schema["oneOf"]], (
            f"{where}: {value!r} not one of the consts"
        )
    if "minimum" in schema:
        assert value >= schema["minimum"], where
    if "maximum" in schema:
        assert value <= schema["maximum"], where
    if kind == "object":
        missing = set(schema.get("required", ())) - set(value)
        assert not missing, f"{where}: missing {sorted(missing)}"
        extra = set(value) - set(schema["properties"])
        assert not extra, f"{where}: fields outside the schema {sorted(extra)}"
        for k, v in value.items():
            _validate(v, schema["properties"][k], f"{where}.{k}")
    if kind == "array":
        for i, v in enumerate(value):
            _validate(v, schema["items"], f"{where}[{i}]")


# --------------------------------------------------------------------------- channels and counts


def test_export_reports_what_it_wrote(exported, content):
    path, stdout, stderr = exported
    summary = content[0]
    assert stderr == ""
    n = summary.statistics.message_count
    assert (
        stdout.strip() == f"{path}: {n} messages on {len(TOPICS)} channels (MCAP, Foxglove schemas)"
    )


def test_channels_schemas_and_encodings(content):
    summary = content[0]
    channels = {c.topic: c for c in summary.channels.values()}
    assert list(channels) == list(TOPICS)
    for topic, c in channels.items():
        s = summary.schemas[c.schema_id]
        assert (c.message_encoding, s.encoding, s.name) == ("json", "jsonschema", TOPICS[topic])
        assert json.loads(s.data) == SCHEMAS[s.name]
    assert {s.name for s in summary.schemas.values()} == {
        "foxglove.PoseInFrame",
        "foxglove.PosesInFrame",
        "foxglove.FrameTransforms",
        "foxglove.SceneUpdate",
    }


def test_message_counts(content, plan):
    summary, _, by_topic = content
    n = len(plan["samples"]["t"])
    counts = {
        c.topic: summary.statistics.channel_message_counts[cid]
        for cid, c in summary.channels.items()
    }
    assert counts == {
        "/base/pose": n,
        "/ee/pose": n,
        "/tf": n,
        "/paths/base": 1,
        "/paths/ee": 1,
        "/scene/obstacles": 1,
        "/scene/astar": 1,
        "/scene/corridor": len(plan["corridor"]),
        "/scene/corridor_all": 1,
    }
    assert {k: len(v) for k, v in by_topic.items()} == counts  # the statistics tell the truth
    assert summary.statistics.message_start_time == 0
    assert summary.statistics.message_end_time == stamp(plan["samples"]["t"][-1])


def test_every_message_fits_its_schema_and_times_agree(content):
    summary, _, by_topic = content
    for topic, msgs in by_topic.items():
        schema = SCHEMAS[TOPICS[topic]]
        for log_time, publish_time, m in msgs:
            _validate(m, schema, topic)
            assert log_time == publish_time
            stamps = (
                [m["timestamp"]]
                if "timestamp" in m
                else [tf["timestamp"] for tf in m.get("transforms", [])]
                + [e["timestamp"] for e in m.get("entities", [])]
            )
            assert stamps and all(s["sec"] * 10**9 + s["nsec"] == log_time for s in stamps), topic


def test_metadata_names_the_exporter_frame_and_time(content):
    (meta,) = content[1]
    assert meta.name == "aerial-pnp"
    assert meta.metadata["plan_format"] == PLAN_FORMAT and meta.metadata["status"] == "ok"
    assert "world: z up" in meta.metadata["frame"] and "ns from 0" in meta.metadata["time"]


# ------------------------------------------------------------------------- content against the plan


def test_poses_are_the_samples_with_the_flatness_attitude(content, plan):
    by_topic, s = content[2], plan["samples"]
    base, ee, tf = by_topic["/base/pose"], by_topic["/ee/pose"], by_topic["/tf"]
    first = base[0][2]
    assert first["frame_id"] == "world" and first["timestamp"] == {"sec": 0, "nsec": 0}
    assert _xyz(first["pose"]["position"]) == s["base_position"][0]
    assert [lt for lt, _, _ in base] == [stamp(t) for t in s["t"]]
    R = flatness_attitude(
        np.array(s["base_acceleration"]), np.array(s["base_yaw"]), plan["params"]["gravity"]
    )
    pb, pe = np.array(s["base_position"]), np.array(s["ee_position"])
    tilted = 0
    for k in range(0, len(s["t"]), 37):
        Rk = _matrix(base[k][2]["pose"]["orientation"])
        assert np.allclose(Rk, R[k], atol=1e-9)
        tilted += math.degrees(math.acos(min(1.0, Rk[2, 2]))) > 0.5  # not just the yaw
        assert np.allclose(_xyz(ee[k][2]["pose"]["position"]), pe[k], atol=1e-12)
        assert np.allclose(_matrix(ee[k][2]["pose"]["orientation"]), R[k], atol=1e-9)
        world_base, base_ee = tf[k][2]["transforms"]
        assert (world_base["parent_frame_id"], world_base["child_frame_id"]) == ("world", "base")
        assert (base_ee["parent_frame_id"], base_ee["child_frame_id"]) == ("base", "ee")
        assert np.allclose(_xyz(world_base["translation"]), pb[k], atol=1e-12)
        # base -> ee composed with world -> base gives the EE in the world
        assert np.allclose(
            pb[k] + _matrix(world_base["rotation"]) @ _xyz(base_ee["translation"]), pe[k], atol=1e-9
        )
    assert tilted > 3


def test_paths_hold_every_sample(content, plan):
    by_topic, s = content[2], plan["samples"]
    for topic, key in (("/paths/base", "base_position"), ("/paths/ee", "ee_position")):
        ((log_time, _, m),) = by_topic[topic]
        assert log_time == 0 and m["frame_id"] == "world"
        assert np.allclose([_xyz(p["position"]) for p in m["poses"]], s[key], atol=1e-12)
    ((_, _, astar),) = by_topic["/scene/astar"]
    assert [[_xyz(p) for p in e["lines"][0]["points"]] for e in astar["entities"]] == plan["paths"]


def test_obstacles_are_the_scene_boxes(content, plan):
    ((log_time, _, m),) = content[2]["/scene/obstacles"]
    obstacles = plan["scene"]["obstacles"]
    assert log_time == 0 and [e["id"] for e in m["entities"]] == [
        f"obstacle/{o['name']}" for o in obstacles
    ]
    for e, o in zip(m["entities"], obstacles):
        (cube,) = e["cubes"]
        assert _xyz(cube["pose"]["position"]) == pytest.approx(o["center"])
        assert _xyz(cube["size"]) == pytest.approx(o["size"])
        yaw = Rotation.from_matrix(_matrix(cube["pose"]["orientation"])).as_euler("ZYX")[0]
        assert yaw == pytest.approx(math.radians(o["yaw_deg"]), abs=1e-12)
        assert e["texts"][0]["text"] == o["name"] and e["lifetime"] == {"sec": 0, "nsec": 0}


def test_corridor_spans_are_closed_meshes_of_their_half_spaces_shown_over_their_windows(
    content, plan
):
    spans, by_topic = plan["corridor"], content[2]
    timed = by_topic["/scene/corridor"]
    ((_, _, forever),) = by_topic["/scene/corridor_all"]
    assert len(timed) == len(forever["entities"]) == len(spans)
    for i, (span, (log_time, _, m), whole) in enumerate(zip(spans, timed, forever["entities"])):
        (e,) = m["entities"]
        assert e["id"] == whole["id"] == f"corridor/{i}"
        assert log_time == stamp(span["t_start"])
        life = e["lifetime"]["sec"] * 10**9 + e["lifetime"]["nsec"]
        assert life == stamp(span["t_end"]) - stamp(span["t_start"])
        assert whole["lifetime"] == {"sec": 0, "nsec": 0} and whole["triangles"] == e["triangles"]
        (tri,) = e["triangles"]
        v = np.array([_xyz(p) for p in tri["points"]])
        faces = np.array(tri["indices"]).reshape(-1, 3)
        A, b = np.array(span["A"]), np.array(span["b"])
        assert len(v) >= 4 and np.all(A @ v.T <= b[:, None] + 1e-7)  # vertices of A x <= b
        # each vertex on at least three of the planes: a vertex of the polyhedron, not inside it
        assert np.all((np.abs(A @ v.T - b[:, None]) < 1e-7).sum(axis=0) >= 3)
        edges = {}
        for f in faces:
            for a, c in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
                edges[(a, c)] = edges.get((a, c), 0) + 1
        assert all(
            n == 1 and edges.get((c, a)) == 1 for (a, c), n in edges.items()
        )  # closed, oriented
        assert dict(item.values() for item in e["metadata"])["kind"] == span["kind"]


# ----------------------------------------------------------------------- other plans, other outputs


def _synthetic_plan(with_acceleration: bool) -> dict:
    t = np.linspace(0.0, 1.0, 11)
    yaw = 0.3 * t
    s = {
        "t": t.tolist(),
        "base_position": np.column_stack([t, 0 * t, 1 + 0 * t]).tolist(),
        "base_yaw": yaw.tolist(),
        "ee_position": np.column_stack([t, 0 * t, 0.6 + 0 * t]).tolist(),
    }
    if with_acceleration:
        s["base_acceleration"] = np.column_stack([np.ones_like(t), 0 * t, 0 * t]).tolist()
    return {"format": PLAN_FORMAT, "samples": s}


def test_a_plan_without_accelerations_gets_its_yaw_only():
    _, _, by_topic = _read(mcap_bytes(_synthetic_plan(False))[0])
    for k, (_, _, m) in enumerate(by_topic["/base/pose"]):
        assert np.allclose(
            _matrix(m["pose"]["orientation"]), Rotation.from_euler("z", 0.3 * k / 10).as_matrix()
        )
    # with them, the flatness attitude leans into the acceleration (g from the defaults: 9.81)
    _, _, by_topic = _read(mcap_bytes(_synthetic_plan(True))[0])
    r3 = _matrix(by_topic["/base/pose"][0][2]["pose"]["orientation"])[:, 2]
    assert r3 == pytest.approx(np.array([1.0, 0.0, 9.81]) / math.hypot(1.0, 9.81))
    assert (
        by_topic["/scene/obstacles"][0][2]["entities"] == [] and "/scene/corridor" not in by_topic
    )  # none


def test_an_empty_span_and_a_shape_that_is_no_box_are_left_out_with_a_warning(plan, caplog):
    d = json.loads(json.dumps(plan))
    d["corridor"][1]["b"] = [-5.0] * len(d["corridor"][1]["b"])  # no point satisfies it
    d["scene"]["obstacles"][0] = {"name": "shelf", "mesh": "shelf.stl"}
    with caplog.at_level("WARNING", "planner_core"):
        _, _, by_topic = _read(mcap_bytes(d, "odd.json")[0])
    assert [e["entities"][0]["id"] for _, _, e in by_topic["/scene/corridor"]] == [
        f"corridor/{i}" for i in range(len(plan["corridor"])) if i != 1
    ]
    assert (
        len(by_topic["/scene/obstacles"][0][2]["entities"]) == len(plan["scene"]["obstacles"]) - 1
    )
    assert [r.getMessage().split(": not")[0] for r in caplog.records] == [
        "odd.json: scene.obstacles[0]",
        "odd.json: corridor[1]",
    ]


def test_csv_and_mcap_in_one_run(plan_file, tmp_path):
    csv, mc = tmp_path / "p.csv", tmp_path / "p.mcap"
    rc, stdout, stderr = _run(["export", str(plan_file), "--csv", str(csv), "--mcap", str(mc)])
    assert rc == EXIT_OK, stderr
    lines = csv.read_text(encoding="utf-8").splitlines()
    assert lines[0].startswith("# aerial-pnp plan table") and lines[2].startswith("t,px,py,pz,")
    assert mc.read_bytes().startswith(b"\x89MCAP0\r\n")
    assert [line.split(":")[0] for line in stdout.splitlines()] == [str(csv), str(mc)]


def test_mcap_is_written_with_the_umask_and_replaced_atomically(plan_file, tmp_path):
    out = tmp_path / "p.mcap"
    old = os.umask(0o022)
    try:
        assert _run(["export", str(plan_file), "--mcap", str(out)])[0] == EXIT_OK
    finally:
        os.umask(old)
    assert stat.S_IMODE(out.stat().st_mode) == 0o644
    os.chmod(out, 0o600)
    assert _run(["export", str(plan_file), "--mcap", str(out)])[0] == EXIT_OK
    assert stat.S_IMODE(out.stat().st_mode) == 0o600  # a replaced file keeps its mode
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.mcap"]  # no temporary left


def test_mcap_dash_goes_to_stdout_never_to_a_terminal(plan_file, tmp_path):
    r = subprocess.run(
        [str(CONSOLE), "export", str(plan_file), "--mcap", "-"], capture_output=True, timeout=120
    )
    assert r.returncode == EXIT_OK, r.stderr
    summary, _, _ = _read(r.stdout)
    assert [c.topic for c in summary.channels.values()] == list(TOPICS)
    assert b"messages on" in r.stderr
    leader, follower = pty.openpty()
    try:
        r = subprocess.run(
            [str(CONSOLE), "export", str(plan_file), "--mcap", "-"],
            stdout=follower,
            stderr=subprocess.PIPE,
            timeout=120,
        )
    finally:
        os.close(leader)
        os.close(follower)
    assert r.returncode == EXIT_INVALID
    assert r.stderr.decode().strip() == (
        "aerial-pnp: --mcap -: standard output is a terminal: give a file name or redirect it"
    )


# --------------------------------------------------------------------------- bad input


def test_a_missing_plan_file_exits_2_naming_it(tmp_path):
    missing, out = tmp_path / "none.json", tmp_path / "o.mcap"
    rc, _, stderr = _run(["export", str(missing), "--mcap", str(out)])
    assert (
        rc == EXIT_INVALID
        and stderr.startswith(f"aerial-pnp: {missing}: ")
        and len(stderr.splitlines()) == 1
    )
    assert not out.exists()


def test_a_file_that_is_no_plan_exits_2_naming_it(tmp_path):
    out = tmp_path / "o.mcap"
    rc, _, stderr = _run(["export", str(RETRIEVAL), "--mcap", str(out)])  # a scene, not a plan
    assert rc == EXIT_INVALID
    assert (
        stderr.strip()
        == f"aerial-pnp: {RETRIEVAL}: format: not a plan file (expected {PLAN_FORMAT!r})"
    )
    assert not out.exists()


@pytest.mark.parametrize(
    "out,words",
    [("DIR/none/x.mcap", "does not exist"), ("DIR", "is a folder"), ("PLAN", "is the input file")],
)
def test_an_unwritable_mcap_path_exits_2_before_any_work(out, words, plan_file, tmp_path):
    path = out.replace("DIR", str(tmp_path)).replace("PLAN", str(plan_file))
    rc, _, stderr = _run(["export", str(plan_file), "--mcap", path])
    assert rc == EXIT_INVALID
    assert (
        stderr.startswith(f"aerial-pnp: --mcap {path}: ")
        and words in stderr
        and len(stderr.splitlines()) == 1
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "field,value,where",
    [
        (
            "corridor",
            [{"A": "x", "b": [1.0], "t_start": 0, "t_end": 1}],
            "corridor[0].A: not an array of numbers",
        ),
        (
            "corridor",
            [{"A": [[1, 0, 0]], "b": [1.0], "t_start": 2, "t_end": 1}],
            "corridor[0]: window",
        ),
        (
            "samples.t",
            [0.0, 0.5, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5],
            "samples.t: sample times must",
        ),
        ("samples.ee_position", None, "samples.ee_position: missing"),
    ],
)
def test_a_malformed_plan_exits_2_naming_the_field_and_writes_nothing(
    field, value, where, tmp_path
):
    d = _synthetic_plan(True)
    if field.startswith("samples."):
        d["samples"][field.split(".")[1]] = value
    else:
        d[field] = value
    p, out = tmp_path / "bad.plan.json", tmp_path / "o.mcap"
    p.write_text(json.dumps(d), encoding="utf-8")
    rc, _, stderr = _run(["export", str(p), "--mcap", str(out)])
    assert rc == EXIT_INVALID, stderr
    assert stderr.startswith(f"aerial-pnp: {p}: {where}") and len(stderr.splitlines()) == 1
    assert not out.exists()


def test_a_plan_the_mcap_refuses_leaves_no_csv_either(plan, tmp_path):
    d = {**plan, "corridor": [{**plan["corridor"][0], "b": plan["corridor"][0]["b"][:-1]}]}
    p = tmp_path / "bad.plan.json"
    p.write_text(json.dumps(d), encoding="utf-8")
    rc, _, stderr = _run(
        ["export", str(p), "--csv", str(tmp_path / "o.csv"), "--mcap", str(tmp_path / "o.mcap")]
    )
    assert rc == EXIT_INVALID
    assert (
        stderr.startswith(f"aerial-pnp: {p}: corridor[0].b: shape (")
        and len(stderr.splitlines()) == 1
    )
    assert sorted(x.name for x in tmp_path.iterdir()) == [
        "bad.plan.json"
    ]  # the CSV was fine, yet not written


@pytest.mark.parametrize(
    "argv,words",
    [
        ([], "give --csv FILE, --mcap FILE or both"),
        (["--mcap", "o.mcap", "--frame", "ned"], "apply to --csv only"),
        (["--csv", "-", "--mcap", "-"], "--csv already writes to standard output"),
    ],
)
def test_export_option_mistakes_exit_2(argv, words, plan_file, capsys):
    try:
        rc = main(["export", str(plan_file)] + argv)
    except SystemExit as e:  # argparse's own usage errors
        rc = e.code
    assert rc == EXIT_INVALID and words in capsys.readouterr().err
