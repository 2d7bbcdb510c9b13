"""The ``aerial-pnp`` command line. Exit codes: 0 done, 2 invalid input, 3 planning failed.

A scene argument is a file, or the name of a bundled scene (``aerial_transport``). ``-v``/``-q``
(before or after the command) set how much is logged to standard error; this is the only place
that configures ``logging``: the library only logs, under the ``planner_core`` logger.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from typing import TYPE_CHECKING, Any, Callable, Iterable, NoReturn, Sequence, TextIO

from . import __version__
from .bundled import bundled_scenes_dir, resolve_scene
from .errors import EXIT_FAILED, EXIT_INVALID, EXIT_OK, AerialPnPError, OutputError, SceneError
from .output import TERMINATED_EXIT, Terminated

if TYPE_CHECKING:
    from .plan import Manipulation, Plan, Verification
    from .suite import SuiteOutcome

    Subcommands = argparse._SubParsersAction[argparse.ArgumentParser]
    """What ``add_subparsers`` returns: each ``_<command>_parser`` adds its command to it."""

SCENES_DIR = bundled_scenes_dir()
PAPER_SCENES = ("collision_avoidance", "aerial_retrieval", "aerial_transport")
DEFAULT_SCENE = SCENES_DIR / "aerial_transport.json"
LOGGERS = ("planner_core", "studio")
"""The loggers ``-v`` makes talkative; other libraries stay at WARNING."""
log = logging.getLogger(__name__)


def _err(msg: str) -> None:
    print(f"aerial-pnp: {msg}", file=sys.stderr)


class _StderrHandler(logging.StreamHandler[TextIO]):
    """Writes to ``sys.stderr`` as it is at each record (tests and callers may redirect it)."""

    def __init__(self) -> None:
        super().__init__(sys.stderr)

    @property
    def stream(self) -> TextIO:
        return sys.stderr

    @stream.setter
    def stream(self, value: TextIO) -> None:
        pass


def configure_logging(verbose: int = 0, quiet: bool = False) -> None:
    """Log records to standard error as ``aerial-pnp: LEVEL: message``: warnings and errors by
    default, also INFO (``-v``) and DEBUG (``-vv``) of this project's loggers, only errors with
    ``-q``. Calling it again replaces the earlier configuration."""
    level = (
        logging.ERROR
        if quiet
        else {0: logging.WARNING, 1: logging.INFO}.get(verbose, logging.DEBUG)
    )
    root = logging.getLogger()
    for h in [h for h in root.handlers if isinstance(h, _StderrHandler)]:
        root.removeHandler(h)
    handler = _StderrHandler()
    handler.setFormatter(logging.Formatter("aerial-pnp: %(levelname)s: %(message)s"))
    root.addHandler(handler)
    root.setLevel(logging.ERROR if quiet else logging.WARNING)
    for name in LOGGERS:
        logging.getLogger(name).setLevel(level)


def show_progress(args: argparse.Namespace) -> bool:
    """Whether the command may draw a progress bar (``planner_core.progress``): not under ``-q``."""
    return not getattr(args, "quiet", False)


def cmd_workspace(args: argparse.Namespace) -> int:
    import math

    from . import delta, workspace

    arm = delta.load_arm(args.arm) if args.arm else delta.DEFAULT_ARM
    ws = workspace.compute_revised_workspace(arm, math.radians(args.tilt_deg))
    d = ws.to_dict()
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        f: Callable[[Iterable[float]], str] = (  # noqa: E731
            lambda v: "[" + ", ".join(f"{x:+.4f}" for x in v) + "]"
        )
        print(
            f"revised workspace of the {'arm in ' + args.arm if args.arm else 'default Delta arm'} "
            f"at roll/pitch +/-{args.tilt_deg:g} deg (body frame, z up, m)"
        )
        print(f"  w_min   {f(d['w_min'])}")
        print(f"  w_max   {f(d['w_max'])}")
        print(f"  volume  {d['volume']:.6f} m^3")
        print(
            "  verified by exact IK on the lattice at every tilt extreme: "
            f"{'yes' if d['verified'] else 'NO'}"
        )
    return EXIT_OK if ws.verified else EXIT_FAILED


def _workspace_parser(sub: Subcommands) -> None:
    """``aerial-pnp workspace``."""
    w = sub.add_parser("workspace", help="compute and verify the Delta arm's revised workspace")
    w.add_argument(
        "--arm", help="arm dimensions as JSON (see docs/delta-arm.md); default: the built-in arm"
    )
    w.add_argument("--tilt-deg", type=float, default=8.0, help="roll/pitch bound [deg] (default 8)")
    w.add_argument("--json", action="store_true", help="print JSON")
    w.set_defaults(func=cmd_workspace)


def cmd_schema(args: argparse.Namespace) -> int:
    from .scene import scene_json_schema

    print(json.dumps(scene_json_schema(), indent=2))
    return EXIT_OK


def _schema_parser(sub: Subcommands) -> None:
    """``aerial-pnp schema``."""
    s = sub.add_parser("schema", help="print the scene file's JSON Schema")
    s.set_defaults(func=cmd_schema)


def cmd_check(args: argparse.Namespace) -> int:
    from .scene import load_scene

    scene = load_scene(resolve_scene(args.scene))
    print(
        f"{args.scene}: valid ({len(scene.tasks)} tasks, {len(scene.obstacles)} obstacles, "
        f"{scene.grid_cells():,} grid cells)"
    )
    return EXIT_OK


def _check_parser(sub: Subcommands) -> None:
    """``aerial-pnp check``."""
    c = sub.add_parser("check", help="validate a scene file (exit 0 valid, 2 invalid)")
    c.add_argument("scene")
    c.set_defaults(func=cmd_check)


def _summary(plan: Plan) -> str:
    lines: list[str] = []
    sc = plan.scene
    head = f"{sc.title or 'scene'}: {plan.status.upper()}"
    if plan.failure:
        head += f" at stage '{plan.failure.stage}': {plan.failure.reason}"
    lines.append(head)
    if plan.base is not None:
        lines.append(
            f"  duration {plan.duration:.2f} s, {len(plan.corridor)} corridor polyhedra, "
            f"{sum(len(p) - 1 for p in plan.paths)} path segments"
        )
    q = plan.quality
    if q and q.get("bound_ratio"):
        lines.append(
            f"  flight {q['flight_s']:.2f} s against a time-optimal bound of {q['bound_s']:.2f} s: "
            f"ratio {q['bound_ratio']:.2f}"
        )
    for m in plan.manipulations:
        lines.extend(_manipulation_lines(m))
    if plan.verification is not None:
        lines.append(_verifier_line(plan.verification))
    lines.append("  timings [ms]: " + ", ".join(f"{k} {v:.1f}" for k, v in plan.timings_ms.items()))
    return "\n".join(lines)


def _manipulation_lines(m: Manipulation) -> list[str]:
    """A task's lines of the summary: its timing [s] and collision state, each collision stretch
    the plan leaves, and the near-task window with the approach and the base choice."""
    state = {
        True: "collision-free",
        False: f"COLLIDES over {m.collision_length_m:.3f} m with "
        + ", ".join(m.colliding_obstacles),
        None: "not planned",
    }[m.collision_free]
    lines = [
        f"  task {m.index} {m.kind} at [{', '.join(f'{x:.2f}' for x in m.position)}]: "
        f"t_B {m.t_B:.2f} s, t_G {m.t_G:.2f} s, {m.collision_iterations} collision iterations, "
        f"{state}"
    ]
    for st in m.collision_stretches:
        lines.append(
            f"    collision stretch: {st['length_m']:.3f} m against {st['obstacle']!r} "
            f"from t = {st['t_start']:.2f} s to {st['t_end']:.2f} s"
        )
    if m.approach_direction is not None:
        bc = m.base_choice
        lines.append(
            f"    near the task (real shape) from t = {m.t_approach:.2f} s "
            f"to {m.t_depart:.2f} s; "
            f"approach from [{', '.join(f'{x:.2f}' for x in m.approach_direction)}], "
            f"base at [{', '.join(f'{x:.2f}' for x in m.base_position)}]; "
            f"base choice: {bc.get('reason', 'default')}"
        )
    return lines


def _verifier_line(v: Verification) -> str:
    """The summary's line of the verifier's report: the checks that fail, and the smallest
    clearance [m] overall and by phase."""
    bad = [k for k, c in v["checks"].items() if not c["ok"]]
    by = v.get("min_clearance_by_phase") or {}
    phases = ", ".join(f"{k.replace('_', ' ')} {c:.3f} m" for k, c in by.items() if c is not None)
    clear = (
        "no obstacles"
        if v.get("min_clearance_m") is None
        else (f"min clearance {v['min_clearance_m']:.3f} m" + (f" ({phases})" if phases else ""))
    )
    return f"  verifier: {'all checks pass' if v['ok'] else 'FAILED ' + ', '.join(bad)}; {clear}"


def _write_output(option: str, out: str, data: str | bytes) -> None:
    """``data`` (text, or the bytes of a binary file) to standard output (``-``) or atomically to
    the file ``out`` (``output.py``)."""
    from .output import STDOUT, atomic_write_bytes, atomic_write_text

    if out == STDOUT:
        if isinstance(data, bytes):
            sys.stdout.flush()
            sys.stdout.buffer.write(data)
            sys.stdout.buffer.flush()
        else:
            sys.stdout.write(data)
            sys.stdout.flush()
        return
    try:
        if isinstance(data, bytes):
            atomic_write_bytes(out, data)
        else:
            atomic_write_text(out, data)
    except OSError as e:
        raise OutputError(option, out, f"cannot be written: {e.strerror or e}") from None


def cmd_plan(args: argparse.Namespace) -> int:
    from .output import STDOUT, check_output_path, terminate_cleanly

    # The output path is checked before any work; with ``--out -`` the plan goes to standard
    # output and the summary to standard error. A refused scene still replaces the file at
    # ``--out`` (a failed plan at stage "scene"), so that an older plan never looks current.
    scene_path = resolve_scene(args.scene)
    out = None if args.out is None else check_output_path("--out", args.out, [scene_path])
    from .pipeline import plan as run_plan
    from .plan import plan_json, refused_plan_dict
    from .scene import load_scene

    say = sys.stderr if out == STDOUT else sys.stdout
    with terminate_cleanly():  # SIGTERM: the temporary file goes, exit 143
        try:
            scene = load_scene(scene_path)
        except SceneError as e:
            if out is not None:
                _write_output("--out", out, plan_json(refused_plan_dict(e, args.no_avoidance)))
            raise
        log.info(
            "planning %s (%d tasks, %d obstacles)",
            scene_path,
            len(scene.tasks),
            len(scene.obstacles),
        )
        p = run_plan(scene, avoidance=not args.no_avoidance, base_helps=not args.no_base_helps)
        if out is not None:
            _write_output("--out", out, plan_json(p.to_dict()))
    print(_summary(p), file=say)
    if out is not None and out != STDOUT:
        print(f"  plan written to {out}", file=say)
    if args.no_avoidance:
        # The comparison run is for looking at the collision it leaves; it "succeeds" when it
        # planned.
        return (
            EXIT_OK
            if p.base is not None
            and all(m.collision_free is not None for m in p.manipulations)
            and (p.failure is None or p.failure.stage in ("collision", "verify"))
            else EXIT_FAILED
        )
    return EXIT_OK if p.ok else EXIT_FAILED


def _plan_parser(sub: Subcommands) -> None:
    """``aerial-pnp plan``."""
    pl = sub.add_parser(
        "plan", help="plan a scene (exit 0 planned, 2 invalid input, 3 planning failed)"
    )
    pl.add_argument("scene")
    pl.add_argument(
        "--out",
        help="write the plan as JSON (aerial-pnp/plan@1, docs/plan-format.md); '-': to "
        "standard output (the summary then goes to standard error)",
    )
    pl.add_argument(
        "--no-avoidance",
        action="store_true",
        help="one EE QP without the collision loop; report the collision it leaves",
    )
    pl.add_argument(
        "--no-base-helps",
        action="store_true",
        help="leave the base at p_Bf with the first valid approach and the task's yaw, even when "
        "the arm alone cannot clear an obstacle (the paper's limit)",
    )
    pl.set_defaults(func=cmd_plan)


def _bench_entry(runs: list[Plan]) -> dict[str, Any]:
    """The report of one scene's warm runs: median stage timings and the last run's figures."""
    import statistics

    keys = sorted({k for r in runs for k in r.timings_ms})
    med = {k: round(statistics.median(r.timings_ms.get(k, 0.0) for r in runs), 3) for k in keys}
    base3 = statistics.median(
        sum(r.timings_ms.get(k, 0.0) for k in ("path", "corridor", "base_trajectory")) for r in runs
    )
    med["path+corridor+base_trajectory"] = round(base3, 3)
    last = runs[-1]
    iters = sum(m.collision_iterations for m in last.manipulations)
    qp_ms = sum(
        st.get("qp_ms", 0.0) + st.get("check_ms", 0.0)
        for m in last.manipulations
        for st in m.ee_stats.values()
        if isinstance(st, dict)
    )
    return {
        "runs": len(runs),
        "status": last.status,
        "median_ms": med,
        "collision_iterations": iters,
        "ms_per_collision_iteration": round(qp_ms / iters, 3) if iters else None,
        "flight_s": (last.quality or {}).get("flight_s"),
        "bound_ratio": (last.quality or {}).get("bound_ratio"),
    }


def cmd_bench(args: argparse.Namespace) -> int:
    from .pipeline import plan as run_plan
    from .pipeline import warm_up
    from .progress import Progress
    from .scene import load_scene

    paths = [resolve_scene(s) for s in args.scenes] or [
        SCENES_DIR / f"{n}.json" for n in PAPER_SCENES
    ]
    scenes = [(path, load_scene(path)) for path in paths]  # every scene valid before any run
    warm_up()
    report: dict[str, dict[str, dict[str, Any]]] = {"scenes": {}}
    with Progress(len(paths) * (args.runs + 1), "bench", enabled=show_progress(args)) as bar:
        for path, scene in scenes:
            run_plan(scene)  # warm: caches, compiled code
            bar.step(f"{path.stem} warm-up")
            runs: list[Plan] = []
            for i in range(args.runs):
                runs.append(run_plan(scene))
                bar.step(f"{path.stem} run {i + 1}/{args.runs}")
            report["scenes"][path.stem] = _bench_entry(runs)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        for name, r in report["scenes"].items():
            m = r["median_ms"]
            print(
                f"{name}: {r['status']}, median over {r['runs']} warm runs [ms]: "
                + ", ".join(f"{k} {v:.2f}" for k, v in m.items())
                + f"; {r['collision_iterations']} collision iterations"
            )
    return EXIT_OK


def _bench_parser(sub: Subcommands) -> None:
    """``aerial-pnp bench``."""
    b = sub.add_parser(
        "bench", help="median stage timings over warm runs (default: the paper scenes)"
    )
    b.add_argument("scenes", nargs="*")
    b.add_argument("--runs", type=int, default=20)
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bench)


def _export_outputs(args: argparse.Namespace) -> tuple[str | None, str | None]:
    """``--csv`` and ``--mcap`` checked before any work (``output.check_output_path``): at least
    one, at most one on standard output, never the same file, the MCAP never to a terminal."""
    import os

    from .output import STDOUT, check_output_path

    if args.csv is None and args.mcap is None:
        args.usage_error("give --csv FILE, --mcap FILE or both")
    if args.csv is None and (args.frame is not None or args.comment or args.no_comment):
        args.usage_error(
            "--frame and --no-comment apply to --csv only (the MCAP is in the world frame, z up)"
        )
    if args.comment and args.no_comment:
        args.usage_error("--comment and --no-comment: give one (the comment lines are the default)")
    if args.csv == STDOUT and args.mcap == STDOUT:
        raise OutputError(
            "--mcap", STDOUT, "--csv already writes to standard output; give a file name"
        )
    csv = None if args.csv is None else check_output_path("--csv", args.csv, [args.plan])
    mcap = None if args.mcap is None else check_output_path("--mcap", args.mcap, [args.plan])
    if mcap == STDOUT and sys.stdout.isatty():
        raise OutputError(
            "--mcap", STDOUT, "standard output is a terminal: give a file name or redirect it"
        )
    if (
        csv not in (None, STDOUT)
        and mcap not in (None, STDOUT)
        and os.path.realpath(csv) == os.path.realpath(mcap)
    ):
        raise OutputError("--mcap", mcap, "is the --csv file too; give each its own file")
    return csv, mcap


def cmd_export(args: argparse.Namespace) -> int:
    from .export import csv_text, read_plan_file
    from .output import STDOUT, terminate_cleanly

    csv, mcap = _export_outputs(args)  # ``-``: that output on standard output
    say = sys.stderr if STDOUT in (csv, mcap) else sys.stdout
    with terminate_cleanly():
        plan = read_plan_file(args.plan)
        # Both made before either is written: a plan one of them refuses leaves no file behind.
        table = (
            None
            if csv is None
            else csv_text(
                args.plan, frame=args.frame or "enu", comment=not args.no_comment, plan=plan
            )
        )
        if mcap is not None:
            from .mcap_export import TOPICS, mcap_bytes

            log_file = mcap_bytes(plan, str(args.plan))
        if table is not None:
            assert csv is not None  # the table is made only for a --csv
            _write_output("--csv", csv, table[0])
            print(f"{args.csv}: {table[1]} rows at 100 Hz", file=say)
        if mcap is not None:
            _write_output("--mcap", mcap, log_file[0])
            print(
                f"{args.mcap}: {log_file[1]} messages on {len(TOPICS)} channels "
                "(MCAP, Foxglove schemas)",
                file=say,
            )
    return EXIT_OK


def _export_parser(sub: Subcommands) -> None:
    """``aerial-pnp export``; ``usage_error``: its parser's ``error``, for the checks of the
    outputs that argparse cannot make (``_export_outputs``)."""
    e = sub.add_parser(
        "export",
        help="export a plan file: a 100 Hz CSV table for a flight stack, an MCAP file "
        "for a log viewer (Foxglove)",
    )
    e.add_argument("plan")
    e.add_argument("--csv", metavar="FILE", help="the CSV file to write; '-': standard output")
    e.add_argument(
        "--mcap",
        metavar="FILE",
        help="the MCAP file to write: poses over time, paths, obstacles and "
        "corridor as Foxglove messages (docs/plan-format.md); '-': standard output "
        "(not a terminal)",
    )
    e.add_argument(
        "--frame",
        choices=("enu", "ned"),
        default=None,
        help="of the CSV: enu (default): the world frame as it is, z up (x east, y north); "
        "ned: x north, y east, z down, yaw from north clockwise (PX4)",
    )
    e.add_argument(
        "--no-comment",
        action="store_true",
        help="leave out the '#' lines the CSV begins with (its frame, units and codes): row 0 is "
        "then the header",
    )
    # the default since the CSV states its frame; still taken so older command lines keep working
    e.add_argument("--comment", action="store_true", help=argparse.SUPPRESS)
    e.set_defaults(func=cmd_export, usage_error=e.error)


def cmd_verify(args: argparse.Namespace) -> int:
    from .scene import load_scene
    from .verify import CHECK_UNITS, verify_plan_file

    report = verify_plan_file(
        args.plan, load_scene(resolve_scene(args.scene)) if args.scene else None
    )
    if args.json:
        print(json.dumps(report, indent=2))
        return EXIT_OK if report["ok"] else EXIT_FAILED
    checks = report["checks"]
    bad = [name for name, c in checks.items() if not c["ok"]]
    if not bad:
        clear = report.get("min_clearance_m")
        print(
            f"{args.plan}: verified, all {len(checks)} checks pass"
            + ("" if clear is None else f"; min clearance {clear:.3f} m")
        )
        return EXIT_OK
    print(f"{args.plan}: REJECTED, {len(bad)} of {len(checks)} checks fail")
    for name in bad:
        c = checks[name]
        worst = (
            "-" if c["worst"] is None else f"{c['worst']:.4g} {CHECK_UNITS.get(name, '')}".rstrip()
        )
        at = "" if c["at_t"] is None else f" at t = {c['at_t']:.3f} s"
        print(f"  {name}: worst {worst}{at}: {c['detail']}")
    return EXIT_FAILED


def _verify_parser(sub: Subcommands) -> None:
    """``aerial-pnp verify``."""
    v = sub.add_parser(
        "verify", help="verify a plan file on its own (exit 0 verified, 2 unreadable, 3 rejected)"
    )
    v.add_argument("plan")
    v.add_argument(
        "--scene", help="verify against this scene file instead of the one the plan embeds"
    )
    v.add_argument("--json", action="store_true", help="print the verifier's report as JSON")
    v.set_defaults(func=cmd_verify)


def _suite_text(outcome: SuiteOutcome) -> str:
    """The suite's figures in a few lines (``results.json`` and ``report.html`` have them all)."""
    lines: list[str] = []
    for name, f in outcome.summary["configurations"].items():
        pm, fl, br, mc, ci = (
            f[k]
            for k in (
                "planning_ms",
                "flight_s",
                "bound_ratio",
                "min_clearance_m",
                "collision_iterations",
            )
        )
        num: Callable[[Any, str], str] = lambda x, fmt: "-" if x is None else fmt.format(x)  # noqa: E731
        lines.append(
            f"{name}: {f['ok']}/{f['records']} verified "
            f"({num(f['success_rate'] and 100 * f['success_rate'], '{:.1f}')} %); "
            f"planning p50 {num(pm['p50'], '{:.0f}')} ms, p95 {num(pm['p95'], '{:.0f}')} ms, max "
            f"{num(pm['max'], '{:.0f}')} ms; flight p50 {num(fl['p50'], '{:.2f}')} s, "
            f"flight/bound p50 "
            f"{num(br['p50'], '{:.3f}')}, p95 {num(br['p95'], '{:.3f}')}; min clearance "
            f"{num(mc['min'], '{:.3f}')} m; collision iterations p50 "
            f"{num(ci['p50'], '{:.0f}')}, max "
            f"{num(ci['max'], '{:.0f}')}"
        )
        for cause, c in f["failures_by_cause"].items():
            lines.append(f"  failed {c}x at {cause}")
    lines.append(
        f"{outcome.computed} planned now, {outcome.reused} from the journal, "
        f"in {outcome.wall_s:.1f} s; "
        f"wrote {outcome.results} and {outcome.report}"
    )
    return "\n".join(lines)


