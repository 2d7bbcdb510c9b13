"""Planner parameters in the studio (studio.parameters and the server): every ``Params`` field has
a panel entry with its unit, an edit is an edit of the scene's ``params`` validated by
``parse_scene`` (invalid values refused with the message, the scene untouched), a change replans,
"reset to paper values", and undo/redo restore the exact previous scene and plan."""

from __future__ import annotations

import pytest

from planner_core.errors import SceneError
from planner_core.params import Params
from planner_core.scene import parse_scene, scene_to_dict
from studio import editing, parameters


def test_every_parameter_has_a_spec_with_its_unit():
    specs = {s.name: s for s in parameters.param_specs()}
    assert set(specs) == set(Params.model_fields)
    assert specs["base_v_max"].label == "base_v_max [m/s]"
    assert (
        specs["r_S"].unit == "m"
        and specs["t_grip"].unit == "s"
        and specs["grasp_cone_deg"].unit == "deg"
    )
    assert specs["base_a_max"].unit == "m/s^2" and specs["alpha"].unit == "1/m"
    assert specs["ee_degree"].kind == "int" and specs["workspace"].kind == "choice"
    assert specs["workspace"].options == ("arm", "paper") and specs["rotor_thickness"].unit == "m"
    grouped = [n for _, names in parameters.GROUPS for n in names]
    assert sorted(grouped) == sorted(Params.model_fields), "every field sits in one group"


def test_set_param_validates_and_keeps_defaults_out_of_the_file(simple_scene):
    s1 = parameters.set_param(simple_scene, "r_S", 0.45)
    assert s1.params == {"r_S": 0.45} and s1.planner_params().r_S == 0.45
    assert parse_scene(scene_to_dict(s1)) == s1
    s2 = parameters.set_param(s1, "ee_degree", 8.0)  # a number box gives floats
    assert s2.params["ee_degree"] == 8 and isinstance(s2.params["ee_degree"], int)
    assert parameters.set_param(s2, "r_S", 0.5).params == {"ee_degree": 8}, (
        "the paper value is no override"
    )
    assert parameters.set_param(s2, "workspace", "paper").planner_params().workspace == "paper"
    assert parameters.reset_params(s2).params == {}
    for name, bad, words in (
        ("r_S", -0.1, "params.r_S"),
        ("ee_degree", 99, "params.ee_degree"),
        ("workspace", "moon", "params.workspace"),
        ("approach_elevation_deg", 120.0, "params.approach_elevation_deg"),
    ):
        with pytest.raises(SceneError) as e:
            parameters.set_param(s2, name, bad)
        assert words in str(e.value)
    with pytest.raises(editing.EditError):
        parameters.set_param(s2, "nothing", 1.0)


def test_every_number_out_of_its_documented_range_is_refused_naming_the_range(simple_scene):
    """The ranges are Params' own (read from its fields, never written again here or in the
    studio)."""
    checked = 0
    for s in parameters.param_specs():
        if s.kind not in ("float", "int"):
            continue
        r = s.range
        assert r == parameters.range_of(s.name) and (r.lo is not None or r.hi is not None), s.name
        assert f"range: {r.words(s.unit)}" in s.hint
        for bad in ([r.hi * 10 + 1] if r.hi is not None else []) + (
            [r.lo - 1] if r.lo is not None else []
        ):
            bad = int(bad) if s.kind == "int" else float(bad)
            with pytest.raises(SceneError) as e:
                parameters.set_param(simple_scene, s.name, bad)
            assert e.value.location == f"params.{s.name}" and r.words(s.unit) in e.value.problem, (
                e.value
            )
            checked += 1
    assert checked >= 2 * 20
    with pytest.raises(SceneError) as e:
        parameters.set_param(simple_scene, "base_v_max", 1e9)
    hi = Params.model_fields["base_v_max"].metadata
    assert str(e.value).endswith(
        f"1e+09 m/s is outside its range, {parameters.range_of('base_v_max').words('m/s')}"
    )
    assert any(getattr(m, "le", None) == parameters.range_of("base_v_max").hi for m in hi)


def _wait(st):
    assert st.wait_drawn(timeout=120)


def test_a_parameter_edit_replans_is_refused_when_invalid_and_undo_restores_scene_and_plan(studio):
    _wait(studio)
    scene0, plan0 = studio.scene, studio.plan
    assert plan0.ok
    assert studio.edit(lambda s: parameters.set_param(s, "base_v_max", 0.8), "parameter")
    _wait(studio)
    plan1 = studio.plan
    assert plan1.params.base_v_max == 0.8 and plan1.duration < plan0.duration, "faster flight"
    assert studio.gui.params.fields["base_v_max"].value == 0.8
    # refused: message, scene and plan untouched, the panel shows the value in force
    scene1 = studio.scene
    assert not studio.edit(lambda s: parameters.set_param(s, "r_S", -1.0))
    assert studio.scene is scene1 and "params.r_S" in studio.refusal
    _wait(studio)
    assert (
        studio.status_text.startswith("edit refused")
        and studio.gui.params.fields["r_S"].value == 0.5
    )
    # undo / redo: the same scene and the very same plan objects
    assert studio.undo()
    _wait(studio)
    assert studio.scene == scene0 and studio.plan is plan0
    assert studio.gui.params.fields["base_v_max"].value == 0.5
    assert studio.redo()
    _wait(studio)
    assert studio.scene == scene1 and studio.plan is plan1
    # reset to paper values is one undoable edit
    assert studio.edit(parameters.reset_params)
    _wait(studio)
    assert studio.scene.params == {} and studio.plan is plan0, (
        "same scene as before: the cached plan"
    )
    assert studio.undo()
    _wait(studio)
    assert studio.scene.params == {"base_v_max": 0.8}
    studio.set_scene(scene0)
    _wait(studio)


def test_replanning_the_same_scene_deterministically_gives_an_equal_plan(studio):
    """The cache holds 64 plans; beyond it undo replans, so a replan must equal the old plan."""
    _wait(studio)
    plan0 = studio.plan
    studio.replan()  # never from the cache
    _wait(studio)
    p = studio.plan
    assert p is not plan0
    assert _without_timings(p.to_dict()) == _without_timings(plan0.to_dict())


def _without_timings(x):
    """A plan dict without its measured times (keys ending in ``_ms``): everything else is exact."""
    if isinstance(x, dict):
        return {k: _without_timings(v) for k, v in x.items() if not k.endswith("_ms")}
    if isinstance(x, list):
        return [_without_timings(v) for v in x]
    return x


def test_a_number_typed_key_by_key_is_one_undo_step(studio):
    _wait(studio)
    scene0 = studio.scene
    for v in (0.6, 0.65, 0.652):
        assert studio.edit(
            lambda s, v=v: parameters.set_param(s, "ee_v_max", v), coalesce="param:ee_v_max"
        )
    assert studio.scene.params == {"ee_v_max": 0.652}
    assert studio.undo() and studio.scene == scene0, "one step back to before the typing"
    _wait(studio)
