"""The coordinating layer alone against the theorems' bounds (spec 000 Sec. 6, 13, 13.1 item 7-8)."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from quadswarm.coordination import protocols as P
from quadswarm.coordination.bounds import fixed_time_bounds
from quadswarm.coordination.components import (
    FiniteTimeCoordination,
    FixedTimeCoordination,
    LinearCoordination,
    consensus_row,
)
from quadswarm.graph import Topology
from quadswarm.planning.polynomial import piecewise_constant_acceleration
from quadswarm.sim.virtual_layer import settling_times, simulate_virtual

RING = Topology.from_edges(4, [(1, 2), (2, 3), (3, 4), (4, 1)], [(1, 1.0)])
OFFSETS = np.array([[0.5, 0.5, 0], [-0.5, 0.5, 0], [-0.5, -0.5, 0], [0.5, -0.5, 0.0]])
LEADER = piecewise_constant_acceleration([0, 0, 0], [0.5, 0.5, 0], [0.0], [[0, 0, 0]])  # constant velocity
BOUND = fixed_time_bounds(RING, 3.0, 0.6, 3.5, 0.7, 4, 5, form="(15)")
DT = 1e-3        # spec 13.1 item 7: RK4 at 1 ms has a chatter floor ~4.7e-4
THRESH = 1e-2    # >= 10x that floor
HORIZON = 24.0   # > the tight bound 20.1 s


def settle(t, x, thresh=THRESH):
    return settling_times(t, x, OFFSETS, thresh)


def draw_states(rng, spread, n_runs):
    p = rng.uniform(-1, 1, (n_runs, 4, 3)) * spread[:, None, None]
    v = rng.uniform(-1, 1, (n_runs, 4, 3)) * spread[:, None, None]
    return p, v


@settings(max_examples=12)
@given(st.integers(0, 2**31 - 1))
def test_fixed_time_settles_before_the_theorem_bound_for_any_spread(seed):
    """Random initial states spanning 1e-3 .. 1e3 m (log-uniform): T < (15) tight bound."""
    rng = np.random.default_rng(seed)
    spread = 10.0 ** rng.uniform(-3, 3, 8)
    p, v = draw_states(rng, spread, 8)
    row = consensus_row(FixedTimeCoordination())[:11]
    t, x, status = simulate_virtual(RING, LEADER, np.tile(row, (8, 1)), p, v, OFFSETS, dt=DT,
                                    duration=HORIZON, record_every=10)
    assert np.all(status == 0)
    ts = settle(t, x)
    assert np.all(ts < BOUND.total_tight_s), (spread, ts, BOUND.total_tight_s)
    assert BOUND.total_tight_s < BOUND.total_lemma2_s


def test_fixed_time_settling_is_bounded_while_finite_time_grows_with_spread():
    spreads = np.array([1.0, 10.0, 100.0])
    rng = np.random.default_rng(7)
    base_p = rng.uniform(-1, 1, (1, 4, 3))
    p = base_p * spreads[:, None, None]
    v = np.zeros_like(p)
    fixed = np.tile(consensus_row(FixedTimeCoordination())[:11], (3, 1))
    finite = np.tile(consensus_row(FiniteTimeCoordination())[:11], (3, 1))
    t, xf, _ = simulate_virtual(RING, LEADER, fixed, p, v, OFFSETS, dt=DT, duration=HORIZON, record_every=10)
    t2, xn, _ = simulate_virtual(RING, LEADER, finite, p, v, OFFSETS, dt=DT, duration=60.0, record_every=10)
    tf, tn = settle(t, xf), settle(t2, xn)
    assert np.all(np.diff(tn) > 0), tn                      # finite-time: grows with the spread
    assert tn[2] > 3 * tn[0]
    assert np.all(tf < BOUND.total_tight_s), tf             # fixed-time: bounded
    assert tf[2] - tf[1] < tn[2] - tn[1]                    # and grows much less


def test_eq7_rendezvous_and_eq8_formation():
    """(7) is (8) with r = 0: the virtual agents meet the leader; with r they form the square."""
    rng = np.random.default_rng(3)
    p = rng.uniform(-3, 3, (1, 4, 3))
    v = np.zeros_like(p)
    row = np.tile(consensus_row(FixedTimeCoordination())[:11], (1, 1))
    t, x, _ = simulate_virtual(RING, LEADER, row, p, v, np.zeros((4, 3)), dt=DT, duration=10.0, record_every=100)
    np.testing.assert_allclose(x[-1, 0, 1:, 0:3], np.broadcast_to(x[-1, 0, 0, 0:3], (4, 3)), atol=2e-3)
    t, x, _ = simulate_virtual(RING, LEADER, row, p, v, OFFSETS, dt=DT, duration=10.0, record_every=100)
    np.testing.assert_allclose(x[-1, 0, 1:, 0:3] - x[-1, 0, 0, 0:3], OFFSETS, atol=2e-3)


def test_linear_protocol_converges_exponentially():
    row = consensus_row(LinearCoordination())[:11]
    assert row[P.C_PROTOCOL] == P.LINEAR
    p = np.full((1, 4, 3), 1.0)
    t, x, _ = simulate_virtual(RING, LEADER, row[None], p, np.zeros_like(p), OFFSETS, dt=DT, duration=30.0,
                               record_every=100)
    e = np.abs(x[:, 0, 1:, 0:3] - OFFSETS - x[:, 0, :1, 0:3]).max(axis=(1, 2))
    # log-error decreases roughly linearly: compare decay over two equal windows late in the run
    k1, k2, k3 = (np.searchsorted(t, s) for s in (10.0, 15.0, 20.0))
    r1, r2 = np.log(e[k1] / e[k2]), np.log(e[k2] / e[k3])
    assert r1 > 0 and abs(r1 - r2) / r1 < 0.2


def test_paper_style_bound_15prime_is_exceeded_for_large_spreads():
    """Spec 13 finding, checked here: (15') is not an upper bound for the leader-following case."""
    paper = fixed_time_bounds(RING, 3.0, 0.6, 3.5, 0.7, 4, 5, form="(15')")
    assert not paper.is_guarantee
    rng = np.random.default_rng(11)
    p, v = draw_states(rng, np.array([100.0, 300.0]), 2)
    row = consensus_row(FixedTimeCoordination())[:11]
    t, x, _ = simulate_virtual(RING, LEADER, np.tile(row, (2, 1)), p, v, OFFSETS, dt=DT, duration=HORIZON,
                               record_every=10)
    ts = settle(t, x)
    assert np.all(ts > paper.total_lemma2_s), (ts, paper.total_lemma2_s)
    assert np.all(ts < BOUND.total_tight_s)
