"""The command line's contract on any input, and the generators that try to break it.

Shared by ``tests/test_fuzz.py`` (a bounded, derandomised run in CI) and ``scripts/fuzz`` (a
long run on demand). The contract of ``aerial-pnp check`` and ``aerial-pnp plan``:

- the exit code is 0, 2 or 3, never anything else, and nothing is printed as a traceback;
- on 2 (invalid input) standard error holds exactly one line, ``aerial-pnp: FILE: FIELD: problem``,
  the field left out only when the file as a whole is wrong (unreadable, too large, not UTF-8, not
  JSON, nested too deep, not an object);
- on 3 (planning failed) the plan file at ``--out`` has status "failed" and a failure naming one
  of the stages, in one line, and never an internal error;
- on 0 the plan file has status "ok" and passes the independent verifier *as read back from the
  file* (what a flight stack replays).

Each ``run_*`` function returns an ``Outcome`` and never raises for a broken contract: its
``violations`` say what broke, so that a long run can count them and keep the files.
"""

from __future__ import annotations

import contextlib
import inspect
import io
import json
import math
import subprocess
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace as NS

import numpy as np
from hypothesis import strategies as st

from planner_core import limits
from planner_core.cli import main
from planner_core.errors import STAGES, SceneError
from planner_core.params import Params
from planner_core.scene import load_scene, scene_to_dict

REPO = Path(__file__).resolve().parent.parent
CONSOLE = REPO / ".venv" / "bin" / "aerial-pnp"
# As ``scene_to_dict`` writes them: a mesh scene's references resolve (its absolute ``mesh_dir``)
# wherever the fuzz writes the case, so its mesh fields are what gets broken; the box scenes are
# their files exactly (the round trip is tested in test_scene.py).
BASE_SCENES = {
    p.stem: scene_to_dict(load_scene(p)) for p in sorted((REPO / "scenes").glob("*.json"))
}
FILE_LEVEL_PROBLEMS = (
    "cannot read file",
    "not UTF-8",
    "not valid JSON",
    "nested deeper",
    "must be a JSON object",
    "bytes, beyond the limit",
    "more than",
)


@dataclass
class Outcome:
    kind: str  # "check", "plan", "console"
    exit_code: int | None = None
    status: str | None = None  # the plan's, when one was made
    stage: str | None = None  # the failure's stage, when it failed
    seconds: float = 0.0
    violations: list[str] = field(default_factory=list)
    verifier_disagrees: bool = False


# ----------------------------------------------------------------------------- the contract
def message_problems(rc: int, stdout: str, stderr: str, path: Path) -> list[str]:
    """What is wrong with the output of a command that exited with ``rc`` on the file ``path``."""
    bad = []
    if rc not in (0, 2, 3):
        bad.append(f"exit code {rc}")
    if "Traceback" in stdout + stderr:
        bad.append("a traceback was printed")
    if rc == 2:
        lines = stderr.strip().splitlines()
        if len(lines) != 1:
            bad.append(f"{len(lines)} lines on stderr on exit 2: {stderr[:300]!r}")
        elif not lines[0].startswith(f"aerial-pnp: {path}: "):
            bad.append(f"the message does not start with the file: {lines[0][:300]!r}")
    return bad  # that it names the field is checked on the loader's error (``load_problem``)


def load_problem(path: Path) -> list[str]:
    """The loader's own error for ``path`` must carry the file, and a field unless the file as a
    whole is wrong."""
    from planner_core.scene import load_scene

    try:
        load_scene(path)
    except SceneError as e:
        bad = []
        if e.source != str(path):
            bad.append(f"SceneError.source {e.source!r} is not the file")
        if not e.location and not any(p in e.problem for p in FILE_LEVEL_PROBLEMS):
            bad.append(f"no field for {e.problem[:200]!r}")
        if "\n" in str(e):
            bad.append("a message of several lines")
        return bad
    except Exception as e:  # noqa: BLE001 - this is what the fuzzer looks for
        return [f"load_scene raised {type(e).__name__}: {str(e)[:200]}"]
    return []


