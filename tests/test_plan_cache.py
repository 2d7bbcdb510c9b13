"""Incremental replanning (plan_cache): exact keys, bounded memory, and plans identical with and
without the cache over random edit sequences."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from planner_core import pipeline
from planner_core.bundled import bundled_scene
from planner_core.plan_cache import PlanCache, digest
from planner_core.scene import load_scene


# ------------------------------------------------------------------------------ digest
def test_digest_tells_apart_what_differs_and_only_that():
    a = np.arange(6.0)
    assert digest(a) == digest(a.copy())
    assert digest(a) != digest(a.reshape(2, 3))  # shape
    assert digest(a) != digest(a.astype(np.float32))  # dtype
    assert digest(1) != digest(1.0) != digest(True)  # types
    assert digest(0.0) != digest(-0.0)  # bits, not values
    assert digest(math.nan) == digest(math.nan)
    assert digest({"a": 1, "b": 2}) == digest({"b": 2, "a": 1})
    assert digest(("ab", "c")) != digest(("a", "bc"))  # lengths before contents
    with pytest.raises(TypeError):
        digest(object())


def test_the_cache_is_bounded_and_counts():
    c = PlanCache(max_entries=2)
    for k in range(3):
        assert c.get("leg", digest(k), lambda k=k: k * 10) == k * 10
    assert c.get("leg", digest(2), lambda: -1) == 20  # a hit
    assert c.get("leg", digest(0), lambda: -1) == -1  # evicted, least recently used
    assert c.stats()["leg"] == {"hits": 1, "misses": 4, "entries": 2}
    with pytest.raises(RuntimeError):
        c.get("leg", digest(9), lambda: (_ for _ in ()).throw(RuntimeError("stage failed")))
    assert len(c) == 2  # a failure is not kept


# ------------------------------------------------------------------ identical plans
def differences(a, b, where="plan", out=None) -> list[str]:
    """Every place where two plans differ, to the last bit (timings excepted)."""
    out = [] if out is None else out
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        if type(a) is not type(b):
            out.append(f"{where}: {type(a).__name__} vs {type(b).__name__}")
            return out
        for f in dataclasses.fields(a):
            if f.name != "timings_ms":
                differences(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}", out)
    elif isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        same = (
            a.shape == b.shape
            and a.dtype == b.dtype
            and (
                np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
                if a.dtype != object
                else a.tolist() == b.tolist()
            )
        )
        if not same:
            out.append(f"{where}: arrays differ")
    elif isinstance(a, Mapping) and isinstance(b, Mapping):
        if set(a) != set(b):
            out.append(f"{where}: keys {sorted(set(a) ^ set(b))}")
        for k in set(a) & set(b):
            if not str(k).endswith("_ms"):
                differences(a[k], b[k], f"{where}[{k!r}]", out)
    elif isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} vs {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            differences(x, y, f"{where}[{i}]", out)
    elif isinstance(a, float) and isinstance(b, float):
        if not (a == b or (math.isnan(a) and math.isnan(b))):
            out.append(f"{where}: {a!r} vs {b!r}")
    elif a != b:
        out.append(f"{where}: {a!r} vs {b!r}")
    return out


TRANSPORT = load_scene(bundled_scene("aerial_transport.json"))


def _moved_task(scene, k, dx, dy):
    tasks = list(scene.tasks)
    x, y, z = tasks[k].position
    tasks[k] = tasks[k].model_copy(update={"position": (x + dx, y + dy, z)})
    return scene.model_copy(update={"tasks": tuple(tasks)})


def _moved_obstacle(scene, j, dz):
    obs = list(scene.obstacles)
    x, y, z = obs[j].center
    obs[j] = obs[j].model_copy(update={"center": (x, y, z + dz)})
    return scene.model_copy(update={"obstacles": tuple(obs)})


def _with_params(scene, **update):
    return scene.model_copy(update={"params": {**(scene.params or {}), **update}})


edit = st.one_of(
    st.tuples(
        st.just("task"),
        st.integers(0, 1),
        st.sampled_from([-0.06, 0.04]),
        st.sampled_from([-0.05, 0.05]),
    ),
    st.tuples(st.just("obstacle"), st.integers(0, 8), st.sampled_from([-0.04, 0.03])),
    st.tuples(
        st.just("params"),
        st.sampled_from([("ee_v_max", 0.45), ("tau_C", 0.55), ("base_v_max", 0.45)]),
    ),
    st.tuples(st.just("undo")),
    st.tuples(st.just("avoidance")),
)


def _apply(history, e):
    scene = history[-1]
    if e[0] == "task":
        return _moved_task(scene, *e[1:])
    if e[0] == "obstacle":
        return _moved_obstacle(scene, e[1] % len(scene.obstacles), e[2])
    if e[0] == "params":
        return _with_params(scene, **dict([e[1]]))
    if e[0] == "undo":
        return history[-2] if len(history) > 1 else scene
    return scene


@settings(max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(edit, min_size=3, max_size=4))
def test_plans_with_the_cache_equal_plans_from_scratch_over_random_edits(edits):
    cache = PlanCache()
    history, avoidance = [TRANSPORT], True
    for e in [("start",)] + edits:
        if e[0] == "avoidance":
            avoidance = not avoidance
        elif e[0] != "start":
            history.append(_apply(history, e))
        cached = pipeline.plan(history[-1], avoidance=avoidance, cache=cache)
        fresh = pipeline.plan(history[-1], avoidance=avoidance)
        assert differences(cached, fresh) == [], e


def test_moving_the_second_task_reuses_the_first_leg_and_reach():
    cache = PlanCache()
    pipeline.plan(TRANSPORT, cache=cache)
    before = {s: v["hits"] for s, v in cache.stats().items()}
    moved = _moved_task(TRANSPORT, 1, 0.05, 0.0)
    cached = pipeline.plan(moved, cache=cache)
    hits = {s: v["hits"] - before[s] for s, v in cache.stats().items()}
    assert hits["path"] >= 1 and hits["corridor"] >= 1 and hits["leg"] >= 1 and hits["arm"] >= 1, (
        hits
    )
    assert differences(cached, pipeline.plan(moved)) == []


def test_the_comparison_without_avoidance_reuses_the_flight():
    scene = load_scene(bundled_scene("collision_avoidance.json"))
    cache = PlanCache()
    pipeline.plan(scene, cache=cache)
    misses = {s: v["misses"] for s, v in cache.stats().items()}
    plain = pipeline.plan(scene, avoidance=False, cache=cache)
    stats = cache.stats()
    assert all(stats[s]["misses"] == misses[s] for s in ("path", "corridor", "leg")), stats
    assert stats["arm"]["misses"] > misses["arm"]  # the arm is what differs
    assert differences(plain, pipeline.plan(scene, avoidance=False)) == []


def test_a_key_that_leaves_out_an_input_is_caught(monkeypatch):
    """The identity check can fail: a leg key blind to the parameters reuses a stale leg."""
    real = pipeline._leg_key
    monkeypatch.setattr(pipeline, "_leg_key", lambda leg, params, name: real(leg, None, name))
    cache = PlanCache()
    pipeline.plan(TRANSPORT, cache=cache)
    slower = _with_params(TRANSPORT, base_v_max=0.3)
    assert differences(pipeline.plan(slower, cache=cache), pipeline.plan(slower)) != []