def cmd_suite(args: argparse.Namespace) -> int:
    import os

    # One BLAS thread per planning process, as a Dask nanny gives its workers: on a shared 2-core
    # machine a second BLAS thread only contends (the records are the same either way). Effective
    # when numpy is not loaded yet, as on the command line.
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    from .output import terminate_cleanly
    from .suite import SuiteOptions, run_suite

    if args.workers is not None or args.scheduler is not None:
        _dask_logging(args)
    opts = SuiteOptions(
        out=args.out,
        n=args.n,
        seed=args.seed,
        scenes=tuple(args.scenes),
        ablate=args.ablate,
        sweeps=tuple(args.sweep),
        workers=args.workers,
        scheduler=args.scheduler,
        density=args.density,
        room=args.room,
        max_tasks=args.max_tasks,
        progress=show_progress(args),
        peers=args.peer,
        peer_budget_s=args.peer_time,
    )
    with terminate_cleanly():  # SIGTERM: the journal keeps every finished record, exit 143
        outcome = run_suite(opts)
    print(_suite_text(outcome))
    for e in outcome.errors:
        _err(f"not computed (rerun to retry): {e}")
    return EXIT_FAILED if outcome.errors else EXIT_OK


def _dask_logging(args: argparse.Namespace) -> None:
    """Dask's loggers at WARNING (INFO with ``-vv``): it sets them to INFO when imported, and its
    cluster's start and stop would fill standard error."""
    try:
        import distributed  # noqa: F401  (its import sets the levels that are replaced here)
    except ImportError:
        return  # the suite says what to install
    level = logging.ERROR if args.quiet else logging.INFO if args.verbose >= 2 else logging.WARNING
    for name in [n for n in logging.root.manager.loggerDict if n.split(".")[0] == "distributed"] + [
        "distributed"
    ]:
        logging.getLogger(name).setLevel(level)


