"""Workspace and revised workspace (planner_core.workspace, paper Sec. III-B)."""

from __future__ import annotations

import functools
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull

from planner_core import workspace as ws
from planner_core.delta import DEFAULT_ARM, R_D_B
from planner_core.errors import PlanningError
from planner_core.params import PAPER_W_MAX, PAPER_W_MIN, Params

TILT = math.radians(8.0)
ARM = DEFAULT_ARM


@pytest.fixture(scope="module")
def rw() -> ws.RevisedWorkspace:
    return ws.compute_revised_workspace(ARM, TILT)


def rotation(theta: float, phi: float) -> np.ndarray:
    """Pitch theta about y, then roll phi about x, written independently of the module."""
    ct, st_, cp, sp = math.cos(theta), math.sin(theta), math.cos(phi), math.sin(phi)
    R_y = np.array([[ct, 0, st_], [0, 1, 0], [-st_, 0, ct]])
    R_x = np.array([[1, 0, 0], [0, cp, -sp], [0, sp, cp]])
    return R_y @ R_x


def tilted(tilt: float, azimuth: float) -> np.ndarray:
    """Tilt by ``tilt`` about the horizontal axis at ``azimuth``, written independently of the
    module."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(
        tilt * np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    ).as_matrix()


def module_rings(tilt: float) -> tuple[tuple[float, int], ...]:
    """The rings of tilt the module checks (``(tilt, azimuths)``): 5 % beyond the bound, and
    half."""
    return ((ws.TILT_MARGIN * tilt, ws.TILT_AZIMUTHS), (0.5 * tilt, ws.TILT_AZIMUTHS // 2))


def reachable_everywhere(points: np.ndarray, tilt: float = TILT, rings=None) -> np.ndarray:
    """Each point, rotated back into the arm frame level and at each ring's tilt towards its
    number of evenly spaced azimuths (by default the module's rings), has an IK solution."""
    ok = np.ones(len(points), dtype=bool)
    rots = [np.eye(3)] + [
        tilted(t, 2 * math.pi * k / n) for t, n in (rings or module_rings(tilt)) for k in range(n)
    ]
    for R in rots:
        p_D = (R_D_B.T @ (R.T @ points.T - np.array(ARM.p_C_B)[:, None])).T
        _, good = ARM.ik_many(p_D)
        ok &= good
    return ok


# ------------------------------------------------------------------ the result
def test_default_arm_matches_the_paper_within_2_5_cm(rw):
    # Verified at every tilt direction (the paper checks roll and pitch alone), W_R is wider in x
    # and shallower in z than the paper's box: 2.2 cm off at most.
    np.testing.assert_allclose(rw.w_min, PAPER_W_MIN, atol=0.025, rtol=0)
    np.testing.assert_allclose(rw.w_max, PAPER_W_MAX, atol=0.025, rtol=0)
    assert rw.volume == pytest.approx(float(np.prod(rw.w_max - rw.w_min)))
    assert rw.source == "arm" and rw.tilt_max == TILT


def test_verified_and_every_lattice_point_reachable(rw):
    assert rw.verified and rw.n_unreachable == 0
    n = rw.lattice_per_axis
    assert n >= 7
    pts = ws.lattice(rw.w_min, rw.w_max, n)
    assert len(pts) == n**3
    corners = rw.corners()
    assert all(any(np.allclose(c, p) for p in pts) for c in corners)  # corners are lattice points
    assert reachable_everywhere(pts).all()


def test_denser_lattice_and_random_points_also_reachable(rw):
    dense = ws.lattice(rw.w_min, rw.w_max, 13)
    rng = np.random.default_rng(7)
    inner = rw.w_min + (rw.w_max - rw.w_min) * rng.random((3000, 3))
    assert reachable_everywhere(np.vstack([dense, inner])).all()


def test_reachable_at_tilts_between_the_checked_ones(rw):
    # Eight times the azimuths and four tilt levels up to the bound, none of them checked as such.
    pts = ws.lattice(rw.w_min, rw.w_max, rw.lattice_per_axis)
    ok = reachable_everywhere(pts, rings=[(f * TILT, 128) for f in (1.0, 0.75, 0.5, 0.25)])
    assert ok.all(), f"{int((~ok).sum())} of {len(pts)} points unreachable"


def test_cuboid_inside_intersection(rw):
    corners = rw.corners()
    assert np.all(corners @ rw.A_I.T <= rw.b_I + 1e-9)
    # and inside each tilted workspace, rebuilt from W by hand (eq. W_theta_phi)
    for theta, phi in ((-TILT, 0), (TILT, 0), (0, -TILT), (0, TILT)):
        R = rotation(theta, phi)
        p_D = (R_D_B.T @ (R.T @ corners.T - np.array(ARM.p_C_B)[:, None])).T
        assert np.all(p_D @ rw.A_W.T <= rw.b_W + 1e-9)


def test_workspace_polyhedron_contains_the_samples_and_is_modest(rw):
    samples = ws.sample_workspace(ARM)
    assert np.all(samples @ rw.A_W.T <= rw.b_W + 1e-12)
    rng = np.random.default_rng(1)
    P, ok = ARM.fk_many(rng.uniform(ARM.q_min, ARM.q_max, (5000, 3)))
    assert np.all(P[ok] @ rw.A_W.T <= rw.b_W + 2e-3)  # between grid samples: within 2 mm
    assert len(rw.b_W) <= 400
    np.testing.assert_allclose(np.linalg.norm(rw.A_W, axis=1), 1.0, atol=1e-9)
    assert len(rw.b_I) == ws.TILT_AZIMUTHS * len(rw.b_W)


def test_cuboid_of_W_I_is_the_starting_box(rw):
    c, h = 0.5 * (rw.cuboid_min + rw.cuboid_max), 0.5 * (rw.cuboid_max - rw.cuboid_min)
    assert np.all(rw.A_I @ c + np.abs(rw.A_I) @ h <= rw.b_I + 1e-9)
    # the exact check only ever moved faces inside W_I; the hull's box is an upper bound on volume
    assert rw.volume <= float(np.prod(2 * h)) + 1e-12


def test_result_is_cached_and_read_only(rw):
    assert ws.compute_revised_workspace(ARM, TILT) is rw
    assert ws.compute_revised_workspace() is rw
    with pytest.raises(ValueError):
        rw.w_min[0] = 1.0


def test_to_dict_is_json(rw):
    d = json.loads(json.dumps(rw.to_dict()))
    assert d["w_min"] == pytest.approx(rw.w_min.tolist())
    assert d["verified"] is True and d["source"] == "arm"
    assert d["lattice_points"] == rw.lattice_per_axis**3
    assert d["tilt_max_deg"] == pytest.approx(8.0)
    assert len(d["intersection_polyhedron"]["A"]) == len(d["intersection_polyhedron"]["b"])


def test_computation_is_deterministic(rw):
    again = ws._revised_from_scratch(ARM, TILT, ws.LATTICE_PER_AXIS)  # bypasses both caches
    np.testing.assert_array_equal(again.w_min, rw.w_min)
    np.testing.assert_array_equal(again.w_max, rw.w_max)


# ------------------------------------------------------------------ the disk cache
@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv("AERIAL_PNP_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


def _cold(monkeypatch=None, fail=False):
    """W_R through the disk cache but not the in-process one; with ``fail`` a recomputation
    raises."""
    if fail:

        def no(*a):
            raise AssertionError("recomputed although a valid cache file exists")

        monkeypatch.setattr(ws, "_revised_from_scratch", no)
    return ws._compute_revised_workspace.__wrapped__(ARM, TILT, ws.LATTICE_PER_AXIS)


def test_disk_cache_round_trip(rw, cache_dir, monkeypatch):
    first = _cold()
    assert len(list(cache_dir.glob("revised-workspace-*.npz"))) == 1
    again = _cold(monkeypatch, fail=True)
    assert again.verified and again.source == "arm" and again.tilt_max == rw.tilt_max
    for name in ws._ARRAYS:
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name))
    with pytest.raises(ValueError):
        again.w_max[0] = 1.0  # read-only like a computed one


