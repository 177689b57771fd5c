"""Graph: Laplacian/H properties and the checks that refuse bad topologies (spec 000 Sec. 3)."""

import numpy as np
import pytest

from quadswarm.errors import ConfigError
from quadswarm.graph import Topology


def ring():
    return Topology.from_edges(4, [(1, 2), (2, 3), (3, 4), (4, 1)], [(1, 1.0)])


def test_laplacian_rows_sum_to_zero_and_H_is_L_plus_B():
    t = ring()
    L = t.laplacian()
    np.testing.assert_allclose(L.sum(axis=1), 0.0, atol=1e-15)
    np.testing.assert_allclose(t.H(), t.follower_laplacian() + np.diag([1.0, 0, 0, 0]))


def test_ring_spectrum_matches_closed_form():
    # spec 000 Sec. 6.3: eig(H) = {0.18639, 2, 2.47068, 4.34292}, lambda_2(L) = 2
    t = ring()
    np.testing.assert_allclose(np.linalg.eigvalsh(t.H()), [0.18639, 2.0, 2.47068, 4.34292], atol=5e-6)
    assert t.lambda_2() == pytest.approx(2.0, abs=1e-12)
    assert t.lambda_min_H() == pytest.approx(0.18639, abs=5e-6)
    assert t.n_edges_undirected() == 4


def test_lemma1_of_paper002_minus_inverse_L1_L2_is_ones():
    # spec 002 Sec. 8.2 topology: every follower hears the leader, chain 1-2-3
    t = Topology.from_edges(3, [(1, 2), (2, 3)], [(1,), (2,), (3,)])
    L1, L2 = t.H(), t.L2()
    np.testing.assert_allclose(-np.linalg.solve(L1, L2).ravel(), np.ones(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.eigvalsh(L1), [1.0, 2.0, 4.0], atol=1e-12)


def test_H_positive_definite_iff_each_component_pinned():
    # two components {1,2} and {3,4}; only the first is pinned -> singular
    t = Topology.from_edges(4, [(1, 2), (3, 4)], [(1,)])
    assert t.lambda_min_H() == pytest.approx(0.0, abs=1e-12)
    t2 = Topology.from_edges(4, [(1, 2), (3, 4)], [(1,), (3,)])
    assert t2.lambda_min_H() > 0


def test_weighted_power_changes_weights_only():
    t = Topology.from_edges(3, [(1, 2, 4.0), (2, 3, 9.0)], [(1, 1.0)])
    h = t.H(0.5)
    assert h[0, 1] == pytest.approx(-2.0) and h[1, 2] == pytest.approx(-3.0)


def test_unreachable_follower_refused_naming_the_field():
    t = Topology.from_edges(3, [(1, 2)], [(1,)])  # follower 3 isolated
    with pytest.raises(ConfigError) as e:
        t.validate(require_undirected=True)
    assert e.value.field == "topology.edges" and "[3]" in str(e.value)


def test_reachability_follows_the_direction_of_reception():
    """a_ij > 0 is "i receives from j": information flows j -> i, so 2 receiving nothing is cut off even though
    1 receives from it; reversing the edge reaches it (and a follower behind it)."""
    cut = Topology.from_edges(3, [(1, 2), (3, 2)], [(1,)], directed=True)
    assert cut.unreachable_followers() == [2, 3]
    fed = Topology.from_edges(3, [(2, 1), (3, 2)], [(1,)], directed=True)
    assert fed.unreachable_followers() == []


def test_directed_follower_graph_refused_when_theorems_need_undirected():
    t = Topology.from_edges(3, [(2, 1), (3, 2)], [(1,)], directed=True)  # directed chain 0->1->2->3
    t.validate(require_undirected=False)
    with pytest.raises(ConfigError) as e:
        t.validate(require_undirected=True)
    assert e.value.field == "topology.directed"


@pytest.mark.parametrize("edges,field", [
    ([(1, 1)], "topology.edges[0]"),
    ([(1, 7)], "topology.edges[0]"),
    ([(1, 2, -1.0)], "topology.edges[0]"),
])
def test_malformed_edges(edges, field):
    with pytest.raises(ConfigError) as e:
        Topology.from_edges(3, edges, [(1,)])
    assert e.value.field == field


def test_csr_lists_exactly_the_in_neighbours():
    t = ring()
    indptr, idx, w = t.csr()
    got = {i: sorted(idx[indptr[i]:indptr[i + 1]].tolist()) for i in range(5)}
    assert got == {0: [], 1: [0, 2, 4], 2: [1, 3], 3: [2, 4], 4: [1, 3]}
    assert np.all(w == 1.0)
    weighted = Topology.from_edges(3, [(1, 3, 2.5), (2, 3, 4.0)], [(1, 0.5)])
    indptr, idx, w = weighted.csr()        # each agent's neighbours ascending, with their weights
    assert indptr.tolist() == [0, 0, 2, 3, 5] and idx.tolist() == [0, 3, 3, 1, 2]
    assert w.tolist() == [0.5, 2.5, 4.0, 2.5, 4.0]


def test_chain_topology_spectrum_paper002_check1():
    # spec 002 check 1: leader -> 1 only, chain 1-2-3: eig(L1) ~ {0.198, 1.555, 3.247}
    t = Topology.from_edges(3, [(1, 2), (2, 3)], [(1,)])
    np.testing.assert_allclose(np.linalg.eigvalsh(t.H()), [0.198062, 1.554958, 3.246980], atol=1e-6)
    np.testing.assert_allclose(-np.linalg.solve(t.H(), t.L2()).ravel(), np.ones(3), atol=1e-12)


def test_a_weight_whose_products_overflow_is_refused_naming_the_link():
    """1e308 passes "finite and > 0" but the certificates' Laplacian sums overflow (RuntimeWarning, then NaN):
    refused at load with the field; the bound itself is accepted."""
    from quadswarm.graph import MAX_WEIGHT
    with pytest.raises(ConfigError, match=r"<= 1e\+06") as e:
        Topology.from_edges(2, [(1, 2, 1.0)], [(1, 1e308)])
    assert e.value.field == "topology.leader_links[0]"
    with pytest.raises(ConfigError) as e:
        Topology.from_edges(2, [(1, 2, 2 * MAX_WEIGHT)], [(1, 1.0)])
    assert e.value.field == "topology.edges[0]"
    assert Topology.from_edges(2, [(1, 2, MAX_WEIGHT)], [(1, MAX_WEIGHT)]).H()[0, 0] == 2 * MAX_WEIGHT


def test_reachability_from_the_csr_is_the_dense_search():
    """``unreachable_followers_csr`` (the phases of a run without events) finds what the dense search finds,
    and ``csr()`` (computed once per topology) hands out copies a caller cannot spoil."""
    from quadswarm.graph import unreachable_followers, unreachable_followers_csr
    cases = [Topology.from_edges(3, [(1, 2), (3, 2)], [(1,)], directed=True),
             Topology.from_edges(3, [(2, 1), (3, 2)], [(1,)], directed=True),
             Topology.from_edges(3, [(1, 2)], [(1,)]), ring()]
    found = []
    for t in cases:
        indptr, idx, _ = t.csr()
        found.append(unreachable_followers_csr(indptr, idx))
        assert found[-1] == unreachable_followers(t.adjacency) == t.unreachable_followers()
    assert found[:3] == [[2, 3], [], [3]]
    t = ring()
    indptr, idx, w = t.csr()
    w[:] = -1.0
    idx[:] = 0
    again = t.csr()
    assert np.all(again[2] == 1.0) and again[1].tolist() != idx.tolist()