def _typed(
    kind: Callable[[str], float], lo: float | None = None, hi: float | None = None
) -> Callable[[str], float]:
    """An argparse ``type``: ``kind`` (``int`` or ``float``) of the text, within ``lo`` to ``hi``
    (NaN never is), else an ``ArgumentTypeError`` saying which."""

    def parse(text: str) -> float:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not {'an integer' if kind is int else 'a number'}"
            )
        if v != v or (lo is not None and v < lo) or (hi is not None and v > hi):
            raise argparse.ArgumentTypeError(f"{text} is not within {lo} to {hi}")
        return v

    return parse


def _from_suite(fn: Callable[[str], object]) -> Callable[[str], object]:
    """An argparse ``type`` of a parser of ``suite.py``: its ``SuiteError`` as argparse's error."""
    from .suite_journal import SuiteError

    def parse(text: str) -> object:
        try:
            return fn(text)
        except SuiteError as e:
            raise argparse.ArgumentTypeError(e.problem)

    return parse


def _suite_parser(sub: Subcommands) -> None:
    """``aerial-pnp suite``: bad options are one line on standard error and exit 2."""
    su = sub.add_parser(
        "suite",
        help="plan many generated scenes (and scene files), verify each, report the figures",
        description="Plan N seeded generated scenes (planner_core/scenegen.py) and any SCENE "
        "files, each verified; write DIR/scenes/*.json, DIR/results.json, DIR/report.html and the "
        "resumable DIR/journal.jsonl (a rerun with the same --out plans only what is missing). "
        "Exit 0 done, 2 bad input, 3 when records could not be computed on the cluster (rerun to "
        "retry them). See docs/suite.md.",
    )
    su.set_defaults(func=cmd_suite)
    _options_on_first_use(
        su, (_suite_inputs, _suite_variants, _suite_peers, _suite_cluster, _suite_generator)
    )
    _one_line_errors(su)


