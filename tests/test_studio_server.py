"""The studio server without a browser: edits replan through the planner, refused edits keep the
scene, a failed plan keeps the last good one, a drag is one undo step, the port is checked, and
the ``studio`` / ``screenshot`` commands give the documented exit codes and messages."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from studio import editing
from studio.app import PortBusyError, check_port_free

REPO = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-c", "import sys; from studio.cli import main; sys.exit(main())"]
SLOW_HANDLERS = [
    sys.executable,
    "-c",
    "import signal, sys, time; install = signal.signal; "
    "signal.signal = lambda *a: (time.sleep(0.5), install(*a))[1]; "
    "from studio.cli import main; sys.exit(main())",
]
"""The command with each signal handler installed half a second late: were Ctrl-C's handler set
after the line that says the studio is up, a SIGINT sent on reading that line would always find
Python's default handler (exit 130), not only now and then under load."""


def _wait(studio):
    assert studio.wait_drawn(timeout=60), "no plan drawn in time"


def test_an_edit_replans_through_the_planner(studio):
    _wait(studio)
    n = studio.plan_counter
    assert studio.apply_edit("start", (-2.0, 0.5, 1.5))
    _wait(studio)
    assert studio.plan_counter == n + 1
    assert studio.plan.scene.start == (-2.0, 0.5, 1.5) and studio.plan.ok
    assert studio.gui.status.counter.value == studio.plan_counter
    assert studio.gui.status.status.value == studio.status_text and studio.status_text.startswith(
        "ok"
    )
    assert np.allclose(studio.gizmos.handle("start").position, (-2.0, 0.5, 1.5)), (
        "the gizmo follows the edit"
    )


@pytest.mark.parametrize(
    "name,xyz,words",
    [
        ("task-0", (9.0, 0.0, 1.0), "tasks[0].position"),
        ("nobody", (0.0, 0.0, 1.0), "unknown name"),
    ],
)
def test_a_refused_edit_keeps_the_scene_and_says_why(studio, name, xyz, words):
    _wait(studio)
    before = studio.scene
    assert not studio.apply_edit(name, xyz)
    assert studio.scene is before
    assert words in studio.refusal
    _wait(studio)
    assert studio.status_text.startswith("edit refused") and words in studio.status_text
    assert "Edit refused" in studio.gui.status.details.content
    assert studio.apply_edit("end", before.end)  # an accepted edit clears the refusal
    _wait(studio)
    assert studio.refusal is None


def test_a_failed_plan_keeps_the_last_good_plan(studio):
    _wait(studio)
    good = studio.plan
    assert good.ok
    assert studio.apply_edit("block", (2.0, 0.0, 1.5))
    _wait(studio)
    try:
        assert not studio.plan.ok
        assert studio.good_plan is good and studio.shown_plan() is good
        assert studio.status_text.startswith("FAILED at")
        assert studio.drawer.node_names("base"), "the last good plan stays drawn"
        assert studio.drawer.node_names("failure"), "the offending point is marked"
    finally:
        assert studio.undo()
        _wait(studio)
    assert studio.plan.ok and studio.scene.obstacle("block").center == (0.0, 0.0, 1.4)


def test_a_drag_replans_while_moving_ends_on_the_final_state_and_is_one_undo_step(studio):
    _wait(studio)
    start, plan_before = studio.scene, studio.plan
    n = studio.plan_counter
    studio.apply_edit("block", (0.0, 0.0, 1.4), phase="start")
    k, deadline = 0, time.monotonic() + 120
    # 20 events a second, as from a mouse, for at least a second and until two plans arrived
    # during the drag (however slow the planner is under load)
    while (k < 20 or studio.plan_counter < n + 2) and time.monotonic() < deadline:
        k += 1
        studio.apply_edit("block", (0.0, 0.02 * (k % 20 + 1), 1.4), phase="update")
        time.sleep(0.05)
    studio.apply_edit("block", (0.0, 0.4, 1.4), phase="end")
    _wait(studio)
    assert studio.plan_counter >= n + 3, "plans reach the page during the drag"
    assert studio.plan_counter <= n + k + 1, "latest wins: never more plans than events"
    assert studio.plan.scene.obstacle("block").center == (0.0, 0.4, 1.4)
    after = studio.plan
    assert studio.undo()
    assert studio.scene == start
    _wait(studio)
    assert studio.plan.scene == start and studio.plan is plan_before, (
        "undo brings back the very plan"
    )
    assert studio.redo()
    _wait(studio)
    assert studio.plan is after
    assert studio.undo()
    _wait(studio)


