"""Mesh obstacles: the planner sees a mesh as its conservative cover of boxes (planner_core.meshes,
``Scene.planning_boxes``), the verifier measures the mesh itself (planner_core.verify_mesh), and the
bundled rack scene (scenes/rack_pick.json, scripts/make_rack_mesh.py) plans and verifies.

Meshes are made here with trimesh's primitives and written in the formats the scene reads (OBJ
keeps float64 coordinates; STL, PLY and GLB store float32).
"""

from __future__ import annotations

import json
import math
import pickle
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace as NS

import fcl
import numpy as np
import pytest
import trimesh
from cli_run import run_cli

from planner_core import limits, meshes, verify_mesh
from planner_core.params import Params
from planner_core.pipeline import plan
from planner_core.plan_cache import PlanCache, digest
from planner_core.scene import MeshObstacle, load_scene, parse_scene, scene_to_dict
from planner_core.verify import verify
from planner_core.workspace import compute_revised_workspace

REPO = Path(__file__).resolve().parent.parent
RACK = REPO / "scenes" / "rack_pick.json"
RETRIEVAL = json.loads((REPO / "scenes" / "aerial_retrieval.json").read_text(encoding="utf-8"))
WS = compute_revised_workspace()
W_MIN, W_MAX = np.array(WS.w_min, float), np.array(WS.w_max, float)


def write_mesh(path: Path, mesh: trimesh.Trimesh) -> Path:
    """``mesh`` (z up) written to ``path``, its format by suffix; a GLB turned to glTF's y up
    first."""
    if path.suffix == ".glb":
        mesh = mesh.copy()
        mesh.vertices = np.stack(
            [mesh.vertices[:, 0], mesh.vertices[:, 2], -mesh.vertices[:, 1]], axis=1
        )
    data = mesh.export(file_type=path.suffix[1:])
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def box_mesh(path: Path, size) -> Path:
    return write_mesh(path, trimesh.creation.box(extents=size))


def swapped(path: Path, name: str, size=None, yaw_deg: float | None = None) -> tuple[dict, dict]:
    """The aerial retrieval scene with obstacle ``name`` as a box (``size``, ``yaw_deg``: its own
    unless given) and the same with it as the mesh file ``path`` of that box."""
    box = json.loads(json.dumps(RETRIEVAL))
    i = [o["name"] for o in box["obstacles"]].index(name)
    o = box["obstacles"][i]
    o["size"] = list(size or o["size"])
    o["yaw_deg"] = o["yaw_deg"] if yaw_deg is None else yaw_deg
    box_mesh(path, o["size"])
    mesh = json.loads(json.dumps(box))
    mesh["obstacles"][i] = {
        "name": name,
        "mesh": str(path),
        "position": o["center"],
        "yaw_deg": o["yaw_deg"],
        "kind": o["kind"],
    }
    return box, mesh


def path_at(p, n: int = 400) -> np.ndarray:
    """The base's positions at ``n`` equal fractions of the plan's duration (n, 3) [m]."""
    u = np.linspace(0.0, 1.0, n) * p.samples.t[-1]
    return np.stack(
        [np.interp(u, p.samples.t, p.samples.base_position[:, a]) for a in range(3)], axis=1
    )


def in_boxes(points: np.ndarray, boxes, tol: float) -> np.ndarray:
    """(k,) bool: each point (k, 3) in some box (objects with center, size, yaw), grown by
    ``tol``."""
    out = np.zeros(len(points), dtype=bool)
    for b in boxes:
        c, s = math.cos(b.yaw), math.sin(b.yaw)
        d = points - np.asarray(b.center)
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], d[:, 2]], axis=1)
        out |= np.all(np.abs(local) <= 0.5 * np.asarray(b.size) + tol, axis=1)
    return out