def run_cli(argv: list[str]) -> tuple[int | None, str, str, str | None]:
    """``main(argv)`` in-process: exit code, stdout, stderr, and the exception if one escaped."""
    out, err = io.StringIO(), io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    except SystemExit as e:  # argparse
        return (e.code if isinstance(e.code, int) else 2), out.getvalue(), err.getvalue(), None
    except BaseException as e:  # noqa: BLE001
        return None, out.getvalue(), err.getvalue(), f"{type(e).__name__}: {str(e)[:300]}"
    return rc, out.getvalue(), err.getvalue(), None


def run_check(path: Path) -> Outcome:
    """``aerial-pnp check FILE`` in-process against the contract, and the loader's error itself."""
    o = Outcome("check")
    rc, stdout, stderr, escaped = run_cli(["check", str(path)])
    o.exit_code = rc
    if escaped:
        o.violations.append(f"an exception escaped: {escaped}")
        return o
    if rc not in (0, 2):
        o.violations.append(f"check exited {rc}")
    o.violations += message_problems(rc, stdout, stderr, path)
    if rc == 2:
        o.violations += load_problem(path)
    return o


def plan_file_problems(d: dict, rc: int) -> tuple[list[str], bool]:
    """What is wrong with a plan file's dict after exit ``rc``; and whether the verifier
    disagrees."""
    bad = []
    status = d.get("status")
    failure = d.get("failure")
    if rc == 0 and status != "ok":
        bad.append(f"exit 0 with status {status!r}")
    if rc in (2, 3) and status != "failed":
        bad.append(f"exit {rc} with status {status!r}")
    if status == "failed":
        if not isinstance(failure, dict) or failure.get("stage") not in STAGES:
            bad.append(f"a failed plan without a stage: {failure!r}"[:300])
        else:
            if "\n" in failure.get("reason", ""):
                bad.append("a failure reason of several lines")
            if (failure.get("details") or {}).get("internal") or "internal error" in failure.get(
                "reason", ""
            ):
                bad.append(f"internal error: {failure.get('reason', '')[:300]}")
    disagrees = False
    if status == "ok":
        report = verify_plan_dict(d)
        if not report["ok"]:
            disagrees = True
            failed = [k for k, c in report["checks"].items() if not c["ok"]]
            bad.append(
                "the verifier rejects the plan file: "
                + "; ".join(f"{k}: {report['checks'][k].get('detail', '')}" for k in failed)[:500]
            )
    return bad, disagrees


def verify_plan_dict(d: dict) -> dict:
    """The independent verifier on a plan file's content (decoded JSON), as a flight stack sees it:
    through ``verify.verify_plan_file`` (the project's own reader of plan files) where it exists."""
    import tempfile

    from planner_core import verify as verify_mod

    if hasattr(verify_mod, "verify_plan_file"):
        with tempfile.TemporaryDirectory(prefix="fuzz-plan-") as folder:
            path = Path(folder) / "plan.json"
            path.write_text(json.dumps(d), encoding="utf-8")
            return verify_mod.verify_plan_file(path)
    return _verify_plan_dict_here(d)