def test_gui_edits_resize_yaw_duplicate(studio):
    _wait(studio)
    before = studio.scene
    assert studio.edit(lambda s: editing.resize(s, "block", (0.5, 1.0, 1.0)))
    assert studio.edit(lambda s: editing.set_yaw(s, "block", 15.0))
    assert not studio.edit(lambda s: editing.resize(s, "block", (0.5, -1.0, 1.0)))
    made = {}

    def dup(s):
        s2, made["name"] = editing.duplicate_obstacle(s, "block", offset=(0.0, 0.0, -0.9))
        return s2

    assert studio.edit(dup)
    _wait(studio)
    assert studio.scene.obstacle("block").size == (0.5, 1.0, 1.0)
    assert made["name"] in studio.gui.edit.obstacle.options
    assert studio.gizmos.handle(made["name"]) is not None
    studio.set_scene(before)
    _wait(studio)
    assert studio.gizmos.handle(made["name"]) is None


def test_the_no_avoidance_layer_plans_without_the_collision_loop(studio):
    _wait(studio)
    studio.set_toggle("no_avoidance", True)
    try:
        _wait(studio)
        na = studio.no_avoidance_plan
        assert na is not None and na.no_avoidance
        assert studio.drawer.node_names("no_avoidance")
    finally:
        studio.set_toggle("no_avoidance", False)


def test_the_timeline_switches_the_collision_model_at_t_approach_and_t_depart(studio):
    _wait(studio)
    p = studio.plan
    m = p.manipulations[0]
    t = p.samples.t
    before = float(t[np.searchsorted(t, m.t_approach - 1e-9) - 1])
    inside = float(t[np.searchsorted(t, m.t_approach + 1e-9)])
    after = float(t[np.searchsorted(t, m.t_depart + 1e-9)])
    try:
        for when, names, words in (
            (before, ["sphere"], "flying sphere"),
            (inside, ["disk", "polyhedron"], f"rotor disk + shape polyhedron (task-{m.index})"),
            (after, ["sphere"], "flying sphere"),
        ):
            studio.set_time(when)
            _wait(studio)
            assert studio.drawer.node_names("collision_model") == names, when
            assert studio.gui.timeline.model.value.startswith(words)
            assert studio.gui.timeline.phase.value in (
                "flying",
                "reaching",
                "gripping",
                "retracting",
            )
    finally:
        studio.set_time(0.0)
        _wait(studio)


def test_example_1_shows_the_no_avoidance_comparison_by_default(tmp_path, simple_scene):
    from studio import files
    from studio.app import StudioServer

    path = files.BUNDLED_DIR / "collision_avoidance.json"
    st = StudioServer(
        files.read_scene(path), path, scenes_dir=tmp_path, planner_process=False, autosave=False
    )
    assert st.toggles["no_avoidance"], "the scene's description mentions --no-avoidance"
    st.start("127.0.0.1", 0)
    try:
        _wait(st)
        assert (
            st.gui.layers.checkboxes["no_avoidance"].value
            and st.drawer.roots["no_avoidance"].visible
        )
        na = st.no_avoidance_plan
        assert na is not None and na.no_avoidance
        assert {"line", "stretches", "hit0"} <= set(st.drawer.node_names("no_avoidance"))
        assert "Without avoidance:** collides" in st.gui.status.details.content
        st.open_scene(simple_scene, None)  # a scene that does not ask for it: the default follows
        _wait(st)
        assert not st.toggles["no_avoidance"] and not st.gui.layers.checkboxes["no_avoidance"].value
        assert st.drawer.node_names("no_avoidance") == []
        assert st.undo()  # back to example 1: on again
        _wait(st)
        assert st.toggles["no_avoidance"] and st.drawer.node_names("no_avoidance")
        st.set_toggle("no_avoidance", False)  # set by hand: it stays as set
        st.open_scene(simple_scene, None)
        _wait(st)
        assert st.undo()
        _wait(st)
        assert not st.toggles["no_avoidance"] and not st.gui.layers.checkboxes["no_avoidance"].value
    finally:
        st.stop()


