"""The generated kernel's edge pass (quadswarm.sim.generated): each edge of an antisymmetric pair law evaluated once.

A group of at least ``EDGE_MIN_RUNS`` runs takes the edge pass, a single run the slot pass (every lane and
neighbour slot), so "the same run alone and in a batch" compares the two passes.  They must give the same
bits (the batch-invariance rule of the results, and the argument of the pass: ``pair(j, i) = -pair(i, j)``
exactly, the sums formed in the same CSR order); ``edge_pass_groups`` shows which pass each group takes.
"""

import numpy as np
import pytest
from ring_scenario import SPREAD, ring

from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.sim.lane_support import EDGE_MIN_RUNS
from quadswarm.sim.runner import edge_pass_groups, simulate
from quadswarm.sim.status import RUNNING


def _alone_and_in_a_batch(s, channels=("position",)):
    g = build_run_set(s).groups[0]
    one = g.subset(np.array([0]))
    batch = g.subset(np.zeros(EDGE_MIN_RUNS + 1, dtype=np.int64))
    rng = np.random.default_rng(3)
    shift = rng.uniform(-0.3, 0.3, (EDGE_MIN_RUNS, batch.n_agents - 1, 2))
    batch.x0[1:, 1:, 0:2] += shift
    if g.composition.components["coordinate"].state:        # the virtual layer starts elsewhere too
        s0 = g.composition.offsets["coordinate"]
        batch.x0[1:, 1:, s0:s0 + 2] += shift
    assert edge_pass_groups(one) == [False]
    assert edge_pass_groups(batch) == [True]
    alone, many = simulate(one), simulate(batch)
    assert many.status.values.tolist() == [RUNNING] * (EDGE_MIN_RUNS + 1)
    for ch in channels:
        np.testing.assert_array_equal(many[ch].values[:, 0], alone[ch].values[:, 0])
        assert not np.array_equal(many[ch].values[:, 1], many[ch].values[:, 0])   # the batch's runs differ
    return alone, many


@pytest.mark.parametrize("controller", ["continuous", "sampled"])
def test_paper000_fixed_time_gives_the_slot_pass_bits(controller):
    s = with_overrides(load_scenario("paper-000-feasibility"),
                       {"simulation.duration": 1.0, "simulation.record": ["position", "virtual_position"],
                        "simulation.record_dtype": "float64", "simulation.controller": controller})
    _alone_and_in_a_batch(s, ("position", "virtual_position"))


def test_a_topology_switch_and_a_dropout_give_the_slot_pass_bits():
    """The edge tables follow the phases' weights: a link cut at 0.4 s, agent 3 gone at 0.8 s."""
    s = ring(["position", "virtual_position"], SPREAD, 1.2,
             **{"topology.switches": [{"at_s": 0.4, "edges": [[1, 2], [2, 3], [3, 4]], "leader_links": [[1, 1.0]]}],
                "faults": {"dropouts": [{"agent": 3, "at_s": 0.8}], "rewire": "none"}})
    _alone_and_in_a_batch(s, ("position", "virtual_position"))


def test_paper002_formation_law_gives_the_slot_pass_bits():
    s = with_overrides(load_scenario("paper-002-open"), {"simulation.duration": 1.0, "simulation.record": ["position"]})
    _alone_and_in_a_batch(s)


def test_no_edge_pass_with_a_network():
    """With a network each side of a link uses the other's packet of its own send time: not one value."""
    s = ring(["position"], SPREAD, 0.2, **{"network": {"delay_s": 0.01}})
    g = build_run_set(s).groups[0]
    assert edge_pass_groups(g.subset(np.zeros(EDGE_MIN_RUNS + 1, dtype=np.int64))) == [False]
