"""A cold command imports only what it uses (issue 12, "cold start").

Each check runs in a fresh interpreter, so that what another test imported does not count. A
heavy import that comes back at module level (scipy.spatial 0.1-0.2 s, scipy.ndimage 0.05 s, the
suite's scene generator) fails here, not only in a benchmark.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from planner_core import cli

REPO = Path(__file__).resolve().parent.parent


def _loaded_after(code: str, watched: tuple[str, ...]) -> list[str]:
    """The modules of ``watched`` that a fresh interpreter holds after running ``code``."""
    probe = f"{code}\nimport sys\nprint(' '.join(m for m in {watched!r} if m in sys.modules))"
    r = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, cwd=REPO, timeout=600
    )
    assert r.returncode == 0, r.stderr
    return r.stdout.split()


HEAVY_UNUSED = ("scipy.spatial", "scipy.ndimage", "scipy.optimize", "trimesh", "osqp")
"""Libraries the planner needs only on some paths (a convex hull, a failed search's explanation,
a mesh obstacle, the osqp solver): importing the planner must not load them."""


def test_importing_the_planner_loads_no_library_it_uses_only_sometimes():
    code = "import planner_core.scene, planner_core.pipeline, planner_core.verify"
    assert _loaded_after(code, HEAVY_UNUSED) == []


def test_checking_a_scene_of_boxes_loads_neither_numba_nor_scipy():
    """``aerial-pnp check`` (and the studio's scene validation): a mesh obstacle's cover needs
    the compiled kernels (``mesh_kernel``), boxes do not."""
    code = "from planner_core.scene import load_scene\nload_scene('scenes/aerial_transport.json')"
    assert _loaded_after(code, ("numba", "scipy", "fcl", "trimesh")) == []


def test_parsing_a_plan_command_imports_neither_the_suite_nor_the_planner():
    watched = (
        "numpy",
        "numba",
        "pydantic",
        "planner_core.suite",
        "planner_core.scenegen",
        "planner_core.peer_ompl",
        "planner_core.scene",
    )
    code = (
        "from planner_core import cli\n"
        "args = cli.build_parser().parse_args(['plan', 'scenes/aerial_transport.json'])\n"
        "assert args.func is cli.cmd_plan"
    )
    assert _loaded_after(code, watched) == []


def test_the_suite_options_are_there_when_the_suite_command_is_parsed():
    args = cli.build_parser().parse_args(
        ["suite", "--out", "x", "--n", "3", "--ablate", "avoidance", "--peer-time", "2"]
    )
    assert (args.n, args.ablate, args.peer_time, args.func) == (
        3,
        ("avoidance",),
        2.0,
        cli.cmd_suite,
    )


@pytest.mark.parametrize("show", ["format_help", "format_usage"])
def test_the_suite_help_lists_its_options_before_any_parse(show):
    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")
    text = getattr(sub.choices["suite"], show)()
    assert "--peer-time" in text and "--max-tasks" in text


def test_a_bad_suite_option_is_still_one_line(capsys):
    with pytest.raises(SystemExit) as e:
        cli.build_parser().parse_args(["suite", "--out", "x", "--n", "many"])
    assert e.value.code == cli.EXIT_INVALID
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        "aerial-pnp: suite: argument --n: 'many' is not an integer (see aerial-pnp suite --help)"
    ]


def test_importing_the_planner_loads_no_sparse_matrices():
    """scipy.sparse (about 0.1 s of a cold start) is for the sparse QP paths only."""
    code = "import planner_core.scene, planner_core.pipeline, planner_core.verify"
    assert _loaded_after(code, ("scipy.sparse",)) == []


def test_the_plans_qps_are_set_up_and_solved_without_sparse_matrices():
    """A base leg (time scalings, infeasibility tests) and an EE window with a collision term:
    their matrices go to Clarabel as plain CSC arrays. (A whole plan still loads scipy.sparse
    through scipy.spatial, which the approach's convex hulls import.)"""
    code = (
        "import sys\n"
        "sys.path.insert(0, 'tests')\n"
        "from test_base_qp import L_TURN, P as BP\n"
        "from test_ee_trajectory import P_O, problem, P\n"
        "from planner_core.base_trajectory import solve_leg\n"
        "from planner_core.ee_trajectory import EEQP\n"
        "solve_leg(L_TURN, BP, 0.0, 'turn')\n"
        "qp = EEQP(problem(), P)\n"
        "assert qp.solve()[0].ok\n"
        "qp.set_collision_terms([1.0], [P_O + 0.1])\n"
        "assert qp.solve()[0].ok\n"
        "assert EEQP(problem(duration=1.3), P, reuse=qp).solve()[0].ok"
    )
    assert _loaded_after(code, ("scipy.sparse", "scipy")) == []


_NEW_KERNELS = """
import sys
from numba.core.registry import CPUDispatcher
from planner_core import pipeline
from planner_core.bundled import bundled_scenes_dir
from planner_core.scene import load_scene

def signatures():
    return {
        (name, k, sig)
        for name, mod in list(sys.modules.items()) if name.startswith("planner_core.")
        for k, v in vars(mod).items() if isinstance(v, CPUDispatcher)
        for sig in v.signatures
    }

pipeline.warm_up()
warm = signatures()
for n in ("collision_avoidance", "aerial_transport", "bin_pick"):
    assert pipeline.plan(load_scene(bundled_scenes_dir() / f"{n}.json")).ok
print(len(warm), sorted(f"{name}.{k}" for name, k, _ in signatures() - warm))
"""


def test_the_warm_up_loads_every_kernel_a_plan_of_boxes_calls():
    """``pipeline.warm_up`` (the studio's planning process runs it while the page loads) loads each
    compiled kernel for the very argument types a plan passes: numba compiles, or loads from its
    cache, one kernel per type signature (a read-only array is another type), so a kernel warmed
    for other types costs the first edit its load anyway."""
    r = subprocess.run(
        [sys.executable, "-c", _NEW_KERNELS], capture_output=True, text=True, cwd=REPO, timeout=600
    )
    assert r.returncode == 0, r.stderr
    count, new = r.stdout.split(" ", 1)
    assert int(count) > 5 and new.strip() == "[]", new
