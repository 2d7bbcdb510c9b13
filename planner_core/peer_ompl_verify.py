"""Our verifier's checks of an OMPL peer's plan (``peer_ompl``): all but those that belong to our
planner's method rather than to the problem (``NOT_APPLICABLE``), and the collision check with the
robot's real shape at every sample, as the peer plans it.

The checks are the verifier's own functions (``verify._CHECKS`` over its ``_Context``, and its
``_collision``), so a peer is held to exactly the tolerances our plans are. What does not apply:

- ``base_in_corridor``: the peer flies in no corridor of ours;
- ``arm_retracted`` and ``gripper_in_sphere``: our planner flies with the arm held at its top point
  inside the flying sphere; the peer moves the arm in flight (it plans base, yaw and joints
  together), so its robot is its real shape at every sample, and that is what its collision check
  measures (the rotor disk about the sampled thrust axis and the shape polyhedron, never the
  sphere).

``base_trajectory`` passes saying no curve was given (the peer states none); every other check,
the limits, ``tilt`` (at every sample: the peer's arm works in flight too, so the bound the
revised workspace was verified for holds everywhere; the verifier's own scope is the arm's
windows), ``reachability`` (exact IK in the tilted body frame),
``geometric_feasibility`` and the grasp's (``tasks``, ``yaw``, ``grasp_hold``, ``grasp_cone``,
``grip_base_at_rest``) apply as they are.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .delta import DEFAULT_ARM

F64 = NDArray[np.float64]

if TYPE_CHECKING:
    from .params import Params
    from .plan import Manipulation, Samples
    from .scene import Scene

NOT_APPLICABLE = {
    "base_in_corridor": "the peer flies in no safe corridor: its safety is its own collision "
    "checks and the verifier's collision check of the real shape at every sample",
    "arm_retracted": "the peer moves the arm in flight (one coupled configuration space); our "
    "planner holds it retracted while flying",
    "gripper_in_sphere": "the flying sphere is our planner's model of the retracted robot; the "
    "peer is its real shape at every sample, which the collision check measures",
}
"""The verifier's checks that belong to our planner's method, not to the problem, and why."""


def verify_peer(
    scene: Scene,
    params: Params,
    w_min: F64,
    w_max: F64,
    samples: Samples,
    manipulations: Sequence[Manipulation],
) -> dict[str, Any]:
    """Our verifier's checks of a peer's samples: every check of ``verify._CHECKS`` but those of
    ``NOT_APPLICABLE`` (listed under ``not_applicable`` with the reason), and the collision check
    with the real shape (rotor disk about the sampled thrust axis, shape polyhedron) and the
    tilt bound at every sample. The same report as ``verify.verify`` otherwise (``ok``, ``checks``,
    ``min_clearance_m``, ``min_clearance_by_phase``: all of it ``near_task``)."""
    from . import verify as V

    t = np.asarray(samples.t, float)
    arrays = V._SampleArrays(t, samples)
    c = V._Context(
        scene,
        params,
        w_min,
        w_max,
        arrays,
        samples,
        list(manipulations),
        [],
        DEFAULT_ARM,
        1e-6,
        None,
    )
    checks = {name: step(c) for name, step in V._CHECKS if name not in NOT_APPLICABLE}
    checks["tilt"] = V._tilt(  # the arm works at every sample of a peer: the tilt bound too
        [
            ("stated", c.t, c.a_B, c.tol),
            ("from the positions", c.t[c.k], c.aB_fd, V.DERIVED_TILT_TOL),
        ],
        params.tilt_max,
        params.gravity,
    )
    checks["collision"], clearance, by_phase = _real_shape_collision(c, scene, params)
    return {
        "ok": all(ch["ok"] for ch in checks.values()),
        "checks": {k: checks[k] for k in V.CHECK_NAMES if k in checks},
        "not_applicable": dict(NOT_APPLICABLE),
        "min_clearance_m": clearance,
        "min_clearance_by_phase": by_phase,
    }


def _real_shape_collision(
    c: Any, scene: Scene, params: Params
) -> tuple[dict[str, Any], float | None, dict[str, float | None]]:
    """The verifier's collision check with every sample near a task: the rotor disk about the
    sampled thrust axis and the shape polyhedron, never the flying sphere."""
    from . import verify as V

    assert c.ee is not None  # the peer's samples always have the end-effector
    check, clearance, by_phase, _ = V._collision(
        c.t,
        c.p_B,
        c.ee[0],
        V.thrust_axis(c.a_B, params.gravity),
        np.ones(len(c.t), dtype=bool),
        c.yaw_near,
        list(scene.obstacles),
        params.r_S,
        params.l_C,
        params.rotor_thickness,
        c.tol,
        V.BROAD_PHASE,
    )
    return check, clearance, by_phase