def _verify_plan_dict_here(d: dict) -> dict:
    """The same without ``verify_plan_file``: the samples, manipulations and corridor of the
    file."""
    from planner_core.scene import parse_scene
    from planner_core.verify import verify

    scene = parse_scene(d["scene"], "<plan file scene>")
    p = {k: v for k, v in d["params"].items() if k in Params.model_fields}
    params = Params.model_validate(p)
    s = d["samples"]

    def arr(key):
        v = s.get(key)
        return (
            None
            if v is None
            else np.array(
                [
                    [math.nan if x is None else x for x in row]
                    if isinstance(row, list)
                    else (math.nan if row is None else row)
                    for row in v
                ],
                float,
            )
        )

    samples = NS(
        t=np.array(s["t"], float),
        base_position=arr("base_position"),
        base_velocity=arr("base_velocity"),
        base_acceleration=arr("base_acceleration"),
        base_yaw=arr("base_yaw"),
        ee_position=arr("ee_position"),
        ee_velocity=arr("ee_velocity"),
        ee_acceleration=arr("ee_acceleration"),
        phase=tuple(s.get("phase") or ()),
    )
    manipulations = [
        NS(
            **{
                **m,
                "position": np.array(m["position"], float),
                "base_position": np.array(m["base_position"], float),
            }
        )
        for m in d["manipulations"]
    ]
    corridor = [
        NS(
            A=np.array(c["A"], float),
            b=np.array(c["b"], float),
            t_start=c["t_start"],
            t_end=c["t_end"],
            kind=c["kind"],
            task=c.get("task"),
            leg=c.get("leg"),
        )
        for c in d["corridor"]
    ]
    kw = {}
    if (
        "base_trajectory" in inspect.signature(verify).parameters
        and d.get("base_trajectory") is not None
    ):
        kw["base_trajectory"] = d["base_trajectory"]
    return verify(
        scene,
        params,
        np.array(d["params"]["w_min"], float),
        np.array(d["params"]["w_max"], float),
        samples,
        manipulations,
        corridor,
        **kw,
    )


def run_plan_in_process(scene_dict: dict, fast_base_helps: bool = False) -> Outcome:
    """``pipeline.plan`` on a valid scene, its plan file's text as ``Plan.save`` writes it, read
    back."""
    import time

    from planner_core.pipeline import plan
    from planner_core.plan import plan_json
    from planner_core.scene import parse_scene

    o = Outcome("plan")
    try:
        scene = parse_scene(scene_dict, "<generated>")
    except SceneError as e:
        o.exit_code = 2
        if "\n" in str(e) or (not e.location):
            o.violations.append(f"a refusal without a field: {e}")
        return o
    t0 = time.perf_counter()
    try:
        p = plan(scene)
        text = plan_json(p.to_dict())
    except BaseException as e:  # noqa: BLE001
        o.violations.append(f"plan raised {type(e).__name__}: {str(e)[:300]}")
        return o
    finally:
        o.seconds = time.perf_counter() - t0
    o.status = p.status
    o.stage = p.failure.stage if p.failure else None
    o.exit_code = 0 if p.ok else 3
    d = json.loads(text)
    bad, o.verifier_disagrees = plan_file_problems(d, o.exit_code)
    o.violations += bad
    return o


def run_console(scene_path: Path, out: Path, timeout: float = 600.0) -> Outcome:
    """The real console script: ``aerial-pnp plan SCENE --out PLAN``."""
    o = Outcome("console")
    try:
        r = subprocess.run(
            [str(CONSOLE), "plan", str(scene_path), "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=timeout,
        )
    except subprocess.TimeoutExpired:
        o.violations.append(f"no answer within {timeout:.0f} s")
        return o
    o.exit_code = r.returncode
    o.violations += message_problems(r.returncode, r.stdout, r.stderr, scene_path)
    if r.returncode in (0, 2, 3):
        if not out.exists():
            o.violations.append(f"exit {r.returncode} without a plan file")
        else:
            d = json.loads(out.read_text(encoding="utf-8"))
            o.status = d.get("status")
            o.stage = (d.get("failure") or {}).get("stage")
            bad, o.verifier_disagrees = plan_file_problems(d, r.returncode)
            o.violations += bad
    return o


# ----------------------------------------------------------------------------- malformed files
_ODD_FLOATS = [
    0.0,
    -0.0,
    5e-324,
    1e-300,
    1e-9,
    0.005,
    0.5,
    1.0,
    59.99,
    60.01,
    180.0,
    -180.0,
    999.9,
    1000.0,
    1000.0001,
    2000.0,
    2000.5,
    3600.0,
    3600.5,
    1e4,
    1e6,
    1e30,
    1e308,
    -1e308,
]
_ODD_STRINGS = [
    "",
    "x",
    "5",
    "0.5",
    "1e3",
    "NaN",
    "\ud800",
    "\udc80x",
    "a\nb",
    "tab\there",
    "\x00",
    "é",
    "x" * 101,
    "x" * 10_001,
    "pick",
    "place",
    "obstacle",
    "paper",
    "clarabel",
]

json_leaves = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.integers(10**29, 10**40),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(_ODD_FLOATS),
    st.text(max_size=12),
    st.sampled_from(_ODD_STRINGS),
)
json_values = st.recursive(
    json_leaves,
    lambda ch: st.lists(ch, max_size=4) | st.dictionaries(st.text(max_size=8), ch, max_size=4),
    max_leaves=8,
)