def test_a_busy_port_is_an_error_naming_it():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen()
    port = s.getsockname()[1]
    try:
        with pytest.raises(PortBusyError, match=str(port)):
            check_port_free("127.0.0.1", port)
        r = subprocess.run(
            CLI + ["studio", "--port", str(port)],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert r.returncode == 2
        assert f"port {port}" in r.stderr and "busy" in r.stderr
    finally:
        s.close()


def test_studio_command_defaults_binds_loopback_and_stops_on_ctrl_c(tmp_path):
    p = subprocess.Popen(
        SLOW_HANDLERS + ["studio", "--port", "0"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = p.stdout.readline()
        assert "aerial_transport.json" in line and "http://127.0.0.1:" in line, line
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 0, err
        assert "stopping" in out and "Traceback" not in err
    finally:
        if p.poll() is None:
            p.kill()


def test_studio_command_warns_when_not_on_loopback(simple_scene_path):
    p = subprocess.Popen(
        CLI + ["studio", str(simple_scene_path), "--host", "0.0.0.0", "--port", "0"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        p.stdout.readline()
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
        assert "WARNING" in err and "0.0.0.0" in err
    finally:
        if p.poll() is None:
            p.kill()


@pytest.mark.parametrize(
    "args,words",
    [
        (["--edit", "nobody=1,2,3"], "unknown name 'nobody'"),
        (["--edit", "block=1,2"], "three numbers"),
        (["--edit", "block=1,2,x"], "not three numbers"),
        (["--edit", "task-3=0,0,1"], "no task 'task-3'"),
        (["--edit", "start=0,0,99"], "outside bounds"),
        (["--size", "big"], "WIDTHxHEIGHT"),
    ],
)
def test_screenshot_refuses_bad_input_with_exit_2(simple_scene_path, tmp_path, args, words):
    out = tmp_path / "shot.png"
    r = subprocess.run(
        CLI + ["screenshot", str(simple_scene_path), "--out", str(out)] + args,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2, r.stderr
    assert words in r.stderr
    assert not out.exists()


def test_screenshot_without_chromium_says_how_to_install_it(simple_scene_path, tmp_path):
    env = dict(os.environ, AERIAL_PNP_CHROMIUM=str(tmp_path / "no-chromium"))
    r = subprocess.run(
        CLI + ["screenshot", str(simple_scene_path), "--out", str(tmp_path / "x.png")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )
    assert r.returncode == 2
    assert "apt-get install chromium" in r.stderr


def test_a_bad_scene_file_is_exit_2(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"bounds": {"min": [0, 0, 0], "max": [1, 1, 1]}, "start": [5, 0, 0]}')
    for cmd in (
        ["studio", str(bad), "--port", "0"],
        ["screenshot", str(bad), "--out", str(tmp_path / "x.png")],
    ):
        r = subprocess.run(CLI + cmd, cwd=REPO, capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and "start" in r.stderr, r.stderr


class _Client:
    """A browser as the notifier sees it: ``add_notification`` returns a handle or raises."""

    def __init__(self, fails: bool = False):
        self.fails, self.shown, self.removed = fails, [], 0

    def add_notification(self, title, body, auto_close_seconds=None, color=None):
        if self.fails:
            raise RuntimeError("the websocket closed")
        me = self

        class Handle:
            def remove(self):
                me.removed += 1

        self.shown.append((title, body, color))
        return Handle()


def test_a_toast_goes_to_every_browser_and_never_raises():
    from studio.notify import Notifier

    ok, gone = _Client(), _Client(fails=True)
    server = type("S", (), {"get_clients": lambda self: {1: ok, 2: gone}})()
    n = Notifier(server)
    assert n.send("Scene", "saved x.json", 3.0, color="green") == 1, (
        "the failing browser is skipped"
    )
    assert ok.shown == [("Scene", "saved x.json", "green")]
    n.send("Edit refused", "params.r_S: ...", key="refusal")
    n.send("Edit refused", "obstacles[0].size: ...", key="refusal")
    assert ok.removed == 1, "a keyed toast replaces the one before it"
    assert Notifier(None).send("Scene", "saved") == 0
    broken = type(
        "S", (), {"get_clients": lambda self: (_ for _ in ()).throw(RuntimeError("stopping"))}
    )()
    assert Notifier(broken).send("Scene", "saved") == 0


def test_the_studio_notifies_each_client_and_says_a_refusal(studio, monkeypatch):
    """viser 1.x has no server-wide ``add_notification``: the studio goes through each client's."""
    _wait(studio)
    browser = _Client()
    monkeypatch.setattr(studio.server, "get_clients", lambda: {7: browser})
    assert studio.notify("Scene", "saved somewhere", 1.0) == 1
    assert not studio.edit(lambda s: editing.resize(s, "block", (1000.0, 1.2, 1.2)))
    studio.notify_refusal()
    title, body, color = browser.shown[-1]
    assert (
        title == "Edit refused"
        and color == "red"
        and body.startswith("obstacles[0].size: 'block' would reach")
    )
    monkeypatch.setattr(studio.session, "refusal", None)


def test_an_aborted_connection_logs_nothing_and_other_handshake_failures_still_do(studio):
    import logging

    from studio.notify import (
        ABORTED_HANDSHAKE,
        WEBSOCKETS_LOGGER,
        AbortedHandshakes,
        quiet_aborted_handshakes,
    )

    _wait(studio)
    installed = [
        f for f in logging.getLogger(WEBSOCKETS_LOGGER).filters if isinstance(f, AbortedHandshakes)
    ]
    assert len(installed) == 1, "the studio's start installs the filter"
    quiet = quiet_aborted_handshakes()
    assert quiet is installed[0], "once per process"
    seen: list[logging.LogRecord] = []
    catch = logging.Handler()
    catch.emit = seen.append
    logger = logging.getLogger(WEBSOCKETS_LOGGER)
    logger.addHandler(catch)
    try:
        dropped = quiet.dropped
        for payload in (
            b"",
            b"GET / HTTP/1.1\r\nHost: x\r\n",
        ):  # closed before, and within, the request
            with socket.create_connection(("127.0.0.1", studio.port)) as s:
                s.sendall(payload)
        deadline = time.monotonic() + 30
        while quiet.dropped < dropped + 2 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert quiet.dropped == dropped + 2, "both aborted handshakes reached the filter"
        assert not [r for r in seen if r.getMessage() == ABORTED_HANDSHAKE]
    finally:
        logger.removeHandler(catch)

    def record(exc: BaseException, msg: str = ABORTED_HANDSHAKE) -> logging.LogRecord:
        try:
            raise exc
        except BaseException:
            import sys

            return logging.LogRecord(
                WEBSOCKETS_LOGGER, logging.ERROR, __file__, 1, msg, None, sys.exc_info()
            )

    def caused_by(cause: BaseException) -> BaseException:
        e = ValueError("did not receive a valid HTTP request")
        e.__cause__ = cause
        return e

    f = AbortedHandshakes()
    assert not f.filter(record(caused_by(EOFError("stream ends after 0 bytes"))))
    assert not f.filter(record(caused_by(ConnectionResetError())))
    assert f.filter(record(caused_by(ValueError("unsupported HTTP method")))), (
        "a malformed request is still logged"
    )
    assert f.filter(record(caused_by(EOFError()), "connection handler failed")), (
        "and any other message"
    )
    assert f.filter(
        logging.LogRecord(
            WEBSOCKETS_LOGGER, logging.ERROR, __file__, 1, ABORTED_HANDSHAKE, None, None
        )
    )


@pytest.mark.parametrize("n", ["0", "17"])
def test_studio_refuses_a_number_of_planners_out_of_range(n):
    r = subprocess.run(
        CLI + ["studio", "--planners", n, "--port", "0"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2 and f"--planners {n} is not from 1 to 16" in r.stderr, r.stderr