def test_a_cached_box_that_no_longer_passes_is_recomputed(rw, cache_dir, caplog):
    import dataclasses

    key = ws._cache_key("arm", ARM, TILT, ws.LATTICE_PER_AXIS)
    wide = dataclasses.replace(rw, w_max=rw.w_max + [0.05, 0.05, 0.0])  # beyond the arm's reach
    ws._store_cached(key, wide)
    got = _cold()
    np.testing.assert_array_equal(got.w_max, rw.w_max)
    assert "fails its lattice check" in caplog.text


def test_an_unreadable_or_foreign_cache_file_is_recomputed(rw, cache_dir, caplog, monkeypatch):
    _cold()
    (path,) = cache_dir.glob("revised-workspace-*.npz")
    path.write_bytes(b"not an npz file")
    np.testing.assert_array_equal(_cold().w_max, rw.w_max)
    assert "ignoring the cached revised workspace" in caplog.text
    # The code changed: another key, the old file is not read.
    monkeypatch.setattr(ws, "_code_hash", lambda: "another-version")
    calls = []
    real = ws._revised_from_scratch
    monkeypatch.setattr(ws, "_revised_from_scratch", lambda *a: calls.append(a) or real(*a))
    _cold()
    assert len(calls) == 1 and len(list(cache_dir.glob("revised-workspace-*.npz"))) == 2


