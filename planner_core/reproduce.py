"""``aerial-pnp reproduce``: the paper's three examples (Sec. VI) planned afresh, our figures next
to the paper's, as the Markdown page ``docs/reproduction.md``.

Per example: planning time of the base stages (path, corridor, base trajectory: the paper's "path,
flight corridor, and trajectory of the quadcopter") and of the end-effector stage (its QP and the
collision loop), medians over warm runs in one process; the revised workspace bounds; the
collision stretch without and with the collision avoidance; the plan's span and the base's mean
speed. The paper's figures are quoted with their section; the machine (CPU, cores, load) is
stated, since every timing depends on it. Milliseconds, metres, seconds.
"""

from __future__ import annotations

import datetime
import os
import platform
import statistics
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence

import numpy as np

from .bundled import bundled_scenes_dir
from .params import PAPER_W_MAX, PAPER_W_MIN

if TYPE_CHECKING:
    from .progress import Progress


@dataclass(frozen=True)
class PaperExample:
    """What the paper reports for one example (Sec. VI), with the sentence it is quoted from."""

    number: int
    scene: str
    section: str
    base_ms: float
    ee_ms: float
    span_s: float | None
    collision_without_m: float | None
    quote: str


PAPER_EXAMPLES = (
    PaperExample(
        1,
        "collision_avoidance",
        'VI-A, "Example 1: Collision avoidance"',
        46.3,
        36.4,
        None,
        0.26,
        "the aerial manipulator collides with one of these obstacles in the resulting trajectory "
        "without the collision avoidance method ... its length is 0.26 m ... The total "
        "computational time for calculating the path, flight corridor, and trajectory of the "
        "quadcopter in the collision avoidance task is 46.3 ms, while the computational time for "
        "calculating the trajectory of the end-effector is 36.4 ms.",
    ),
    PaperExample(
        2,
        "aerial_retrieval",
        'VI-B, "Example 2: Aerial retrieval"',
        43.9,
        25.7,
        58.0,
        None,
        "The span time of the experiment is 58 s. ... The computational time for calculating the "
        "path, flight corridor, and trajectory of the quadcopter in the aerial retrieval task is "
        "43.9 ms, while the computational time for calculating the trajectory of the end-effector "
        "is 25.7 ms.",
    ),
    PaperExample(
        3,
        "aerial_transport",
        'VI-C, "Example 3: Aerial transport"',
        45.6,
        32.8,
        88.0,
        None,
        "The span time of the experiment is 88 s. ... The computational time for calculating the "
        "trajectory of the quadcopter in the aerial transport task is 45.6 ms, while the "
        "computational time for calculating the trajectory of the end-effector is 32.8 ms.",
    ),
)
PAPER_MACHINE = "an onboard Intel NUC i7 computer with ROS (Sec. VI), in C++"
BASE_STAGES = ("path", "corridor", "base_trajectory")


def machine() -> dict[str, Any]:
    """CPU model, cores, load average [1, 5, 15 min], Python, platform."""
    model = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            model = next(
                (line.split(":", 1)[1].strip() for line in f if line.startswith("model name")),
                model,
            )
    except OSError:
        pass
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "load": [round(x, 2) for x in os.getloadavg()],
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def run_example(ex: PaperExample, runs: int) -> dict[str, Any]:
    """Plan the example's scene: one warm-up, ``runs`` timed runs, one run without avoidance."""
    from .pipeline import plan
    from .scene import load_scene

    scene = load_scene(bundled_scenes_dir() / f"{ex.scene}.json")
    plan(scene)  # warm: caches, compiled code
    timed = [plan(scene) for _ in range(runs)]
    last = timed[-1]
    bare = plan(scene, avoidance=False)
    med: Callable[[Iterable[str]], float] = lambda keys: statistics.median(  # noqa: E731
        sum(p.timings_ms.get(k, 0.0) for k in keys) for p in timed
    )
    out: dict[str, Any] = {
        "status": last.status,
        "failure": None if last.failure is None else f"{last.failure.stage}: {last.failure.reason}",
        "base_ms": med(BASE_STAGES),
        "ee_ms": med(("ee_trajectory",)),
        "total_ms": med(("total",)),
        "stages_ms": {k: med((k,)) for k in sorted(last.timings_ms) if k != "total"},
        "w_min": None if last.w_min is None else [float(x) for x in last.w_min],
        "w_max": None if last.w_max is None else [float(x) for x in last.w_max],
        "collision_without_m": sum(m.collision_length_m for m in bare.manipulations),
        "stretches_without": [
            (s["obstacle"], s["length_m"])
            for m in bare.manipulations
            for s in m.collision_stretches
        ],
        "collision_with_m": sum(m.collision_length_m for m in last.manipulations),
        "collision_free": all(m.collision_free for m in last.manipulations),
        "span_s": last.duration if last.base is not None else None,
    }
    if last.samples is not None and last.duration > 0:
        p = np.asarray(last.samples.base_position)
        out["path_m"] = float(np.linalg.norm(np.diff(p, axis=0), axis=1).sum())
        out["mean_speed"] = out["path_m"] / last.duration
        out["flight_s"] = (last.quality or {}).get("flight_s")
        out["bound_ratio"] = (last.quality or {}).get("bound_ratio")
    return out


def _v(x: Any, fmt: str) -> str:
    return "not stated" if x is None else fmt.format(x)


def _vec(v: Sequence[float] | None) -> str:
    return "-" if v is None else "[" + ", ".join(f"{x:+.3f}" for x in v) + "]"


