"""The fuzzer, bounded for CI: generated scene files against the command line's contract
(``tests/fuzz_contract.py``: exit 0, 2 or 3 only; on 2 one line naming the file and the field;
on 3 a plan file with status "failed"; every "ok" plan file passing the verifier).

About 460 cases in about a minute on two cores: derandomised (the same cases on every run, so CI
never flakes on a case nobody has seen); ``scripts/fuzz --cases N`` runs the same generators
with fresh random cases for as long as one likes.
"""

from __future__ import annotations

import json
import os

import fuzz_contract as fc
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

CI_SETTINGS = dict(
    derandomize=True,
    database=None,
    deadline=None,
    print_blob=True,
    suppress_health_check=list(HealthCheck),
)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


def _file(folder, content) -> "os.PathLike":
    p = folder / "case.json"
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(json.dumps(content), encoding="utf-8")
    return p


@settings(max_examples=150, **CI_SETTINGS)
@given(d=fc.mutated_scene())
def test_mutated_scenes_get_a_clear_answer(folder, d):
    """Bundled scenes broken in one to three fields: ``check`` answers 0 or 2 by the contract;
    what it accepts also plans by the contract (the values the planner could not afford; in CI
    not the thousands of copied boxes, which take seconds each: ``scripts/fuzz`` plans those)."""
    o = fc.run_check(_file(folder, d))
    assert not o.violations, o.violations
    if o.exit_code == 0 and len(d.get("obstacles") or ()) <= 100:
        o = fc.run_plan_in_process(d)
        assert not o.violations, o.violations


@settings(max_examples=200, **CI_SETTINGS)
@given(raw=fc.malformed_text())
def test_malformed_bytes_get_a_clear_answer(folder, raw):
    o = fc.run_check(_file(folder, raw))
    assert not o.violations, o.violations


@settings(max_examples=100, **CI_SETTINGS)
@given(d=fc.valid_scene(fast=True))
def test_random_valid_scenes_plan_by_the_contract(d):
    o = fc.run_plan_in_process(d)
    assert not o.violations, o.violations


@settings(max_examples=4, **CI_SETTINGS)
@given(d=st.one_of(fc.valid_scene(fast=True), fc.mutated_scene()))
def test_the_console_script_keeps_the_contract(folder, d):
    """The real ``aerial-pnp plan --out``, a few cases: exit code, message, plan file."""
    scene = _file(folder, d)
    out = folder / "case.plan.json"
    if out.exists():
        out.unlink()
    o = fc.run_console(scene, out)
    assert not o.violations, o.violations


@pytest.mark.parametrize(
    "kind", ["folder", "fifo", "dev-zero", "missing", "symlink-loop", "empty", "stdin"]
)
def test_files_that_are_no_scene_files(kind, tmp_path):
    p = tmp_path / "scene.json"
    if kind == "folder":
        p.mkdir()
    elif kind == "fifo":
        os.mkfifo(p)
    elif kind == "dev-zero":
        p = type(p)("/dev/zero")
    elif kind == "symlink-loop":
        p.symlink_to(p)
    elif kind == "empty":
        p.write_bytes(b"")
    elif kind == "stdin":
        p = type(p)("/dev/stdin")
    o = fc.run_check(p)
    assert o.exit_code == 2 and not o.violations, o.violations
