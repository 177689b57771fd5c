"""A constant formation's offsets are evaluated once per kernel call (quadswarm.sim.lane_support.offsets_static):
sound only if offsets_eval gives the same bits at every time, which these check on the built-in plans."""

import numpy as np
import pytest

from quadswarm import pipeline
from quadswarm.sim.lane_support import offsets_eval, offsets_static


def _plan(name: str, over: dict | None = None):
    rs = pipeline.build(pipeline.load(name, over or {})).groups[0]
    HT = np.ascontiguousarray(np.transpose(rs.h_coeffs, (1, 2, 3, 0)))   # as the kernel gets it (runner)
    return rs.h_breaks, HT, rs.simulation.duration


def _evaluations(h_b, HT, duration):
    """H at t = 0, inside the plan, at its breaks and past its end (held)."""
    ts = np.concatenate([[0.0, -1.0], np.linspace(0.0, duration, 37), h_b, [h_b[-1] + 5.0, 1e4]])
    out = []
    for t in ts:
        H = np.full((15, HT.shape[3]), np.nan)
        offsets_eval(h_b, HT, float(t), H)
        out.append(H)
    return out


def test_a_constant_square_is_static_and_evaluates_to_the_same_bits_at_every_time():
    h_b, HT, duration = _plan("paper-000-feasibility")
    assert offsets_static(HT)
    hs = _evaluations(h_b, HT, duration)
    for H in hs[1:]:
        assert H.tobytes() == hs[0].tobytes()           # bit for bit, signed zeros included
    assert np.all(hs[0][3:] == 0.0) and not np.all(hs[0][:3] == 0.0)


@pytest.mark.parametrize("over", [{}, {"formation.transition": {"start": 1.0, "end": 3.0,
                                                                  "to": [[-1, 0, 0], [0.5, 0.8, 0], [0.5, -0.8, 0]]}}])
def test_a_formation_is_static_exactly_when_its_offsets_do_not_move(over):
    """paper-002-open's triangle is constant; with a transition (Cor. 1) it changes shape in flight."""
    h_b, HT, duration = _plan("paper-002-open", over)
    hs = _evaluations(h_b, HT, duration)
    moving = any(H.tobytes() != hs[0].tobytes() for H in hs)
    assert moving == bool(over)
    assert offsets_static(HT) == (not moving)


def test_a_zero_higher_coefficient_that_is_not_zero_is_seen():
    h_b, HT, _ = _plan("paper-000-feasibility")
    if HT.shape[2] < 2:
        HT = np.concatenate([HT, np.zeros_like(HT)], axis=2)
    HT = HT.copy()
    HT[0, 1, 1, 2] = 1e-300                             # a velocity term, however small: not constant
    assert not offsets_static(HT)
