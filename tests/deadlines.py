"""Deadlines of the tests' waits [s]: the longest a wait may take before the test fails. They are
not speed tests; each wait ends as soon as its condition holds."""

FIRST_PLAN_DEADLINE_S = 600.0
"""A new studio's first plan: its planning process may compile every numba kernel first (a fresh
clone), which took over 120 s at load 12."""
