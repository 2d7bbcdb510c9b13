"""The verifier's table of checks (``verify._CHECKS``) covers every check of ``CHECK_NAMES`` once,
the collision check (run last, as it also measures the clearance) apart."""

from __future__ import annotations

from planner_core import verify as verify_mod


def test_the_table_of_checks_names_every_check_once():
    names = [name for name, _ in verify_mod._CHECKS] + ["collision"]
    assert len(names) == len(set(names))
    assert set(names) == set(verify_mod.CHECK_NAMES)


def test_each_step_of_the_table_is_documented():
    for name, step in verify_mod._CHECKS:
        assert step.__name__ == f"_check_{name}"
        assert step.__doc__, name
    assert verify_mod._check_collision.__doc__