def _paths(d, prefix=()):
    """Every path into ``d`` (keys and indices), containers included."""
    out = [prefix] if prefix else []
    if isinstance(d, dict):
        for k, v in d.items():
            out += _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out += _paths(v, prefix + (i,))
    return out


def _get_parent(d, path):
    for k in path[:-1]:
        d = d[k]
    return d


PARAM_NAMES = list(Params.model_fields)


@st.composite
def mutated_scene(draw) -> dict:
    """A bundled scene broken in one to three places: a value replaced by any JSON value (odd
    numbers, strings, containers), a field removed or added, a list blown past its limit, a
    parameter set to anything."""
    d = json.loads(json.dumps(BASE_SCENES[draw(st.sampled_from(sorted(BASE_SCENES)))]))
    for _ in range(draw(st.integers(1, 3))):
        op = draw(
            st.sampled_from(
                [
                    "replace",
                    "replace",
                    "replace",
                    "delete",
                    "add",
                    "param",
                    "param",
                    "grow",
                    "scale",
                ]
            )
        )
        paths = _paths(d)
        if op == "param":
            if not isinstance(d.get("params"), dict):
                d["params"] = {}
            d["params"][draw(st.sampled_from(PARAM_NAMES + ["gain"]))] = draw(json_values)
        elif op == "add":
            target = d if not paths else _get_parent(d, draw(st.sampled_from(paths)) + ("x",))
            if isinstance(target, dict):
                target[draw(st.text(max_size=8))] = draw(json_values)
        elif op == "grow":
            lst = draw(st.sampled_from(["obstacles", "tasks"]))
            if isinstance(d.get(lst), list) and d[lst]:
                cap = limits.MAX_OBSTACLES if lst == "obstacles" else limits.MAX_TASKS
                n = draw(st.sampled_from([cap, cap + 1, 3 * cap]))
                proto = d[lst][0]
                d[lst] = [
                    (
                        {**proto, "name": f"g{i}"}
                        if lst == "obstacles" and isinstance(proto, dict)
                        else proto
                    )
                    for i in range(n)
                ]
        elif op == "scale" and paths:
            path = draw(st.sampled_from(paths))
            parent = _get_parent(d, path)
            v = parent[path[-1]]
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                parent[path[-1]] = v * draw(
                    st.sampled_from([-1.0, 0.0, 1e-3, 10.0, 1e3, 1e6, 1e300])
                )
        elif paths:
            path = draw(st.sampled_from(paths))
            parent = _get_parent(d, path)
            if op == "delete":
                del parent[path[-1]]
            else:
                parent[path[-1]] = draw(json_values)
    return d