def markdown(results: dict[int, dict[str, Any]], runs: int, m: dict[str, Any], started: str) -> str:
    """The page: the machine, then one table per example, paper against ours."""
    lines = _preamble(runs, m, started)
    for ex in PAPER_EXAMPLES:
        r = results.get(ex.number)
        if r is not None:
            lines += _example_section(ex, r)
    return "\n".join(lines).rstrip() + "\n"


def _preamble(runs: int, m: dict[str, Any], started: str) -> list[str]:
    """The page's title, how and where our timings were taken (``m``: the machine's CPU, cores,
    load averages and Python), and what differs by design."""
    return [
        "# The paper side by side",
        "",
        f"Generated by `aerial-pnp reproduce` on {started} (UTC); do not edit by hand, run it "
        "again. Our timings: "
        f"medians over {runs} warm run{'s' if runs != 1 else ''} in one process "
        "(`pipeline.plan`, verification included in the total) on "
        f"{m['cpu']}, {m['cores']} cores shared with other work "
        f"(load average {m['load'][0]:.2f} / {m['load'][1]:.2f} "
        f"/ {m['load'][2]:.2f} over 1 / 5 / 15 min at the end), Python {m['python']}. "
        f"The paper's: {PAPER_MACHINE}; "
        "its workspace bounds are those it sets in Sec. VI "
        '("The bounds of the geometric feasibility constraints '
        'are set as w_min = [-0.06, -0.06, -0.60]^T and w_max = [0.06, 0.06, -0.40]^T").',
        "",
        "What differs by design (docs/deviations.md): our base flies each leg at the shortest "
        "time scaling whose QP is feasible, so our spans are shorter than the paper's experiments "
        "(which include tracking on the real robot); our revised workspace is computed from the "
        "default Delta arm (docs/delta-arm.md), the paper's is given; near a task our robot is "
        "its real shape.",
        "",
    ]


def _example_section(ex: PaperExample, r: dict[str, Any]) -> list[str]:
    """One example's heading, the paper's words, our failure if any, the table and our
    stages [ms]."""
    lines = [
        f"## Example {ex.number}: `scenes/{ex.scene}.json` (paper Sec. {ex.section})",
        "",
        f"> {ex.quote}",
        "",
    ]
    if r["failure"]:
        lines += [f"**Our plan failed**: {r['failure']}", ""]
    lines += ["| figure | paper | ours |", "|---|---|---|"] + [
        f"| {a} | {b} | {c} |" for a, b, c in _timing_rows(ex, r) + _plan_rows(ex, r)
    ]
    lines += [
        "",
        "Our stages [ms]: " + ", ".join(f"{k} {v:.1f}" for k, v in r["stages_ms"].items()),
        "",
    ]
    return lines


def _timing_rows(ex: PaperExample, r: dict[str, Any]) -> list[tuple[str, str, str]]:
    """The table's rows of times [ms] and of the revised workspace [m]: figure, paper, ours."""
    return [
        ("path + corridor + base trajectory [ms]", f"{ex.base_ms:.1f}", f"{r['base_ms']:.1f}"),
        (
            "end-effector trajectory with the collision loop [ms]",
            f"{ex.ee_ms:.1f}",
            f"{r['ee_ms']:.1f}",
        ),
        ("whole plan, verification included [ms]", "not stated", f"{r['total_ms']:.1f}"),
        ("revised workspace w_min [m] (body frame, z up)", _vec(PAPER_W_MIN), _vec(r["w_min"])),
        ("revised workspace w_max [m]", _vec(PAPER_W_MAX), _vec(r["w_max"])),
    ]


def _plan_rows(ex: PaperExample, r: dict[str, Any]) -> list[tuple[str, str, str]]:
    """The table's rows of the plan: collision stretches [m] without and with avoidance, span
    [s], base mean speed [m/s] and the flight's ratio to the time-optimal bound."""
    stretches = ", ".join(f"{o} {length:.3f} m" for o, length in r["stretches_without"]) or "none"
    return [
        (
            "collision stretch without avoidance [m]",
            _v(ex.collision_without_m, "{:.2f}"),
            f"{r['collision_without_m']:.3f} ({stretches})",
        ),
        (
            "collision stretch with avoidance [m]",
            "0 (collision-free)" if ex.number == 1 else "not stated",
            f"{r['collision_with_m']:.3f} "
            f"({'collision-free' if r['collision_free'] else 'COLLIDES'})",
        ),
        (
            "span [s]",
            _v(ex.span_s, "{:.0f} (the experiment)"),
            _v(r["span_s"], "{:.2f} (the plan)"),
        ),
        (
            "base mean speed [m/s]",
            "not stated",
            _v(r.get("mean_speed"), "{:.3f}")
            + ("" if r.get("path_m") is None else f" ({r['path_m']:.2f} m flown)"),
        ),
        ("flight over the time-optimal bound", "not stated", _v(r.get("bound_ratio"), "{:.3f}")),
    ]


def reproduce(examples: list[int], runs: int, progress: Progress | None = None) -> tuple[str, bool]:
    """The page for ``examples`` (1 to 3) and whether every plan verified."""
    started = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")
    results: dict[int, dict[str, Any]] = {}
    for ex in PAPER_EXAMPLES:
        if ex.number in examples:
            results[ex.number] = run_example(ex, runs)
            if progress is not None:
                progress.step(ex.scene)
    ok = all(r["status"] == "ok" for r in results.values())
    return markdown(results, runs, machine(), started), ok
