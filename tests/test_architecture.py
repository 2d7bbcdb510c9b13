"""The planning library never depends on the front end."""

import ast
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
CORE = REPO / "planner_core"


def test_planner_core_sources_import_no_viser_or_studio():
    for path in CORE.glob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module]
            for n in names:
                assert n.split(".")[0] not in ("viser", "studio"), f"{path.name} imports {n}"


def test_planning_a_scene_loads_no_viser():
    code = (
        "import sys; from planner_core.pipeline import plan; "
        "from planner_core.scene import load_scene; "
        f"plan(load_scene({str(CORE.parent / 'scenes' / 'aerial_retrieval.json')!r})); "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('viser', 'studio')]; print(bad); "
        "sys.exit(1 if bad else 0)"
    )
    # a deadline: in a fresh clone this may be the first plan, compiling every numba kernel
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr


def test_the_package_exposes_the_entry_point():
    import planner_core

    scene = planner_core.load_scene(CORE.parent / "scenes" / "aerial_retrieval.json")
    assert isinstance(scene, planner_core.Scene)
    assert planner_core.Params().alpha == 3.0
    from planner_core.pipeline import plan

    assert isinstance(plan(scene), planner_core.Plan)


def test_exit_codes_and_point_words_have_one_home():
    """errors.py defines the exit codes and the point format of messages; nothing else does."""
    homes: dict[str, list[str]] = {"EXIT_OK": [], "_fmt": []}
    for path in [*CORE.glob("*.py"), *(CORE.parent / "studio").glob("*.py")]:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Assign):
                for t in node.targets:
                    for n in ast.walk(t):
                        if isinstance(n, ast.Name) and n.id == "EXIT_OK":
                            homes["EXIT_OK"].append(path.name)
            elif isinstance(node, ast.FunctionDef) and node.name == "_fmt":
                body = ast.unparse(node)
                if "for x in p" in body and ":.2f" in body:  # a copy of errors.point_words
                    homes["_fmt"].append(path.name)
    assert homes == {"EXIT_OK": ["errors.py"], "_fmt": []}, homes


def test_docs_architecture_names_every_module_and_only_modules_that_exist():
    """``docs/architecture.md`` is the map of the code: each module of the two packages has its
    row, and every module a row names exists."""
    import re

    text = (REPO / "docs" / "architecture.md").read_text(encoding="utf-8")
    named = set(re.findall(r"`([a-z_]+\.py)`", text))
    have = {
        p.name
        for pkg in ("planner_core", "studio")
        for p in (REPO / pkg).glob("*.py")
        if p.name != "__init__.py"
    }
    assert not have - named, f"modules without a row in the map: {sorted(have - named)}"
    elsewhere = {p.name for d in ("tests", "scripts") for p in (REPO / d).glob("*.py")}
    assert not named - have - elsewhere, f"named but missing: {sorted(named - have - elsewhere)}"
