"""The Plan record: immutable in fact (read-only arrays, read-only accounts), typed accounts of the
verifier, phases as an enum, and a file format that did not change."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from planner_core import pipeline
from planner_core.bundled import bundled_scene
from planner_core.plan import Check, Phase, Record, Verification, plan_json
from planner_core.scene import load_scene


@pytest.fixture(scope="module")
def plan():
    return pipeline.plan(load_scene(bundled_scene("aerial_retrieval.json")))


def test_every_array_of_a_plan_is_read_only(plan):
    s = plan.samples
    arrays = [
        plan.w_min,
        plan.w_max,
        plan.waypoints,
        *plan.paths,
        s.t,
        s.base_position,
        s.ee_position,
        s.joint_angles,
        plan.base.knots,
        plan.corridor[0].A,
        plan.manipulations[0].position,
    ]
    for a in arrays:
        with pytest.raises(ValueError):
            a.flat[0] = 1.0


def test_the_verification_cannot_be_changed_behind_the_status(plan):
    v = plan.verification
    assert isinstance(v, Verification) and plan.status == "ok" and v.ok and v["ok"] is True
    with pytest.raises(TypeError):
        v["ok"] = False  # the defect: a plan "ok" whose verification said otherwise
    with pytest.raises(AttributeError):
        v.ok = False
    check = v.checks["collision"]
    assert isinstance(check, Check) and check.ok and check["ok"]
    with pytest.raises(TypeError):
        check["ok"] = False
    assert v.failed == []
    with pytest.raises(TypeError):
        plan.manipulations[0].base_choice["reason"] = "edited"


def test_records_equal_pickle_and_write_as_dicts(plan):
    r = Record({"a": 1, "b": {"c": [1, 2]}})
    assert r == {"a": 1, "b": {"c": [1, 2]}} and r.b.c == [1, 2]
    assert isinstance(r.b, Record) and r.to_dict() == {"a": 1, "b": {"c": [1, 2]}}
    assert pickle.loads(pickle.dumps(r)) == r
    back = pickle.loads(pickle.dumps(plan))
    assert isinstance(back.verification, Verification) and back.verification == plan.verification
    assert (
        json.loads(plan_json(plan.to_dict()))["verification"]["checks"]["collision"]["ok"] is True
    )


def test_phases_are_an_enum_written_as_words(plan):
    phases = set(plan.samples.phase)
    assert (
        phases <= set(Phase)
        and {Phase.FLYING, Phase.REACHING, Phase.GRIPPING, Phase.RETRACTING} <= phases
    )
    assert Phase.GRIPPING == "gripping" and str(Phase.GRIPPING) == "gripping"
    written = json.loads(plan_json(plan.to_dict()))["samples"]["phase"]
    assert set(written) == {"flying", "reaching", "gripping", "retracting"}
    assert np.count_nonzero(np.asarray(plan.samples.phase) == "gripping") > 0