@st.composite
def malformed_text(draw) -> bytes:
    """A scene file's bytes broken below JSON: truncated, a stray character, a number literal
    too long or out of range, deep nesting, NaN literals, another encoding, a surrogate escape."""
    d = (
        draw(mutated_scene())
        if draw(st.booleans())
        else BASE_SCENES[draw(st.sampled_from(sorted(BASE_SCENES)))]
    )
    text = json.dumps(d, indent=draw(st.sampled_from([None, 2])))
    op = draw(
        st.sampled_from(
            [
                "truncate",
                "insert",
                "number",
                "deep",
                "deep_field",
                "constant",
                "latin1",
                "bom",
                "surrogate",
                "empty",
                "nul",
            ]
        )
    )
    if op == "truncate":
        text = text[: draw(st.integers(0, max(0, len(text) - 1)))]
    elif op == "insert":
        i = draw(st.integers(0, len(text)))
        text = (
            text[:i]
            + draw(st.sampled_from(list('{}[]",:\\') + ["\x00", "\ufeff", "\u2028"]))
            + text[i:]
        )
    elif op == "number":
        lit = draw(
            st.sampled_from(
                [
                    "1" * 5000,
                    "-" + "9" * 31,
                    "1" * 30,
                    "1e999",
                    "-1e400",
                    "1" * 400 + ".5",
                    "0." + "0" * 5000 + "1",
                    "1e-400",
                ]
            )
        )
        text = text.replace("0.1", lit, 1) if "0.1" in text else text.replace("0", lit, 1)
    elif op == "deep":
        n = draw(st.sampled_from([31, 32, 33, 999, 1000, 5000, 100_000]))
        text = "[" * n + "]" * n
    elif op == "deep_field":
        n = draw(st.sampled_from([28, 33, 2000, 100_000]))
        text = text[:-1] + ', "title": ' + "[" * n + "]" * n + "}"
    elif op == "constant":
        text = text.replace("0.0", draw(st.sampled_from(["NaN", "Infinity", "-Infinity"])), 1)
    elif op == "surrogate":
        text = text.replace('"title": "', '"title": "\\ud800', 1)
    elif op == "empty":
        text = ""
    elif op == "nul":
        return b"\x00" * draw(st.integers(1, 64))
    if op == "latin1":
        return ('{"title": "caf\u00e9", ' + text[1:]).encode("latin-1", "replace")
    if op == "bom":
        return b"\xef\xbb\xbf" + text.encode("utf-8")
    return text.encode("utf-8", "surrogatepass")


# ----------------------------------------------------------------------------- valid scenes
def _param_ranges() -> dict[str, tuple[float, float, str]]:
    """(low, high, kind) of every numeric parameter, from its pydantic constraints."""
    out = {}
    for name, f in Params.model_fields.items():
        lo = hi = None
        for m in f.metadata:
            lo = getattr(m, "ge", None) if getattr(m, "ge", None) is not None else lo
            lo = getattr(m, "gt", None) if getattr(m, "gt", None) is not None and lo is None else lo
            hi = getattr(m, "le", None) if getattr(m, "le", None) is not None else hi
            hi = getattr(m, "lt", None) if getattr(m, "lt", None) is not None and hi is None else hi
        if f.annotation in (int, float) and lo is not None and hi is not None:
            out[name] = (float(lo), float(hi), "int" if f.annotation is int else "float")
    return out


PARAM_RANGES = _param_ranges()
# Parameters whose range edges make one plan cost many times the default (more QPs, more samples):
# a CI run keeps them near the defaults, a long run takes them anywhere.
_COSTLY = {
    "base_helps_candidates",
    "collision_max_iterations",
    "time_retries",
    "ee_degree",
    "base_degree",
}


@st.composite
def param_overrides(draw, fast: bool) -> dict:
    out = {}
    names = sorted(PARAM_RANGES)
    for name in draw(st.lists(st.sampled_from(names), max_size=4, unique=True)):
        lo, hi, kind = PARAM_RANGES[name]
        if fast and name in _COSTLY:
            hi = min(hi, lo + 4)
        if kind == "int":
            out[name] = draw(st.integers(int(math.ceil(lo)), int(hi)))
        else:
            eps = 1e-9 * max(1.0, abs(hi))
            v = draw(
                st.one_of(st.floats(lo, hi), st.sampled_from([lo + eps, hi - eps, 0.5 * (lo + hi)]))
            )
            out[name] = float(min(max(v, lo + eps), hi - (eps if name in ("tau_C",) else 0.0)))
    if fast:
        out.setdefault("base_helps_candidates", draw(st.integers(0, 3)))
    out.pop("gravity", None)  # kept at 9.81 unless a long run draws it (base_a_max < gravity)
    if not fast and draw(st.booleans()):
        out["gravity"] = draw(st.floats(max(1.0, out.get("base_a_max", 1.0) + 0.1), 30.0))
    if out.get("base_a_max", 1.0) >= out.get("gravity", 9.81):
        out["base_a_max"] = 0.5 * out.get("gravity", 9.81)
    return out