def surface_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Distance [m] of each point to the mesh's surface (fcl, a point against its triangles)."""
    bvh = fcl.BVHModel()
    bvh.beginModel(len(mesh.vertices), len(mesh.faces))
    bvh.addSubModel(np.asarray(mesh.vertices, float), np.asarray(mesh.faces, np.int64))
    bvh.endModel()
    tree = fcl.CollisionObject(bvh, fcl.Transform())
    point = fcl.CollisionObject(fcl.Sphere(0.0), fcl.Transform())
    out = []
    for p in points:
        point.setTranslation(np.asarray(p, float))
        out.append(fcl.distance(tree, point, fcl.DistanceRequest(), fcl.DistanceResult()))
    return np.array(out)


# --------------------------------------------------------------------------- a mesh plans as a box
@pytest.mark.parametrize("suffix, yaw_deg", [(".obj", 0.0), (".obj", 30.0)])
def test_a_mesh_box_of_whole_cells_plans_exactly_as_the_box(tmp_path, suffix, yaw_deg):
    """Edges that are multiples of the grid's cell (OBJ keeps every digit): the cover is the box
    itself, so the plan is the box's, sample for sample, at any yaw (the cover is in the mesh's
    frame)."""
    box, mesh = swapped(tmp_path / f"screen{suffix}", "screen-1", yaw_deg=yaw_deg)
    scene = parse_scene(mesh)
    assert len(scene.planning_boxes()) == len(scene.obstacles)  # one box covers the mesh
    pb, pm = plan(parse_scene(box)), plan(scene)
    assert pb.status == pm.status == "ok"
    assert pm.duration == pytest.approx(pb.duration, abs=1e-9)
    assert np.abs(path_at(pm) - path_at(pb)).max() < 1e-9
    assert pm.verification["min_clearance_m"] == pytest.approx(
        pb.verification["min_clearance_m"], abs=1e-9
    )


@pytest.mark.parametrize("suffix, yaw_deg", [(".stl", 0.0), (".ply", 0.0), (".glb", -20.0)])
def test_a_float32_mesh_box_plans_as_the_box_within_a_cell(tmp_path, suffix, yaw_deg):
    """STL, PLY and GLB round the box's corners to float32 (1e-7 m): the same status, the duration
    within 1 %, the path within a cell (the corridor's face lattice may count a point more)."""
    box, mesh = swapped(tmp_path / f"screen{suffix}", "screen-1", yaw_deg=yaw_deg)
    pb, pm = plan(parse_scene(box)), plan(parse_scene(mesh))
    assert pb.status == pm.status == "ok"
    assert pm.duration == pytest.approx(pb.duration, rel=0.01)
    assert np.abs(path_at(pm) - path_at(pb)).max() <= RETRIEVAL["resolution"]


def test_a_mesh_plans_as_its_cover_and_close_to_the_equal_box(tmp_path):
    """Edges that are not whole cells (1.75 x 0.13 x 2.45 m at 0.1 m): the planner sees the cover
    (1.8 x 0.2 x 2.5 m), so the plan is that of the cover's boxes; against the box itself, the same
    status, the duration within 10 % and the path within 0.4 m: the cover is at most a cell
    larger. (A mesh the planner missed would fly through the screen, metres from the box's path.)"""
    box, mesh = swapped(tmp_path / "screen.obj", "screen-1", size=(1.75, 0.13, 2.45), yaw_deg=20.0)
    scene = parse_scene(mesh)
    cover = json.loads(json.dumps(box))
    i = [o["name"] for o in cover["obstacles"]].index("screen-1")
    cover["obstacles"][i : i + 1] = [
        {
            "name": f"cover-{k}",
            "center": list(b.center),
            "size": list(b.size),
            "yaw_deg": b.yaw_deg,
            "kind": b.kind,
        }
        for k, b in enumerate(b for b in scene.planning_boxes() if b.name == "screen-1")
    ]
    pm, pc, pb = plan(scene), plan(parse_scene(cover)), plan(parse_scene(box))
    assert pm.status == pc.status == pb.status == "ok"
    assert pm.duration == pytest.approx(pc.duration, abs=1e-9)
    assert np.abs(path_at(pm) - path_at(pc)).max() < 1e-9
    assert pm.duration == pytest.approx(pb.duration, rel=0.10)
    assert np.abs(path_at(pm) - path_at(pb)).max() <= 0.4