def _options_on_first_use(
    parser: argparse.ArgumentParser, adders: Iterable[Callable[[argparse.ArgumentParser], None]]
) -> None:
    """Add ``parser``'s options only when it parses or shows its help: they name constants of
    ``suite`` and ``peer_ompl``, whose imports (scenes, the generator, numba) every other command
    would pay at start-up."""
    pending = list(adders)

    def add_pending() -> None:
        while pending:
            pending.pop(0)(parser)

    for name in ("parse_known_args", "format_help", "format_usage"):
        method = getattr(parser, name)

        def on_first_use(*args: Any, _method: Callable[..., Any] = method, **kw: Any) -> Any:
            add_pending()
            return _method(*args, **kw)

        # Replaced on this one parser object, as ``_one_line_errors`` does.
        setattr(parser, name, on_first_use)


def _suite_inputs(su: argparse.ArgumentParser) -> None:
    """What the suite plans and where it writes: scene files, ``--n``, ``--seed``, ``--out``."""
    from .suite import MAX_SCENES

    su.add_argument(
        "scenes",
        nargs="*",
        metavar="SCENE",
        help="scene files (or bundled scene names) to plan too",
    )
    su.add_argument(
        "--n", type=_typed(int, 0, MAX_SCENES), default=0, help="generated scenes (default 0)"
    )
    su.add_argument(
        "--seed", type=_typed(int, 0, 2**63 - 1), default=0, help="generator seed (default 0)"
    )
    su.add_argument(
        "--out", required=True, metavar="DIR", help="output folder (made if its parent exists)"
    )


