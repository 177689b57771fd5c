"""The bound study on the fast backend (quadswarm.analysis.bound_study): paper 000's virtual layer as a composition
with point masses, against the per-run reference integration of the virtual layer alone
(quadswarm.sim.virtual_layer.simulate_virtual) and the theorems' bound."""

import numpy as np
import pytest

from quadswarm import pipeline
from quadswarm.analysis.bound_study import bound_study, simulate_errors, virtual_errors
from quadswarm.coordination.bounds import fixed_time_bounds
from quadswarm.coordination.components import consensus_row
from quadswarm.planning.polynomial import piecewise_constant_acceleration
from quadswarm.scenarios.loader import topology_of
from quadswarm.sim.virtual_layer import simulate_virtual

FEAS = pipeline.load("paper-000-feasibility")
TOPO = topology_of(FEAS)
OFFSETS = np.asarray(FEAS.formation.offsets, float)
ROW = consensus_row(FEAS.coordination)[:11]
BOUND = fixed_time_bounds(TOPO, 3.0, 0.6, 3.5, 0.7, 4, 5, form="(15)")
CONSTANT = piecewise_constant_acceleration([0, 0, 0], [0.5, 0.5, 0], [0.0], [[0, 0, 0]])


def test_the_virtual_layer_on_point_masses_is_the_virtual_layer_alone():
    """The coordinating law reads only the virtual states and the plan, so the composition's virtual states are the
    reference integration's (same RK4, same step).  Before consensus the two agree to 1e-9 m (the laws are the same
    reconstruction in two forms, equal to a few ulp; measured here: 6e-17 m in the first second, 9e-16 m over the
    12 s); after it the non-Lipschitz sig^0.2 can amplify ulp differences (another vector width, FMA contraction)
    to the RK4 chatter floor (~5e-4 at 1 ms), so there the settling times are compared, to the record period."""
    rng = np.random.default_rng(4)
    spread = np.array([0.05, 3.0, 200.0])
    e = rng.uniform(-1, 1, (3, 4, 3)) * spread[:, None, None]
    w = rng.uniform(-1, 1, (3, 4, 3)) * spread[:, None, None]
    t, rec, status = simulate_errors(FEAS, e, w, dt=1e-3, duration=12.0)
    lead0 = CONSTANT(0.0, order=1)
    tr, ref, _ = simulate_virtual(TOPO, CONSTANT, np.tile(ROW, (3, 1)), lead0[0] + OFFSETS + e, lead0[1] + w,
                                  OFFSETS, dt=1e-3, duration=12.0, record_every=10)
    assert np.all(status == 0) and np.array_equal(t, tr) and rec.shape == ref.shape
    early = t <= 1.0
    assert np.abs(rec[early] - ref[early]).max() < 1e-9
    from quadswarm.analysis.metrics import settling_time
    a = settling_time(t, virtual_errors(rec, OFFSETS), 1e-2)
    b = settling_time(t, virtual_errors(ref, OFFSETS), 1e-2)
    assert np.all(np.isfinite(a)) and np.abs(a - b).max() <= 0.01 + 1e-12


def test_bound_study_reports_every_draw_below_the_rigorous_bound():
    res = bound_study(FEAS, draws=6, spread_range=(1e-2, 1e2), seed=5)
    assert res["spread"].shape == (6,) and np.all(np.isfinite(res["settling_s"])) and np.all(res["status"] == 0)
    assert np.all(res["settling_s"] < BOUND.total_tight_s)
    # larger spreads take longer (weakly): the largest spread is not the fastest to settle
    assert res["settling_s"][np.argmax(res["spread"])] > res["settling_s"].min()


def test_bound_study_spreads_are_spreads_of_the_initial_errors():
    """The spread is the size of the initial error relative to the leader (not of the absolute states):
    draws of spread below the 1e-2 settling threshold start already settled (settling time 0), and the
    scenario's switching-acceleration leader leaves a small residual neighbourhood that the study reports."""
    res = bound_study(FEAS, draws=8, spread_range=(1e-4, 3e-3), seed=2, duration=3.0)
    assert np.all(res["spread"] < 1e-2) and np.all(res["settling_s"] == 0.0)
    sw = bound_study(FEAS, draws=4, spread_range=(1.0, 10.0), seed=3, duration=8.0, constant_leader=False)
    assert 1e-5 < sw["residual_m"] < 1e-2                      # protocol (8) has no acceleration term
    assert sw["threshold_m"] == max(1e-2, 2 * sw["residual_m"]) and np.all(np.isfinite(sw["settling_s"]))


def test_bad_initial_errors_are_refused():
    with pytest.raises(ValueError, match=r"\(runs, 4, 3\)"):
        simulate_errors(FEAS, np.zeros((2, 3, 3)), np.zeros((2, 3, 3)))
    with pytest.raises(ValueError, match="finite"):
        simulate_errors(FEAS, np.full((1, 4, 3), np.nan), np.zeros((1, 4, 3)))
    with pytest.raises(ValueError, match="virtual states"):
        simulate_errors(pipeline.load(FEAS, {"coordination": {"protocol": "none"}}), np.zeros((1, 4, 3)),
                        np.zeros((1, 4, 3)))
    moving = pipeline.load(FEAS, {"formation.transition": {"start": 1.0, "end": 2.0, "to": (OFFSETS * 2).tolist()}})
    with pytest.raises(ValueError, match="formation.transition"):
        simulate_errors(moving, np.zeros((1, 4, 3)), np.zeros((1, 4, 3)))