# --------------------------------------------------------------------------- the cover
def _covers():
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.45)
    cylinder = trimesh.creation.cylinder(radius=0.3, height=0.9, sections=48)
    torus = trimesh.creation.torus(major_radius=0.5, minor_radius=0.12)
    rack = trimesh.load(REPO / "scenes" / "meshes" / "rack.stl", force="mesh")
    return [
        ("sphere", sphere, (1.0, 1.0, 1.0), 0.1),
        ("cylinder", cylinder, (1.0, 2.0, 0.7), 0.05),
        ("torus", torus, (1.0, 1.0, 1.0), 0.05),
        ("rack", rack, (1.0, 1.0, 1.0), 0.1),
    ]


@pytest.mark.parametrize("name, mesh, scale, h", _covers(), ids=[c[0] for c in _covers()])
def test_the_cover_contains_the_mesh_and_stays_within_a_cell_of_it(name, mesh, scale, h):
    """Every vertex, 20,000 surface points and (for the round ones) interior points are in some
    cover box (to ``TOUCH h``); every point of the cover is inside the mesh or within a cell's
    diagonal of its surface; and the cover's volume is not much more than the mesh's."""
    g = meshes.make_geometry(mesh.vertices, mesh.faces)
    assert g.closed
    c = meshes.cover(g, np.asarray(scale), h, True)
    boxes = [NS(center=ctr, size=sz, yaw=0.0) for ctr, sz in zip(c.centers, c.sizes)]
    scaled = trimesh.Trimesh(g.vertices * scale, g.faces, process=False)
    rng = np.random.default_rng(1)
    surface, _ = trimesh.sample.sample_surface(scaled, 20_000, seed=1)
    tol = meshes.TOUCH * h + 1e-12
    assert in_boxes(scaled.vertices, boxes, tol).all()
    assert in_boxes(surface, boxes, tol).all()
    inner = verify_mesh.MeshSet(
        [NS(name=name, geometry=g, scale=scale, yaw_deg=0.0, position=(0, 0, 0), solid=True)]
    )
    probe = rng.uniform(scaled.bounds[0], scaled.bounds[1], size=(4000, 3))
    inside = inner.inside(0, probe)
    assert inside.any() and in_boxes(probe[inside], boxes, tol).all()
    # every point of the cover is within a cell's diagonal of the mesh
    k = rng.integers(0, len(c.centers), 3000)
    pts = c.centers[k] + (rng.uniform(-0.5, 0.5, (3000, 3)) * c.sizes[k])
    far = ~inner.inside(0, pts)
    assert (surface_distance(scaled, pts[far]) <= math.sqrt(3.0) * h + 1e-9).all()
    ratio = float(np.prod(c.sizes, axis=1).sum()) / scaled.volume
    bound = {"sphere": 1.6, "cylinder": 1.6, "torus": 3.0, "rack": 3.0}[name]
    assert 1.0 <= ratio <= bound, ratio


def test_a_box_mesh_is_its_own_cover_and_a_surface_covers_only_its_surface():
    g = meshes.make_geometry(
        *(lambda m: (m.vertices, m.faces))(trimesh.creation.box(extents=(0.4, 0.6, 1.0)))
    )
    c = meshes.cover(g, np.ones(3), 0.1, True)
    assert (
        len(c.centers) == 1
        and np.allclose(c.sizes[0], [0.4, 0.6, 1.0])
        and np.allclose(c.centers[0], 0.0)
    )
    hollow = meshes.cover(g, np.ones(3), 0.1, False)  # its surface only: the inside is free
    assert hollow.occupied == c.occupied - 2 * 4 * 8  # the 2 x 4 x 8 cells inside are left out
    probe = np.array([[0.0, 0.0, 0.0], [0.1, 0.1, 0.3]])
    assert not in_boxes(
        probe, [NS(center=x, size=s, yaw=0.0) for x, s in zip(hollow.centers, hollow.sizes)], 0.0
    ).any()