def test_no_cache_when_off_or_unwritable(rw, tmp_path, monkeypatch):
    monkeypatch.setenv("AERIAL_PNP_CACHE", "off")
    np.testing.assert_array_equal(_cold().w_max, rw.w_max)
    (tmp_path / "a-file").write_text("x")
    monkeypatch.setenv("AERIAL_PNP_CACHE", str(tmp_path / "a-file" / "cache"))
    np.testing.assert_array_equal(_cold().w_max, rw.w_max)  # logged, not raised
    assert list(tmp_path.iterdir()) == [tmp_path / "a-file"]


def test_no_tilt_gives_a_larger_box(rw):
    level = ws.compute_revised_workspace(ARM, 0.0)
    assert level.verified
    assert level.volume > rw.volume


def test_bad_tilt_raises():
    with pytest.raises(ValueError):
        ws.compute_revised_workspace(ARM, -0.1)


# ----------------------------------------------------------- the paper preset
def test_paper_preset_reports_honestly():
    paper = ws.paper_workspace()
    np.testing.assert_array_equal(paper.w_min, PAPER_W_MIN)
    np.testing.assert_array_equal(paper.w_max, PAPER_W_MAX)
    assert paper.source == "paper" and paper.shrink_checks == 0 and paper.shrink_scale == 1.0
    pts = ws.lattice(paper.w_min, paper.w_max, paper.lattice_per_axis)
    n_bad = int((~reachable_everywhere(pts)).sum())
    assert paper.n_unreachable == n_bad
    inside = np.all(paper.corners() @ paper.A_I.T <= paper.b_I + 1e-12)
    assert paper.verified == (n_bad == 0 and inside)
    assert paper.volume == pytest.approx(0.12 * 0.12 * 0.20)


def test_paper_preset_fails_honestly_at_a_larger_tilt():
    paper = ws.paper_workspace(math.radians(15.0))
    assert not paper.verified and paper.n_unreachable > 0
    pts = ws.lattice(paper.w_min, paper.w_max, paper.lattice_per_axis)
    assert paper.n_unreachable == int((~reachable_everywhere(pts, math.radians(15.0))).sum())


def test_revised_workspace_from_params(rw):
    assert ws.revised_workspace(Params()) is rw
    assert ws.revised_workspace(Params(workspace="paper")).source == "paper"
    other = ws.revised_workspace(Params(tilt_max_deg=5.0))
    assert other.tilt_max == pytest.approx(math.radians(5.0)) and other.verified


# ------------------------------------------------------------ building blocks
def test_largest_cuboid_of_a_box_is_the_box():
    lo, hi = np.array([0.0, -1.0, 2.0]), np.array([2.0, 1.0, 5.0])
    A = np.vstack([np.eye(3), -np.eye(3)])
    b = np.concatenate([hi, -lo])
    c, h = ws.largest_cuboid(A, b)
    np.testing.assert_allclose(c - h, lo, atol=1e-5)
    np.testing.assert_allclose(c + h, hi, atol=1e-5)


def test_largest_cuboid_of_an_octahedron_is_a_cube():
    # |x| + |y| + |z| <= 1: the largest box is the cube of half-width 1/3
    A = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    c, h = ws.largest_cuboid(A, np.ones(8))
    np.testing.assert_allclose(c, 0.0, atol=1e-5)
    np.testing.assert_allclose(h, 1.0 / 3.0, atol=1e-5)


def test_largest_cuboid_of_an_empty_set_raises():
    A = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0], [0, 0, 1.0], [0, 0, -1.0]])
    with pytest.raises(PlanningError) as e:
        ws.largest_cuboid(A, np.array([-1.0, 0.0, 1.0, 1.0, 1.0, 1.0]))  # x <= -1 and x >= 0
    assert e.value.failure.stage == "workspace"


@functools.cache
def polyhedron_and_samples():
    return ws.workspace_polyhedron(ARM), ws.sample_workspace(ARM)


@settings(max_examples=100, deadline=None)
@given(st.integers(0, 10**9), st.floats(-TILT, TILT), st.booleans())
def test_tilted_workspace_contains_tilted_samples(index, angle, pitch):
    """A sampled arm point, carried into the yaw-aligned frame at a tilt, satisfies that tilt's
    rows."""
    (A_W, b_W), samples = polyhedron_and_samples()
    p_D = samples[index % len(samples)]
    theta, phi = (angle, 0.0) if pitch else (0.0, angle)
    A, b = ws.tilted_polyhedron(A_W, b_W, ARM, ws.tilt_rotation(theta, phi))
    p = rotation(theta, phi) @ (R_D_B @ p_D + np.array(ARM.p_C_B))
    assert np.all(A @ p <= b + 1e-9)


def test_merge_keeps_every_point_inside():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(400, 3))
    hull = ConvexHull(pts)
    A, b = ws.merge_facets(hull.equations, np.ones(len(hull.equations)), pts, math.radians(20.0))
    assert len(b) < len(hull.equations)
    assert np.all(pts @ A.T <= b + 1e-12)
