"""Plots (studio.plots) and exports (studio.exports) without a browser: the charts of a plan and
their limits, samples over a limit highlighted and the limit drawn red, the cursor series, the
verifier's failed checks as 3D markers, and the JSON, CSV and HTML exports of the server."""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json

import numpy as np
import pytest

from planner_core.export import COLUMNS
from studio import plots


@pytest.fixture(scope="module")
def plan(simple_scene):
    from planner_core.pipeline import plan as plan_scene

    p = plan_scene(simple_scene)
    assert p.ok
    return p


def test_the_charts_of_a_good_plan_stay_within_their_limits(plan):
    charts = {c.key: c for c in plots.plot_specs(plan)}
    assert list(charts) == [
        "base_velocity",
        "base_acceleration",
        "ee_velocity",
        "ee_acceleration",
        "workspace",
        "clearance",
    ]
    for c in charts.values():
        assert not c.violated and c.over_count() == 0, c.key
        assert all(len(ln.y) == len(c.t) for ln in c.lines)
        assert all(ln.color != plots.LIMIT_BAD for ln in c.lines if ln.kind == "limit")
    lim = [ln for ln in charts["base_velocity"].lines if ln.kind == "limit"]
    assert lim[0].y[0] == plan.params.base_v_max and lim[1].y[0] == -plan.params.base_v_max
    w = [ln for ln in charts["workspace"].lines if ln.label.startswith("w_")]
    assert len(w) == 6 and w[0].y[0] == pytest.approx(plan.w_min[0])
    base_clear = charts["clearance"].lines[0].y
    assert np.all(base_clear > 0) and base_clear.min() < 2.0