def test_the_cover_of_a_yawed_scaled_mesh_holds_its_world_vertices(tmp_path):
    """The world boxes: the cover turned by the yaw and moved to the position, named after the
    mesh."""
    path = write_mesh(
        tmp_path / "thing.obj", trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    )
    d = json.loads(json.dumps(RETRIEVAL))
    d["obstacles"].append(
        {
            "name": "thing",
            "mesh": str(path),
            "position": [1.5, 1.0, 1.0],
            "yaw_deg": 37.0,
            "scale": [1.5, 0.7, 1.2],
        }
    )
    scene = parse_scene(d)
    cover = [b for b in scene.planning_boxes() if b.name == "thing"]
    assert len(cover) > 1 and all(b.yaw_deg == 37.0 for b in cover)
    assert in_boxes(scene.obstacles[-1].world_vertices(), cover, 1e-9).all()
    assert [b.name for b in scene.planning_boxes()][: len(RETRIEVAL["obstacles"])] == [
        o["name"] for o in RETRIEVAL["obstacles"]
    ]


# --------------------------------------------------------------------------- refused mesh files
def _scene_with(tmp_path: Path, **mesh) -> Path:
    d = json.loads(RACK.read_text(encoding="utf-8"))
    d["obstacles"][0].update(mesh)
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(d), encoding="utf-8")
    return path


def _refused(path: Path, *words: str, command: str = "check") -> str:
    argv = [command, str(path)] + (
        ["--out", str(path.parent / "plan.json")] if command == "plan" else []
    )
    rc, _, err = run_cli(argv)
    lines = err.strip().splitlines()
    assert rc == 2 and "Traceback" not in err, err
    assert len(lines) == 1 and str(path) in lines[0], err
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


def _open_box(path: Path) -> Path:
    m = trimesh.creation.box(extents=(0.5, 0.5, 0.5))
    m.update_faces(np.arange(len(m.faces) - 1))  # one triangle less: a hole
    return write_mesh(path, m)


def _file(path: Path, content: bytes | str) -> Path:
    path.write_bytes(content.encode() if isinstance(content, str) else content)
    return path


def _folder(path: Path) -> Path:
    path.mkdir()
    return path


