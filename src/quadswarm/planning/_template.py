"""Template: a plan-stage component (a leader reference).  Copy this file to add your own.

This example flies through ``waypoints`` (m), resting at each: consecutive rest-to-rest
minimum-jerk quintics, each lasting ``segment_duration`` (s), held at the last waypoint.

A plan component turns its ``leader`` block into a :class:`~quadswarm.planning.components.LeaderPlan`
whose ``trajectory`` is a :class:`~quadswarm.planning.polynomial.PiecewisePolynomial` (ascending
powers in time local to each piece, derivatives to order 4 are evaluated by the engine).  Every
leader block has ``mode: prescribed | tracked``.
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from quadswarm import Component, register
from quadswarm.config import PositiveFloat, Strict, Vec3
from quadswarm.planning.components import LeaderPlan, obstacles_of, quintic_blend
from quadswarm.planning.polynomial import PiecewisePolynomial

NAME = "waypoints"


class WaypointsLeader(Strict):
    """Rest-to-rest minimum-jerk segments through ``waypoints`` (at least two), ``segment_duration`` s each."""

    kind: Literal["waypoints"] = "waypoints"
    mode: Literal["prescribed", "tracked"] = "prescribed"
    waypoints: Annotated[list[Vec3], Field(min_length=2)] = [(0.0, 0.0, 1.0), (5.0, 0.0, 1.0), (5.0, 5.0, 2.0)]
    segment_duration: PositiveFloat = 5.0


def plan(cfg: WaypointsLeader, ctx) -> LeaderPlan:
    pts = np.asarray(cfg.waypoints, float)
    T = cfg.segment_duration
    pieces = [quintic_blend(a, b, k * T, (k + 1) * T) for k, (a, b) in enumerate(zip(pts[:-1], pts[1:],
                                                                                     strict=True))]
    breaks = np.array([0.0] + [p.breaks[1] for p in pieces])
    coeffs = np.concatenate([p.coeffs for p in pieces])
    return LeaderPlan(PiecewisePolynomial(breaks, coeffs), cylinders=obstacles_of(ctx.scenario))


COMPONENT = register(Component(
    stage="plan", name=NAME, config=WaypointsLeader, row=lambda cfg, ctx: np.zeros(1), plan=plan,
    equations="rest-to-rest minimum-jerk segments (template)"), replace=True)