def test_a_violation_is_visible_in_the_chart_and_in_3d(plan):
    """The same plan judged against a tighter limit: samples over it become red points, the limit
    line turns red; a failed verifier check gives a red marker where it failed."""
    tight = plan.params.model_copy(
        update={"base_v_max": 0.6 * float(np.abs(plan.samples.base_velocity).max())}
    )
    t_bad = float(plan.samples.t[len(plan.samples.t) // 2])
    checks = dict(plan.verification["checks"])
    checks["base_velocity"] = {"ok": False, "worst": 0.1, "at_t": t_bad, "detail": "over"}
    checks["grasp_cone"] = {
        "ok": False,
        "worst": 0.1,
        "at_t": plan.manipulations[0].t_G,
        "detail": "out",
    }
    bad = dataclasses.replace(
        plan, params=tight, verification=dict(plan.verification, ok=False, checks=checks)
    )
    c = next(c for c in plots.plot_specs(bad) if c.key == "base_velocity")
    assert c.violated and c.over_count() > 10
    assert all(ln.color == plots.LIMIT_BAD for ln in c.lines if ln.kind == "limit")
    args = plots.uplot_args(c, None)
    over_series = [s for s in args["series"] if s.get("points", {}).get("show")]
    assert over_series and over_series[0]["stroke"] == plots.OVER and "VIOLATED" in args["title"]
    marks = {name: (p, t) for name, p, t in plots.violation_points(bad)}
    assert set(marks) == {"base_velocity", "grasp_cone"}
    k = int(np.searchsorted(plan.samples.t, t_bad))
    assert np.allclose(marks["base_velocity"][0], plan.samples.base_position[k])
    kg = int(np.searchsorted(plan.samples.t, plan.manipulations[0].t_G))
    assert np.allclose(marks["grasp_cone"][0], plan.samples.ee_position[kg]), (
        "arm checks mark the EE"
    )
    assert plots.violation_points(plan) == []


def test_the_cursor_is_a_vertical_series_at_the_time(plan):
    c = plots.plot_specs(plan)[0]
    a = plots.uplot_args(c, 3.0)
    x, cur = a["data"][0], a["data"][-1]
    assert len(x) <= plots.MAX_PLOT_POINTS + 3 and np.all(np.diff(x) >= 0)
    k = np.flatnonzero(np.isfinite(cur))
    assert len(k) == 2 and np.all(x[k] == 3.0)
    lo, hi = a["scales"]["y"]["range"]
    assert cur[k[0]] == lo and cur[k[1]] == hi
    vx = a["data"][1]
    assert vx[k[0]] == pytest.approx(
        np.interp(3.0, plan.samples.t, plan.samples.base_velocity[:, 0]), abs=1e-3
    )
    assert len(a["series"]) == len(a["data"]) and a["scales"]["x"]["time"] is False


def test_the_x_range_is_the_plans_own(plan):
    """Stated, not left to the page: a chart the page keeps across plans kept an earlier plan's
    x range (after an Open and its undo the cursor sat at the old duration's fraction)."""
    for c in plots.plot_specs(plan):
        x = plots.uplot_args(c, 1.0)["scales"]["x"]
        assert x["auto"] is False
        assert x["range"] == (float(plan.samples.t[0]), float(plan.samples.t[-1]))


def test_server_exports_json_csv_and_html(studio):
    assert studio.wait_drawn(timeout=60)
    name, data = studio.export("json")
    assert name.endswith(".plan.json")
    d = json.loads(data)
    assert d["format"] == "aerial-pnp/plan@1" and d["status"] == "ok"
    name, data = studio.export("csv")
    text = data.decode()
    assert text.startswith("# aerial-pnp plan table; frame ENU"), "the file states its frame"
    rows = list(csv.reader(ln for ln in io.StringIO(text) if not ln.startswith("#")))
    assert tuple(rows[0]) == tuple(COLUMNS)
    t = np.array([float(r[0]) for r in rows[1:]])
    assert np.allclose(np.diff(t), 0.01) and t[-1] >= studio.plan.duration - 1e-9
    name, data = studio.export("html")
    assert name.endswith(".html") and data.startswith(b"<!") and len(data) < 5e6
    with pytest.raises(ValueError):
        studio.export("pdf")


def test_violation_markers_are_a_layer_of_the_3d_view(studio):
    assert studio.wait_drawn(timeout=60)
    assert studio.drawer.node_names("violations") == [], "a good plan has no marker"
    try:
        studio.drawer.draw_violations([("grasp_cone", np.array([0.0, 0.0, 1.0]), 3.0)])
        names = studio.drawer.node_names("violations")
        assert len(names) == 2  # the red ball and its label
    finally:
        studio.drawer.draw_violations([])
    assert "violations" in studio.toggles and studio.gui.layers.checkboxes["violations"].value


def test_the_studio_command_takes_a_scenes_folder():
    from planner_core import cli as core_cli
    from studio.cli import _register

    args = core_cli.build_parser(extra=_register).parse_args(
        ["studio", "--scenes-dir", "/tmp/x", "--port", "0"]
    )
    assert args.scenes_dir == "/tmp/x"
    args = core_cli.build_parser(extra=_register).parse_args(["demos"])
    assert args.out == "static"


# ----------------------------------------------------------------------------- pop-out
class _Gui:
    """Enough of viser's GUI API for ``PlotPanel``: containers as contexts, charts, panels."""

    def __init__(self):
        self.inside: list[object] = []
        self.panels: list[_Window] = []

    def add_uplot(self, aspect, visible, **args):
        return _Chart(self.inside[-1], aspect, visible)

    def add_panel(self):
        self.panels.append(_Window(self))
        return self.panels[-1]


class _Container:
    def __init__(self, gui):
        self.gui = gui

    def __enter__(self):
        self.gui.inside.append(self)

    def __exit__(self, *exc):
        self.gui.inside.pop()


class _Window:
    def __init__(self, gui):
        self.gui, self.tabs, self.placed, self.removed = gui, [], None, False

    def add_tab(self, label):
        self.tabs.append((label, _Container(self.gui)))
        return self.tabs[-1][1]

    def float(self, **where):
        self.placed = where

    def remove(self):
        self.removed = True


class _Chart:
    def __init__(self, home, aspect, visible):
        self.home, self.aspect, self.visible, self.removed = home, aspect, visible, False

    def remove(self):
        self.removed = True


class _Server:
    def __init__(self):
        self.gui = _Gui()

    def atomic(self):
        return contextlib.nullcontext()


def test_the_plots_pop_out_into_a_wide_window_and_come_back(plan):
    from studio.gui_sync import ASPECTS, POPOUT_SIZE, PlotPanel

    server = _Server()
    folder = _Container(server.gui)
    panel = PlotPanel(server, folder)
    panel.set_plan(plan)
    panel.draw(1.0, force=True, playing=False, show=True)
    first = dict(panel.handles)
    assert len(first) == 6 and all(h.home is folder for h in first.values())
    assert {h.aspect for h in first.values()} == {ASPECTS[0]}
    panel.pop_out(True)
    panel.draw(1.0, force=True, playing=False, show=True)
    (window,) = server.gui.panels
    ((label, tab),) = window.tabs
    assert label == "Plots" and all(h.removed for h in first.values())
    assert all(h.home is tab and h.aspect == ASPECTS[1] for h in panel.handles.values())
    assert window.placed["width"] == POPOUT_SIZE[0] and ASPECTS[1] > ASPECTS[0], "wider"
    panel.draw(2.0, force=False, playing=False, show=True)
    assert len(server.gui.panels) == 1, "the window is made once"
    panel.pop_out(False)
    panel.draw(2.0, force=True, playing=False, show=True)
    assert window.removed and panel.window is None
    assert all(h.home is folder for h in panel.handles.values())