BAD_FILES = {
    "missing": (lambda p: p / "nowhere.stl", ["file not found"]),
    "empty": (lambda p: _file(p / "empty.stl", b""), ["empty file"]),
    "not a mesh": (
        lambda p: _file(p / "notes.stl", "shopping list\n" * 30),
        ["holds no triangles"],
    ),
    "damaged ply": (
        lambda p: _file(p / "broken.ply", "ply\nformat nonsense\n"),
        ["not a readable PLY file"],
    ),
    "not watertight": (
        lambda p: _open_box(p / "open.stl"),
        ["not watertight", "in one face only", '"solid": false'],
    ),
    "folder": (lambda p: _folder(p / "folder.obj"), ["not a regular file"]),
    "other format": (
        lambda p: _file(p / "model.dae", "<COLLADA/>"),
        ["unsupported mesh format '.dae'"],
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_bad_mesh_file_is_refused_naming_the_file(tmp_path, case):
    make, words = BAD_FILES[case]
    mesh = make(tmp_path)
    line = _refused(_scene_with(tmp_path, mesh=mesh.name), "obstacles[0].mesh", *words)
    assert str(tmp_path / mesh.name) in line


@pytest.mark.parametrize("command", ["check", "plan"])
def test_a_mesh_beyond_the_limits_is_refused(tmp_path, monkeypatch, command):
    rack = REPO / "scenes" / "meshes" / "rack.stl"
    monkeypatch.setattr(limits, "MAX_MESH_BYTES", rack.stat().st_size - 1)
    _refused(
        _scene_with(tmp_path, mesh=str(rack)), str(rack), "bytes, beyond the limit", command=command
    )
    monkeypatch.undo()
    monkeypatch.setattr(limits, "MAX_MESH_FACES", 83)
    big = write_mesh(
        tmp_path / "big.stl", trimesh.load(rack, force="mesh")
    )  # a new file: not read before
    _refused(
        _scene_with(tmp_path, mesh=big.name),
        "84 triangles, beyond the limit of 83",
        command=command,
    )


def test_a_mesh_too_large_for_the_room_or_its_cover_is_refused(tmp_path, monkeypatch):
    rack = str(REPO / "scenes" / "meshes" / "rack.stl")
    _refused(
        _scene_with(tmp_path, mesh=rack, scale=1000.0),
        "obstacles[0].scale",
        "beyond the limit of 2,000 m",
    )
    _refused(
        _scene_with(tmp_path, mesh=rack, scale=[60.0, 60.0, 1.0]),
        "obstacles[0].mesh",
        "lattice",
        "beyond the cap",
    )
    _refused(_scene_with(tmp_path, mesh=rack, scale=0.0), "obstacles[0].scale", "more than 0")
    _refused(
        _scene_with(tmp_path, mesh=rack, scale=[1.0, 2.0]), "obstacles[0].scale", "three numbers"
    )
    _refused(
        _scene_with(tmp_path, mesh=rack, position=[0.0, 9.0, 0.0]),
        "obstacles[0].position",
        "outside bounds",
    )
    monkeypatch.setattr(limits, "MAX_COVER_BOXES", 12)  # the rack's cover is 13 boxes
    _refused(_scene_with(tmp_path, mesh=rack), "obstacles[0].mesh", "more than 12")


def test_a_changed_mesh_file_is_refused_by_its_digest(tmp_path):
    """A scene (or plan) that states the mesh's digest is refused once the file holds another
    mesh."""
    path = box_mesh(tmp_path / "crate.obj", (0.4, 0.4, 0.4))
    scene = _scene_with(tmp_path, mesh="crate.obj", position=[1.5, 1.5, 0.2])
    stated = scene_to_dict(load_scene(scene))
    assert stated["obstacles"][0]["digest"] == meshes.read_mesh(str(path)).digest
    scene.write_text(json.dumps(stated), encoding="utf-8")
    assert run_cli(["check", str(scene)])[0] == 0
    box_mesh(path, (0.4, 0.4, 0.5))
    _refused(scene, "obstacles[0].digest", "holds another mesh", "changed since")


# --------------------------------------------------------------------------- the verifier
PARAMS = Params()
R_PSI = np.eye(3)
TOP = np.array([0.5 * (W_MIN + W_MAX)[0], 0.5 * (W_MIN + W_MAX)[1], W_MAX[2] - 0.03])


def hover(obstacles: list[dict], near: bool) -> dict:
    """The verifier's report on five samples of a base at rest at (0, 0, 1), the arm retracted:
    the flying sphere (the manipulation comes later), or (``near``) the real shape throughout."""
    t = np.arange(5) * 0.01
    p = np.array([0.0, 0.0, 1.0])
    n = len(t)
    zeros = np.zeros((n, 3))
    samples = NS(
        dt=0.01,
        t=t,
        base_position=np.tile(p, (n, 1)),
        base_velocity=zeros,
        base_acceleration=zeros,
        base_yaw=np.zeros(n),
        ee_position=np.tile(p + TOP, (n, 1)),
        ee_velocity=zeros,
        ee_acceleration=zeros,
        phase=(),
    )
    t_B = 0.03 if near else 1.0
    manip = NS(
        index=0,
        kind="pick",
        position=p + TOP,
        yaw=0.0,
        t_B=t_B,
        t_G=t_B,
        t_grip=0.0,
        t_retracted=t_B + 0.01,
        t_approach=0.0 if near else None,
        t_depart=None,
    )
    corridor = [
        NS(
            A=np.vstack([np.eye(3), -np.eye(3)]),
            b=np.concatenate([p + 0.1, 0.1 - p]),
            t_start=0.0,
            t_end=0.04,
            kind="moving",
        )
    ]
    scene = parse_scene(
        {
            "bounds": {"min": [-5.0, -5.0, 0.0], "max": [5.0, 5.0, 4.0]},
            "start": list(p),
            "obstacles": obstacles,
        }
    )
    return verify(scene, PARAMS, W_MIN, W_MAX, samples, [manip], corridor)


def _crate(tmp_path: Path, size, name="crate.obj") -> str:
    return str(box_mesh(tmp_path / name, size))


@pytest.mark.parametrize("near", [False, True], ids=["sphere", "real shape"])
def test_the_verifier_measures_a_mesh_as_the_equal_box(tmp_path, near):
    """At random poses a box mesh and the equal box give the same clearance (the cylinder to fcl's
    GJK tolerance, the rest exactly), whichever model is nearest."""
    rng = np.random.default_rng(7)
    path = _crate(tmp_path, (0.6, 0.3, 0.4))
    for _ in range(6):
        c = rng.uniform([-1.2, -1.2, 0.3], [1.2, 1.2, 1.9])
        yaw = float(rng.uniform(-180, 180))
        box = hover(
            [{"name": "crate", "center": list(c), "size": [0.6, 0.3, 0.4], "yaw_deg": yaw}], near
        )
        mesh = hover([{"name": "crate", "mesh": path, "position": list(c), "yaw_deg": yaw}], near)
        a, b = box["min_clearance_m"], mesh["min_clearance_m"]
        assert (box["checks"]["collision"]["ok"], a < 0) == (
            mesh["checks"]["collision"]["ok"],
            b < 0,
        )
        if a > 0:
            assert b == pytest.approx(a, abs=5e-5 if near else 1e-9), (c, yaw)
        else:
            assert b < 0 and "'crate'" in mesh["checks"]["collision"]["detail"]


def test_the_verifier_finds_the_robot_inside_a_solid_mesh_and_not_inside_a_surface(tmp_path):
    """A 4 m closed crate around the hovering robot: its surface is 1.5 m from the flying sphere,
    but the sphere is inside the solid (2.5 m deep); as a surface only, 1.5 m clear."""
    path = _crate(tmp_path, (4.0, 4.0, 4.0))
    solid = hover([{"name": "hangar", "mesh": path, "position": [0.0, 0.0, 1.0]}], near=False)
    assert not solid["checks"]["collision"]["ok"]
    assert solid["min_clearance_m"] == pytest.approx(-2.5, abs=1e-9)
    assert "'hangar' (sphere)" in solid["checks"]["collision"]["detail"]
    near = hover([{"name": "hangar", "mesh": path, "position": [0.0, 0.0, 1.0]}], near=True)
    assert not near["checks"]["collision"]["ok"] and near["min_clearance_m"] < -1.0
    shell = hover(
        [{"name": "hangar", "mesh": path, "position": [0.0, 0.0, 1.0], "solid": False}], near=False
    )
    assert shell["checks"]["collision"]["ok"] and shell["min_clearance_m"] == pytest.approx(
        1.5, abs=1e-9
    )


def test_the_verifier_names_the_mesh_the_rotor_disk_strikes(tmp_path):
    roof = _crate(
        tmp_path, (0.3, 0.3, 0.1)
    )  # its underside 0.02 m above the base: in the disk's thickness
    report = hover([{"name": "beam", "mesh": roof, "position": [0.3, 0.0, 1.07]}], near=True)
    c = report["checks"]["collision"]
    assert (
        not c["ok"] and "'beam' (rotor disk)" in c["detail"] and report["min_clearance_m"] < -0.01
    )


def test_the_rack_plan_clears_the_mesh_by_at_least_its_cover_clearance():
    """The plan keeps off the cover; measured to the mesh (smaller: 0.04 m shelves in 0.1 m cells)
    the verifier's clearance is at least the cover's in every phase (to the cover's ``TOUCH h`` and
    fcl's cylinder tolerance), and more in flight. (Measured to the rack's bounding box, as a box
    verifier would, the plan collides.)"""
    scene = load_scene(RACK)
    p = plan(scene)
    assert p.status == "ok"
    boxes = scene_to_dict(scene)
    del boxes["mesh_dir"]
    as_cover = {
        **boxes,
        "obstacles": [
            {
                "name": f"cover-{k}",
                "center": list(b.center),
                "size": list(b.size),
                "yaw_deg": b.yaw_deg,
            }
            for k, b in enumerate(scene.planning_boxes())
        ],
    }
    rack = scene.obstacles[0]
    as_bbox = {
        **boxes,
        "obstacles": [{"name": "bbox", "center": list(rack.center), "size": list(rack.size)}],
    }

    def clearance(s):
        return verify(
            parse_scene(s),
            p.params,
            p.w_min,
            p.w_max,
            p.samples,
            p.manipulations,
            p.corridor,
            base_trajectory=p.base,
        )

    cover, bbox = clearance(as_cover), clearance(as_bbox)
    mesh = p.verification
    assert cover["ok"] and cover["min_clearance_m"] > 0.0
    assert mesh["min_clearance_m"] >= cover["min_clearance_m"] - 2e-5
    for phase in ("flying", "near_task"):
        assert (
            mesh["min_clearance_by_phase"][phase] >= cover["min_clearance_by_phase"][phase] - 2e-5
        )
    # in flight the nearest shelf edge is 0.04 m thick, its cover 0.1 m: the mesh is farther
    assert (
        mesh["min_clearance_by_phase"]["flying"] > cover["min_clearance_by_phase"]["flying"] + 0.01
    )
    assert not bbox["checks"]["collision"]["ok"]


# --------------------------------------------------------------------------- the rack scene
def test_the_rack_scene_plans_verifies_and_reads_back_from_its_plan_file(tmp_path):
    out = tmp_path / "rack.plan.json"
    rc, stdout, err = run_cli(["plan", str(RACK), "--out", str(out)])
    assert rc == 0, stdout + err
    d = json.loads(out.read_text(encoding="utf-8"))
    assert d["status"] == "ok" and d["grid"]["obstacles"] == 13  # the rack's cover
    ob = d["scene"]["obstacles"][0]
    assert ob["mesh"] == "meshes/rack.stl" and d["scene"]["mesh_dir"] == str(RACK.parent)
    assert ob["digest"] == load_scene(RACK).obstacles[0].digest
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    r = subprocess.run(
        [sys.executable, "-m", "planner_core.cli", "verify", str(out)],
        cwd=elsewhere,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0 and "verified, all 21 checks pass" in r.stdout, r.stdout + r.stderr
    # another planner's plan, the mesh beside it and no mesh_dir: found beside the plan file
    (elsewhere / "meshes").mkdir()
    (elsewhere / "meshes" / "rack.stl").write_bytes(
        (RACK.parent / "meshes" / "rack.stl").read_bytes()
    )
    del d["scene"]["mesh_dir"]
    (elsewhere / "other.json").write_text(json.dumps(d), encoding="utf-8")
    assert run_cli(["verify", str(elsewhere / "other.json")])[0] == 0
    (elsewhere / "meshes" / "rack.stl").unlink()
    rc, _, err = run_cli(["verify", str(elsewhere / "other.json")])
    assert rc == 2 and "meshes/rack.stl: file not found" in err


def test_the_rack_mesh_is_the_scripts_and_the_mcap_draws_it(tmp_path):
    """scripts/make_rack_mesh.py writes the committed file byte for byte; the MCAP export draws the
    rack as its triangles (a TriangleListPrimitive), not a cube; the CSV export reads the plan."""
    out = tmp_path / "rack.stl"
    subprocess.run(
        [sys.executable, str(REPO / "scripts" / "make_rack_mesh.py"), "--out", str(out)],
        check=True,
        capture_output=True,
        timeout=120,
    )
    assert out.read_bytes() == (REPO / "scenes" / "meshes" / "rack.stl").read_bytes()
    plan_file = tmp_path / "plan.json"
    assert run_cli(["plan", str(RACK), "--out", str(plan_file)])[0] == 0
    rc, _, err = run_cli(
        [
            "export",
            str(plan_file),
            "--mcap",
            str(tmp_path / "rack.mcap"),
            "--csv",
            str(tmp_path / "rack.csv"),
        ]
    )
    assert rc == 0, err
    from mcap.reader import make_reader

    with open(tmp_path / "rack.mcap", "rb") as f:
        (msg,) = [
            json.loads(m.data)
            for _, _, m in make_reader(f).iter_messages(topics=["/scene/obstacles"])
        ]
    (entity,) = msg["entities"]
    g = load_scene(RACK).obstacles[0]
    tri = entity["triangles"][0]
    assert entity["id"] == "obstacle/rack" and not entity["cubes"]
    assert (
        len(tri["points"]) == len(g.geometry.vertices)
        and tri["indices"] == g.geometry.faces.reshape(-1).tolist()
    )
    pts = np.array([[q["x"], q["y"], q["z"]] for q in tri["points"]])
    assert np.allclose(pts, g.world_vertices())
    assert len((tmp_path / "rack.csv").read_text().splitlines()) > 100


# ----------------------------------------------------------------------- digests and the plan cache
def _moved(scene, **change):
    d = scene_to_dict(scene)
    d["obstacles"][0].update(change)
    return parse_scene(d)


def test_the_digest_of_a_mesh_obstacle_sees_its_file_pose_and_scale(tmp_path):
    """``plan_cache.digest`` (which reads ``model_dump_json``) of the obstacle changes when it
    moves, turns, scales or its file holds another mesh under the same reference; not when
    nothing changes."""
    scene = load_scene(RACK)
    (tmp_path / "meshes").mkdir()
    write_mesh(
        tmp_path / "meshes" / "rack.stl",
        trimesh.load(REPO / "scenes" / "meshes" / "rack.stl", force="mesh").apply_scale(1.01),
    )
    changed = {
        "moved": _moved(scene, position=[0.0, 1.85, 0.0]),
        "turned": _moved(scene, yaw_deg=5.0),
        "scaled": _moved(scene, scale=[1.0, 1.0, 0.98]),
        "content": parse_scene(json.loads(RACK.read_text(encoding="utf-8")), base_dir=tmp_path),
    }
    assert changed["content"].obstacles[0].mesh == scene.obstacles[0].mesh
    assert (
        digest(_moved(scene).obstacles[0]) == digest(scene.obstacles[0]) and _moved(scene) == scene
    )
    keys = {name: digest(s.obstacles[0]) for name, s in changed.items()}
    assert len(set(keys.values()) | {digest(scene.obstacles[0])}) == 5, keys
    assert all(
        s != scene and s.model_dump_json() != scene.model_dump_json() for s in changed.values()
    )


def test_moving_the_mesh_misses_the_plan_cache_and_plans_as_from_scratch():
    scene = load_scene(RACK)
    cache = PlanCache()
    plan(scene, cache=cache)
    again = {s: v["misses"] for s, v in cache.stats().items()}
    plan(scene, cache=cache)
    assert {
        s: v["misses"] for s, v in cache.stats().items()
    } == again  # the same scene: every stage a hit
    moved = _moved(scene, position=[0.0, 1.9, 0.0])
    cached = plan(moved, cache=cache)
    misses = {s: v["misses"] - again[s] for s, v in cache.stats().items()}
    assert misses["path"] >= 1 and misses["corridor"] >= 1, misses
    fresh = plan(moved)
    assert cached.status == fresh.status == "ok" and cached.duration == fresh.duration
    assert np.array_equal(cached.samples.base_position, fresh.samples.base_position)


def test_a_mesh_scene_pickles_with_its_geometry_and_cover():
    """The studio's planning process gets the scene pickled: the geometry and the cover come
    whole."""
    scene = load_scene(RACK)
    again = pickle.loads(pickle.dumps(scene))
    assert again == scene and again.planning_boxes() == scene.planning_boxes()
    g = again.obstacles[0].geometry
    assert (
        np.array_equal(g.faces, scene.obstacles[0].geometry.faces)
        and not g.vertices.flags.writeable
    )
    assert isinstance(again.obstacles[0], MeshObstacle) and again.obstacles[0].digest == g.digest
