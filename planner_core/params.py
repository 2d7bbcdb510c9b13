"""Planner parameters, with the paper's values (Sec. VI) as defaults.

Units are SI and written in each field's description. Angles that people edit are in degrees
(``*_deg``); the planner converts them once (``Params.grasp_cone`` and friends, in radians).
A scene's ``params`` object overrides any subset of these fields by name.
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from .errors import FieldProblem

PAPER_W_MIN = (-0.06, -0.06, -0.60)
PAPER_W_MAX = (0.06, 0.06, -0.40)


def _f(
    default: float,
    desc: str,
    gt: float | None = 0.0,
    ge: float | None = None,
    le: float | None = None,
) -> Any:  # a field default, as pydantic's own ``Field`` is typed
    return Field(
        default,
        description=desc,
        gt=gt if ge is None else None,
        ge=ge,
        le=le,
        allow_inf_nan=False,
        strict=True,
    )


class Params(BaseModel):
    """Every tunable of the planner. Immutable; make a new one with ``model_copy(update=...)``."""

    # Strict: "5" is not 5, 7.0 is not the integer 7, true is not 1 (a file says what it means).
    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)

    # Collision loop (Sec. V-C)
    alpha: float = _f(
        3.0, "Gain of the collision weight update lambda += alpha ||T_L - T_R|| [1/m]", le=1000.0
    )
    r_S: float = _f(
        0.50, "Radius of the sphere that bounds the flying robot, and of the rotor disk [m]", le=5.0
    )
    rotor_thickness: float = _f(
        0.10,
        "Thickness of the rotor disk (a cylinder of radius r_S centred on the base, "
        "normal to the thrust) that with the shape polyhedron is the robot near a task [m]",
        le=1.0,
    )
    l_C: float = _f(
        0.06, "Size of the open gripper in the shape polyhedron's lower vertices [m]", le=0.5
    )
    l_S: float = _f(
        0.20, "Margin of the local collision map box around base and object [m]", le=5.0
    )
    collision_max_iterations: int = Field(
        25, ge=1, le=500, description="Cap on collision-loop QP iterations"
    )
    collision_sample_dt: float = _f(
        0.005, "Sampling step of the collision check along the EE trajectory [s]", ge=0.001, le=0.05
    )

    # Limits (Sec. VI)
    base_v_max: float = _f(
        0.5, "Per-axis velocity limit of the quadcopter base [m/s]", ge=0.05, le=20.0
    )
    base_a_max: float = _f(
        1.0,
        "Per-axis acceleration limit of the quadcopter base, below gravity (the thrust "
        "cannot pull downwards) [m/s^2]",
        ge=0.05,
        le=20.0,
    )
    ee_v_max: float = _f(0.5, "Per-axis velocity limit of the end-effector [m/s]", ge=0.01, le=10.0)
    ee_a_max: float = _f(
        2.0, "Per-axis acceleration limit of the end-effector [m/s^2]", ge=0.05, le=50.0
    )

    # Manipulation
    t_grip: float = _f(
        1.0,
        "Time the gripper needs to close or open, while the EE holds still [s]",
        ge=0.01,
        le=60.0,
    )
    approach_elevation_deg: float = _f(
        20.0,
        "Elevation above the horizontal of a side approach: the base comes in along its flight "
        "direction, raised by this angle [deg] (docs/deviations.md, 'Near a task')",
        ge=0.0,
        le=90.0,
    )
    approach_order: Literal["arm_clear", "flight"] = Field(
        "arm_clear",
        description="Order of the valid approach directions: 'arm_clear' tries first those along "
        "which the retracted arm keeps clear of every obstacle (in the order of 'flight'), then "
        "those where the arm must dodge; 'flight': along the flight direction first, straight up, "
        "then the compass directions, as the paper's example 1 comes in to show the arm's "
        "collision avoidance (docs/deviations.md, 'Near a task')",
    )
    hover_distance_max: float = _f(
        1.5,
        "Furthest the hover point (where the robot model switches from the "
        "sphere to its real shape) may lie from the base's grasp position [m]",
        le=10.0,
    )
    approach_tube_halfwidth: float = _f(
        0.02,
        "Half width of the straight tube the base flies in between the "
        "hover point and its grasp position [m]",
        le=0.2,
    )
    base_helps_candidates: int = Field(
        20,
        ge=0,
        le=200,
        description="How many other base grasp positions, "
        "approach directions and yaws the base-helps step may try per task (0: off)",
    )
    grasp_cone_deg: float = _f(
        30.0, "Half angle gamma of the grasp cone around the vertical [deg]", le=80.0
    )
    tau_C: float = Field(
        0.6,
        gt=0.0,
        lt=1.0,
        description="Fraction of the reach after which the EE stays in the grasp cone",
    )

    # Workspace (Sec. III-B)
    workspace: Literal["arm", "paper"] = Field(
        "arm",
        description="'arm': revised workspace computed from the default Delta arm; "
        "'paper': the paper's w_min, w_max",
    )
    tilt_max_deg: float = _f(
        8.0, "Roll and pitch bound used for the tilted workspaces [deg]", le=30.0
    )

    # Trajectories (Sec. IV, V-B)
    base_degree: int = Field(
        7, ge=5, le=11, description="Degree of each base Bezier segment (min jerk needs >= 5)"
    )
    ee_degree: int = Field(
        10,
        ge=5,
        le=14,
        description="Degree n_E of the end-effector Bezier (rest at both ends fixes 6 of its "
        "control points: a low degree leaves the reach little freedom)",
    )
    base_qp_solver: Literal["clarabel", "osqp"] = Field(
        "clarabel",
        description="Solver of the base corridor QP: 'clarabel' (interior point; 10x faster and "
        "exact on these ill-conditioned QPs, see docs/performance.md) or 'osqp'",
    )
    speed_fraction: float = Field(
        1.0,
        gt=0.05,
        le=1.0,
        strict=True,
        allow_inf_nan=False,
        description="Fraction of the base's velocity and acceleration limits a flight may use: "
        "1 flies as fast as the limits allow, 0.6 gives gentle flights (the planner's style "
        "before 2026-12-15)",
    )
    time_retries: int = Field(
        6,
        ge=0,
        le=20,
        description="How often a leg's durations are lengthened after an "
        "infeasible QP before the plan fails",
    )
    time_growth: float = Field(
        1.3, gt=1.0, le=3.0, description="Factor applied to a leg's durations on each retry"
    )

    # Corridor (Sec. IV-B)
    corridor_overlap_radius: float = _f(
        0.05, "Radius of the ball consecutive corridor polyhedra must share [m]", le=0.5
    )
    corridor_local_box: float = _f(
        1.5, "Half size of the local obstacle box around a path segment [m]", ge=0.1, le=20.0
    )

    # Verification
    sample_dt: float = _f(
        0.01, "Sampling step of the plan samples and of the verifier [s]", ge=0.005, le=0.01
    )
    gravity: float = _f(9.81, "Gravitational acceleration [m/s^2]", ge=1.0, le=30.0)

    @model_validator(mode="before")
    @classmethod
    def _renamed(cls, data: Any) -> Any:
        # ``time_alloc_fraction`` (the trapezoid's share of the limits) became ``speed_fraction``:
        # the same number asks for the same gentleness, so old scene files keep their meaning.
        if isinstance(data, dict) and "time_alloc_fraction" in data:
            data = dict(data)
            old = data.pop("time_alloc_fraction")
            if "speed_fraction" in data:
                raise FieldProblem(
                    "time_alloc_fraction",
                    "is the old name of speed_fraction; give only one of them",
                )
            data["speed_fraction"] = old
        return data

    @model_validator(mode="after")
    def _thrust_pulls_up(self) -> "Params":
        if self.base_a_max >= self.gravity:
            raise FieldProblem(
                "base_a_max",
                f"{self.base_a_max:g} m/s^2 must be below gravity {self.gravity:g} "
                "m/s^2: the base cannot accelerate downwards faster than it falls",
            )
        return self

    # Derived values in radians; one place converts degrees.
    @property
    def grasp_cone(self) -> float:
        """Grasp cone half angle gamma [rad]."""
        return math.radians(self.grasp_cone_deg)

    @property
    def approach_elevation(self) -> float:
        """Elevation of a side approach [rad]."""
        return math.radians(self.approach_elevation_deg)

    @property
    def tilt_bound(self) -> float:
        """Largest tilt [rad] the base's acceleration limits allow: ``atan(sqrt 2 a / (g - a))``
        (both horizontal axes at ``a``, falling at ``a``); the rotor disk never tilts more."""
        a = self.base_a_max
        return math.atan2(math.sqrt(2.0) * a, max(self.gravity - a, 1e-9))

    @property
    def tilt_max(self) -> float:
        """Roll/pitch bound [rad]."""
        return math.radians(self.tilt_max_deg)

    def reach_time(self, travel: float) -> float:
        """Duration [s] of the reach ``t_G - t_B`` (and of the retract) for an arm travel of
        ``travel`` [m].

        The paper's ``2 v_Emax / a_Emax`` (0.5 s) is kept as the lower bound. Limits imposed on
        Bezier control points are conservative: from rest to rest under them a 0.1 m reach at
        2 m/s^2 needs 0.8 s at degree 7 and 0.7 s at degree 10 (exact min jerk: 0.54 s). We take
        ``max(2 v/a, sqrt(12 travel / a))`` (docs/deviations.md)."""
        return max(
            2.0 * self.ee_v_max / self.ee_a_max, math.sqrt(12.0 * max(travel, 0.0) / self.ee_a_max)
        )


PAPER_PARAMS = Params()