def _suite_variants(su: argparse.ArgumentParser) -> None:
    """The configurations every scene is planned in besides the default: ``--ablate``,
    ``--sweep``."""
    from .suite import ABLATIONS, NO_SWITCH, parse_ablations, parse_sweep

    su.add_argument(
        "--ablate",
        type=_from_suite(parse_ablations),
        default=(),
        metavar="LIST",
        help=f"also plan every scene without: {', '.join(ABLATIONS)} (comma-separated). "
        f"shape-model is refused: {NO_SWITCH['shape-model']}",
    )
    su.add_argument(
        "--sweep",
        type=_from_suite(parse_sweep),
        action="append",
        default=[],
        metavar="NAME=V1,V2",
        help="plan every scene at each value of planner parameter NAME (repeatable: the cartesian "
        "product), a params override checked against planner_core/params.py before any work",
    )


def _suite_peers(su: argparse.ArgumentParser) -> None:
    """The peers planned on the same scenes: ``--peer``, and their time budget ``--peer-time``."""
    from .peer_ompl import DEFAULT_BUDGET_S, INSTALL
    from .suite import parse_peers

    su.add_argument(
        "--peer",
        type=_from_suite(parse_peers),
        default=(),
        metavar="LIST",
        help="also plan every scene with a configuration-space peer (comma-separated): ompl "
        "(= ompl:rrtconnect, RRT-Connect) or ompl:bitstar (BIT*); records under planner "
        f"'ompl', side by side with ours in the report. Needs OMPL: {INSTALL}",
    )
    su.add_argument(
        "--peer-time",
        type=_typed(float, 0.1, 3600.0),
        default=DEFAULT_BUDGET_S,
        metavar="S",
        help=f"planning time a peer may spend on one scene [s] (default {DEFAULT_BUDGET_S:g})",
    )


