"""The plan rows of every lane (quadswarm.sim.lane_support.plan_lanes): one run (``m = 1``) has its own loop over
agents (vectorised); it must write the bits that the batch loop writes for the same run."""

import numpy as np
import pytest

from quadswarm import pipeline
from quadswarm.signals import PLAN_OFF, PLAN_POS
from quadswarm.sim.lane_support import N_PLAN, plan_lanes


def _rows(rs, t: float, m: int) -> np.ndarray:
    """``PL`` after :func:`plan_lanes` at ``t`` for ``m`` copies of the group's first run (NaN where not written)."""
    n1 = rs.n_agents
    n = n1 * m
    HT = np.ascontiguousarray(np.transpose(rs.h_coeffs, (1, 2, 3, 0)))   # as the kernel gets it (runner)
    PL = np.full(N_PLAN * n, np.nan)
    plan_lanes(t, rs.leader.breaks, rs.leader.coeffs, np.ascontiguousarray(rs.h_breaks), HT,
               np.zeros(m, np.int64), m, n1, n, PL, np.empty((5, 3)), np.empty((15, n1)), False)
    return PL.reshape(N_PLAN, n1, m)


MOVING = {"formation.transition": {"start": 1.0, "end": 3.0, "to": [[-1, 0, 0], [0.5, 0.8, 0], [0.5, -0.8, 0]]}}


@pytest.mark.parametrize("name,over", [("paper-002-open", {}), ("paper-002-open", MOVING),
                                       ("paper-000-feasibility", {}), ("distributed-law-piecewise-leader", {})])
def test_one_run_writes_the_bits_of_the_batch_loop(name, over):
    """Constant formations and one that changes shape between 1 and 3 s (Cor. 1: every offset row and derivative
    moves, so a row written from the wrong column shows), before, inside and after the change and past the plan."""
    rs = pipeline.build(pipeline.load(name, over)).groups[0]
    for t in (0.0, 0.37, 1.37, 2.5, 0.5 * rs.simulation.duration, rs.simulation.duration + 3.0):
        one = _rows(rs, t, 1)[:, :, 0]
        batch = _rows(rs, t, 3)
        for k in range(3):               # every run of the batch has the single run's rows, bit for bit
            np.testing.assert_array_equal(batch[:, :, k], one)
        written = ~np.isnan(one).all(axis=1)
        assert written.sum() == 30       # the 30 time-dependent rows (the yaw rows are plan_static's)
        # the rows are the leader's plan plus each agent's offset: the position's x minus the offset's x is the
        # leader's x at every agent, one value (to the rounding of the sum: 1e-12 relative)
        lead_x = one[PLAN_POS] - one[PLAN_OFF]
        assert np.ptp(lead_x) <= 1e-12 * max(1.0, np.abs(one[PLAN_POS]).max())