@st.composite
def valid_scene(draw, fast: bool = True) -> dict:
    """A random room with random boxes (sizes up to the room and beyond, any yaw within the
    limits), a start, an end and up to three picks and places inside, and random parameters
    anywhere in their ranges: valid by the format, often impossible to plan. Half of them are
    drawn where a plan is likely (points clear of the walls, few small boxes, the paper's
    parameters), so that the verifier sees many "ok" plans."""
    likely = draw(st.booleans())
    ext = [draw(st.floats(3.0, 8.0 if fast or likely else 30.0)) for _ in range(2)] + [
        draw(st.floats(2.5, 4.0))
    ]
    lo = [draw(st.floats(-20.0, 20.0)) for _ in range(2)] + [draw(st.floats(-2.0, 2.0))]
    hi = [a + e for a, e in zip(lo, ext)]
    res = draw(
        st.sampled_from([0.1, 0.15, 0.2, 0.25] if fast or likely else [0.05, 0.1, 0.2, 0.5, 1.0])
    )

    def point(margin=(0.0, 0.0, 0.0, 0.0)):
        """A point ``margin`` (sides, floor, ceiling) inside the room when a plan is likely."""
        side, floor, ceiling = margin[:3] if likely else (0.0, 0.0, 0.0)
        return [
            draw(st.floats(lo[0] + side, hi[0] - side)),
            draw(st.floats(lo[1] + side, hi[1] - side)),
            draw(st.floats(lo[2] + floor, hi[2] - ceiling)),
        ]

    def yaw():
        return draw(
            st.one_of(
                st.sampled_from([0.0, 90.0, 180.0, -180.0, 270.0, 3600.0, -3600.0]),
                st.floats(-limits.MAX_YAW_DEG, limits.MAX_YAW_DEG),
            )
        )

    obstacles = []
    for i in range(draw(st.integers(0, 3 if likely else 6 if fast else 40))):
        size = [
            draw(st.floats(0.05, 0.6))
            if likely
            else draw(st.one_of(st.floats(0.02, 2.0), st.sampled_from([0.01, 5.0, 20.0])))
            for _ in range(3)
        ]
        obstacles.append(
            {
                "name": f"box-{i}",
                "center": point(),
                "size": size,
                "yaw_deg": yaw(),
                "kind": draw(st.sampled_from(["obstacle", "screen", "support"])),
            }
        )
    tasks = [
        {
            "kind": draw(st.sampled_from(["pick", "place"])),
            "position": point((1.2, 0.2, 1.6)),
            "yaw_deg": yaw(),
            "yaw_tolerance_deg": draw(st.sampled_from([0.0, 0.0, 15.0, 180.0])),
        }
        for _ in range(draw(st.integers(0, 2 if likely else 3)))
    ]
    d = {
        "format": "aerial-pnp/scene@1",
        "title": draw(st.text(max_size=20).filter(str.isprintable)),
        "bounds": {"min": lo, "max": hi},
        "resolution": res,
        "start": point((0.8, 0.8, 0.8)),
        "tasks": tasks,
        "obstacles": obstacles,
        "params": draw(param_overrides(fast)) if not likely or draw(st.booleans()) else {},
    }
    if draw(st.booleans()):
        d["end"] = point((0.8, 0.8, 0.8))
    return d
