"""The wheel works outside the source tree (issue 13): built from a copy of the tree, installed
(not editable) into a fresh virtual environment, its ``aerial-pnp`` run from another folder.

Offline and quick (about 15 s): the wheel is built with this venv's setuptools
(``--no-build-isolation``, ``--no-index``), the new venv has no pip of its own and gets the
dependencies from this venv's site-packages through a ``.pth`` line (whose own ``.pth`` files,
among them the editable install of this tree, Python does not process from there), and the
installed package must be the one imported.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import sysconfig
import time
from pathlib import Path
from types import SimpleNamespace

import pytest

REPO = Path(__file__).resolve().parent.parent
SOURCES = ("pyproject.toml", "README.md", "planner_core", "studio", "scenes")


def _run(cmd, **kw) -> subprocess.CompletedProcess:
    # A deadline, not a speed test: an installed wheel compiles every numba kernel on its first
    # plan (tens of seconds of CPU), which took over 120 s at load 10 on two cores.
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600, **kw)
    assert r.returncode == 0, f"{cmd}: exit {r.returncode}\n{r.stdout}\n{r.stderr}"
    return r


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> SimpleNamespace:
    root = tmp_path_factory.mktemp("wheel")
    src = root / "src"
    for name in SOURCES:
        path = REPO / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            src.mkdir(exist_ok=True)
            shutil.copy2(path, src / name)
    t0 = time.perf_counter()
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            "-q",
            "-w",
            root / "dist",
            src,
        ]
    )
    (wheel,) = (root / "dist").glob("aerial_pnp_studio-*.whl")
    venv = root / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv])
    python = venv / "bin" / "python"
    purelib = Path(
        _run(
            [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]
        ).stdout.strip()
    )
    (purelib / "_project_dependencies.pth").write_text(
        sysconfig.get_paths()["purelib"] + "\n", encoding="utf-8"
    )
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            python,
            "install",
            "--no-deps",
            "--no-index",
            "-q",
            wheel,
        ]
    )
    elsewhere = root / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["AERIAL_PNP_SCENES"] = str(root / "user-scenes")
    return SimpleNamespace(
        bin=venv / "bin",
        python=python,
        purelib=purelib,
        cwd=elsewhere,
        env=env,
        wheel=wheel,
        install_s=time.perf_counter() - t0,
    )


def _cli(installed, *args) -> subprocess.CompletedProcess:
    return _run([installed.bin / "aerial-pnp", *args], cwd=installed.cwd, env=installed.env)


def test_the_wheel_holds_the_scenes(installed):
    import zipfile

    names = zipfile.ZipFile(installed.wheel).namelist()
    bundled = sorted(p.name for p in (REPO / "scenes").glob("*.json"))
    assert bundled and all(f"planner_core/scenes/{n}" in names for n in bundled)
    meshes = sorted(
        p.relative_to(REPO / "scenes").as_posix() for p in (REPO / "scenes").rglob("*.stl")
    )
    assert "meshes/rack.stl" in meshes and all(f"planner_core/scenes/{n}" in names for n in meshes)
    assert not any(n.startswith(("scenes/", "tests/")) for n in names)
    assert installed.install_s < 30


def test_the_installed_package_is_imported_not_the_tree(installed):
    r = _run(
        [
            installed.python,
            "-c",
            "import planner_core, studio, planner_core.bundled as b; "
            "print(planner_core.__file__); print(studio.__file__); print(b.bundled_scenes_dir())",
        ],
        cwd=installed.cwd,
        env=installed.env,
    )
    lines = [Path(x) for x in r.stdout.split()]
    assert all(p.is_relative_to(installed.purelib) for p in lines), r.stdout
    assert lines[2] == installed.purelib / "planner_core" / "scenes"


def test_version_check_and_plan_a_bundled_scene_from_another_folder(installed):
    from planner_core import __version__

    assert _cli(installed, "--version").stdout.strip() == f"aerial-pnp {__version__}"
    r = _cli(installed, "check", "aerial_transport")
    assert r.stdout.startswith("aerial_transport: valid (2 tasks")
    r = _cli(installed, "check", "rack_pick")  # its mesh is package data beside it
    assert r.stdout.startswith("rack_pick: valid (1 tasks, 1 obstacles")
    r = _cli(installed, "plan", "yawed_pick.json", "--out", "-", "-q")
    plan = json.loads(r.stdout)
    assert plan["format"] == "aerial-pnp/plan@1" and plan["status"] == "ok"
    assert "Yawed pick" in r.stderr  # the summary goes to standard error when the plan takes stdout


def test_the_studio_serves_its_default_scene_from_another_folder(installed):
    import threading

    proc = subprocess.Popen(
        [str(installed.bin / "aerial-pnp"), "studio", "--port", "0"],
        cwd=installed.cwd,
        env=installed.env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    timer = threading.Timer(
        60, proc.kill
    )  # a studio that never says it serves fails the test, not the suite
    timer.start()
    scene = installed.purelib / "planner_core" / "scenes" / "aerial_transport.json"
    seen = []
    try:
        for line in proc.stdout:  # "aerial-pnp studio: SCENE on URL (Ctrl-C stops)" once it serves
            seen.append(line)
            if line.startswith("aerial-pnp studio: ") and " on http://" in line:
                break
        assert f"aerial-pnp studio: {scene} on http://" in "".join(seen), "".join(seen)
    finally:
        timer.cancel()
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