def _suite_cluster(su: argparse.ArgumentParser) -> None:
    """Where the suite plans, one or the other: ``--workers`` (a local Dask cluster) or
    ``--scheduler`` (an existing one); neither: in this process."""
    where = su.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=_typed(int, 1, 256),
        default=None,
        help="plan on a local Dask cluster of this many processes (127.0.0.1 only), started and "
        "stopped here",
    )
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        default=None,
        help="plan on the existing Dask cluster at this scheduler address",
    )


def _suite_generator(su: argparse.ArgumentParser) -> None:
    """The generated scenes' knobs: ``--density``, ``--room`` [m], ``--max-tasks``."""
    su.add_argument(
        "--density",
        type=_typed(float, 0.0, 1.0),
        default=None,
        help="clutter density of every generated scene, 0 to 1 (default: drawn per scene)",
    )
    su.add_argument(
        "--room",
        type=_typed(float, 4.0, 20.0),
        default=None,
        help="room width along x and y [m], 4 to 20 (default: drawn per scene from 5 to 8)",
    )
    su.add_argument(
        "--max-tasks",
        type=_typed(int, 1, 4),
        default=4,
        help="most tasks per generated scene, 1 to 4",
    )


def _one_line_errors(su: argparse.ArgumentParser) -> None:
    """Every usage error of ``su``, an unknown option too, as one line on standard error and exit
    2 (argparse's own would print the usage first, and leave unknown options to the main
    parser)."""

    def one_line(message: str) -> NoReturn:
        _err(f"suite: {message} (see aerial-pnp suite --help)")
        raise SystemExit(EXIT_INVALID)

    def known_only(
        args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> tuple[argparse.Namespace, list[str]]:  # an unknown option is this parser's one line too
        ns, extra = parse_known(args, namespace)
        if extra:
            one_line(f"unrecognized arguments: {' '.join(extra)}")
        return ns, extra

    parse_known = su.parse_known_args
    # Replaced on this one parser object (typeshed types them as methods, one of them overloaded).
    setattr(su, "error", one_line)
    setattr(su, "parse_known_args", known_only)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .output import STDOUT, check_output_path, terminate_cleanly
    from .pipeline import warm_up
    from .progress import Progress
    from .reproduce import reproduce

    try:
        examples = sorted({int(x) for x in args.examples.split(",")})
    except ValueError:
        examples = []
    if not examples or not set(examples) <= {1, 2, 3}:
        raise OutputError(
            "--examples", args.examples, "give paper examples among 1, 2, 3, comma-separated"
        )
    if args.runs < 1:
        raise OutputError("--runs", str(args.runs), "give at least one run")
    out = check_output_path("--out", args.out)
    with terminate_cleanly():
        warm_up()
        with Progress(len(examples), "reproduce", enabled=show_progress(args)) as bar:
            page, ok = reproduce(examples, args.runs, bar)
        _write_output("--out", out, page)
    if out != STDOUT:
        print(f"{out}: the paper's examples {', '.join(map(str, examples))} side by side with ours")
    return EXIT_OK if ok else EXIT_FAILED


def _reproduce_parser(sub: Subcommands) -> None:
    """``aerial-pnp reproduce``."""
    r = sub.add_parser(
        "reproduce",
        help="plan the paper's examples and write our figures next to the paper's "
        "(docs/reproduction.md)",
    )
    r.add_argument(
        "--out",
        default="docs/reproduction.md",
        help="the Markdown file (default docs/reproduction.md); '-': standard output",
    )
    r.add_argument(
        "--examples", default="1,2,3", help="the paper's examples to run (default 1,2,3)"
    )
    r.add_argument(
        "--runs", type=int, default=9, help="warm timed runs per example (default 9; medians)"
    )
    r.set_defaults(func=cmd_reproduce)


def build_parser(
    extra: Callable[[argparse._SubParsersAction[argparse.ArgumentParser]], None] | None = None,
) -> argparse.ArgumentParser:
    """The parser of the planning commands; ``extra(sub)`` may add more subcommands (the studio's
    front end adds ``studio`` and ``screenshot``: this package never imports it). The commands
    are listed in this order in ``--help``: ``extra``'s first."""
    p = argparse.ArgumentParser(
        prog="aerial-pnp", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--version", action="version", version=f"aerial-pnp {__version__}")
    _add_verbosity(p, None)
    sub = p.add_subparsers(dest="command", required=True)
    if extra is not None:
        extra(sub)
    for add_command in (
        _workspace_parser,
        _schema_parser,
        _check_parser,
        _plan_parser,
        _bench_parser,
        _export_parser,
        _verify_parser,
        _suite_parser,
        _reproduce_parser,
    ):
        add_command(sub)
    for command in sub.choices.values():  # ``aerial-pnp plan -v`` as well as ``aerial-pnp -v plan``
        _add_verbosity(command, argparse.SUPPRESS)
    return p


def _add_verbosity(parser: argparse.ArgumentParser, default: str | None) -> None:
    """``-v``/``-q`` on ``parser``; a subcommand's copy has no default of its own (``SUPPRESS``), so
    that it never overrides the flags given before the subcommand."""
    parser.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0 if default is None else default,
        help="log more to standard error (-v: each step, -vv: debugging)",
    )
    parser.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        default=False if default is None else default,
        help="only errors on standard error: no progress, no warnings",
    )


def main(
    argv: list[str] | None = None,
    extra: Callable[[argparse._SubParsersAction[argparse.ArgumentParser]], None] | None = None,
) -> int:
    args = build_parser(extra).parse_args(argv)
    configure_logging(args.verbose, args.quiet)
    for stream in (sys.stdout, sys.stderr):  # a name no terminal can show is escaped, never a crash
        if hasattr(stream, "reconfigure"):
            stream.reconfigure(errors="backslashreplace")
    try:
        code: int = args.func(args)
        return code
    except (SceneError, OutputError) as e:
        _err(str(e))
        return EXIT_INVALID
    except AerialPnPError as e:
        _err(str(e))
        return EXIT_FAILED
    except KeyboardInterrupt:
        return 130
    except Terminated:  # SIGTERM while writing: the temporary file is gone, the old file intact
        _err("terminated")
        return TERMINATED_EXIT
    except BrokenPipeError:  # the reader went away (``| head``): stop quietly, as Unix tools do
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
