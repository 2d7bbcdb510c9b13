"""The ``aerial-pnp`` command line. Exit codes: 0 done, 2 invalid input, 3 planning failed."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import AerialPnPError, SceneError

EXIT_OK, EXIT_INVALID, EXIT_FAILED = 0, 2, 3
REPO_ROOT = Path(__file__).resolve().parent.parent
SCENES_DIR = REPO_ROOT / "scenes"
PAPER_SCENES = ("collision_avoidance", "aerial_retrieval", "aerial_transport")
DEFAULT_SCENE = SCENES_DIR / "aerial_transport.json"


def _err(msg: str) -> None:
    print(f"aerial-pnp: {msg}", file=sys.stderr)


def cmd_workspace(args) -> int:
    from . import delta, workspace
    import math

    arm = delta.load_arm(args.arm) if args.arm else delta.DEFAULT_ARM
    ws = workspace.compute_revised_workspace(arm, math.radians(args.tilt_deg))
    d = ws.to_dict()
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        f = lambda v: "[" + ", ".join(f"{x:+.4f}" for x in v) + "]"  # noqa: E731
        print(f"revised workspace of the {'arm in ' + args.arm if args.arm else 'default Delta arm'} "
              f"at roll/pitch +/-{args.tilt_deg:g} deg (body frame, z up, m)")
        print(f"  w_min   {f(d['w_min'])}")
        print(f"  w_max   {f(d['w_max'])}")
        print(f"  volume  {d['volume']:.6f} m^3")
        print(f"  verified by exact IK on the lattice at every tilt extreme: {'yes' if d['verified'] else 'NO'}")
    return EXIT_OK if ws.verified else EXIT_FAILED


def cmd_schema(args) -> int:
    from .scene import scene_json_schema

    print(json.dumps(scene_json_schema(), indent=2))
    return EXIT_OK


def cmd_check(args) -> int:
    from .scene import load_scene

    scene = load_scene(args.scene)
    print(f"{args.scene}: valid ({len(scene.tasks)} tasks, {len(scene.obstacles)} obstacles, "
          f"{scene.grid_cells():,} grid cells)")
    return EXIT_OK


def build_parser(extra=None) -> argparse.ArgumentParser:
    """The parser of the planning commands; ``extra(sub)`` may add more subcommands (the studio's
    front end adds ``studio`` and ``screenshot``: this package never imports it)."""
    p = argparse.ArgumentParser(prog="aerial-pnp", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    if extra is not None:
        extra(sub)

    w = sub.add_parser("workspace", help="compute and verify the Delta arm's revised workspace")
    w.add_argument("--arm", help="arm dimensions as JSON (see docs/delta-arm.md); default: the built-in arm")
    w.add_argument("--tilt-deg", type=float, default=8.0, help="roll/pitch bound [deg] (default 8)")
    w.add_argument("--json", action="store_true", help="print JSON")
    w.set_defaults(func=cmd_workspace)

    s = sub.add_parser("schema", help="print the scene file's JSON Schema")
    s.set_defaults(func=cmd_schema)

    c = sub.add_parser("check", help="validate a scene file (exit 0 valid, 2 invalid)")
    c.add_argument("scene")
    c.set_defaults(func=cmd_check)
    return p


def main(argv: list[str] | None = None, extra=None) -> int:
    args = build_parser(extra).parse_args(argv)
    try:
        return args.func(args)
    except SceneError as e:
        _err(str(e))
        return EXIT_INVALID
    except AerialPnPError as e:
        _err(str(e))
        return EXIT_FAILED
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
