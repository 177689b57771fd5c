"""Faults (quadswarm.faults): agents dropping out, scheduled topology switches, the phases' graph checks."""

import json

import numpy as np
import pytest
from ring_scenario import SPREAD, ring

from quadswarm.analysis.metrics import run_metrics
from quadswarm.errors import ConfigError
from quadswarm.scenarios import build_run_set
from quadswarm.sim.runner import simulate

EDGES = [[1, 2], [2, 3], [3, 4], [4, 1]]


def base(**over):
    """Paper 000's ring of four followers (leader linked to 1), linear consensus, from the (3, 5) m start."""
    return ring(["position", "virtual_position", "reference_position"], SPREAD, 3.0, **over)


def run(s, **kw):
    return simulate(build_run_set(s), **kw)


def test_a_dropped_agent_stops_influencing_its_neighbours_from_the_drop_on():
    """Agent 3 drops out at 1 s (no re-wiring).  Its neighbours then fly exactly as in a run where agent 3
    stays in the air but every link to and from it is cut at 1 s (a topology switch): whatever agent 3
    does after 1 s (frozen here, flying there) reaches nobody.  Before 1 s both equal the unperturbed run;
    after it they differ from it; the dropped agent's state is frozen."""
    drop = run(base(faults={"dropouts": [{"agent": 3, "at_s": 1.0}], "rewire": "none"}))
    cut = run(base(**{"topology.switches": [{"at_s": 1.0, "edges": [[1, 2], [4, 1]], "leader_links": [[1, 1.0]]}]}))
    plain = run(base())
    others = [0, 1, 2, 4]
    np.testing.assert_array_equal(drop.position.values[:, 0, others], cut.position.values[:, 0, others])
    np.testing.assert_array_equal(drop.virtual_position.values[:, 0, others],
                                  cut.virtual_position.values[:, 0, others])
    t = drop.time.values
    before = t <= 1.0
    np.testing.assert_array_equal(drop.position.values[before], plain.position.values[before])
    assert np.abs(drop.position.values[~before][:, 0, 2] - plain.position.values[~before][:, 0, 2]).max() > 1e-3
    after = t >= 1.0 + 0.002
    frozen = drop.position.values[after, 0, 3]
    np.testing.assert_array_equal(frozen, np.broadcast_to(frozen[:1], frozen.shape))
    assert int(drop.status.values[0]) == 0
    np.testing.assert_array_equal(drop.dropped_at.values[0], [np.inf, np.inf, np.inf, 1.0, np.inf])


def test_lost_connectivity_is_reported_per_phase():
    """Dropping agent 1 (the only one linked to the leader) without re-wiring cuts every follower off from
    the leader: that phase is reported (1 s to the end); re-wiring gives agent 1's leader link to its ring
    neighbours 2 and 4, so the graph stays connected."""
    none = run(base(faults={"dropouts": [{"agent": 1, "at_s": 1.0}], "rewire": "none"}))
    info = json.loads(none.attrs["connectivity"])
    assert [p["start_s"] for p in info] == [0.0, 1.0] and info[0]["unreachable"] == []
    assert info[1]["unreachable"] == [2, 3, 4] and info[1]["dropped"] == [1]
    m = run_metrics(none)
    assert m[0]["disconnected_s"] == pytest.approx(2.0)
    auto = run(base(faults={"dropouts": [{"agent": 1, "at_s": 1.0}], "rewire": "auto"}))
    info = json.loads(auto.attrs["connectivity"])
    assert info[1]["unreachable"] == [] and run_metrics(auto)[0]["disconnected_s"] == 0.0


def test_the_formation_error_leaves_a_dropped_agent_out():
    """With agent 3 dropped (frozen far from its slot) the others still settle; the formation error is theirs."""
    fixed = {"protocol": "fixed-time", "alpha1": 3.0, "beta1": 0.6, "alpha2": 3.5, "beta2": 0.7, "p": 4, "q": 5}
    s = base(**{"simulation.duration": 8.0, "coordination": fixed,
                "faults": {"dropouts": [{"agent": 3, "at_s": 0.5}]}})
    ds = run(s)
    m = run_metrics(ds)[0]
    assert np.isfinite(m["formation_time_s@0.05"]) and m["final_formation_error_m"] < 0.05, m
    # agent 3 itself is far from its slot at the end (it froze at 0.5 s): without the mask the error stays large
    p, ref = ds.position.values[-1, 0], ds.reference_position.values[-1, 0]
    assert np.linalg.norm((p[3] - p[0]) - (ref[3] - ref[0])) > 0.5


def test_no_phases_is_the_unperturbed_run_bit_for_bit():
    a = run(base())
    b = run(base(faults={"dropouts": [], "rewire": "auto"}))
    np.testing.assert_array_equal(a.position.values, b.position.values)


@pytest.mark.parametrize("over, field", [
    ({"faults": {"dropouts": [{"agent": 9, "at_s": 1.0}]}}, "faults.dropouts[0].agent"),
    ({"faults": {"dropouts": [{"agent": 0, "at_s": 1.0}]}}, "faults.dropouts[0].agent"),
    ({"faults": {"dropouts": [{"agent": 1, "at_s": 1.0}], "rewire": "sometimes"}}, "faults.rewire"),
    ({"topology.switches": [{"at_s": 1.0, "edges": [[1, 7]]}]}, "topology.switches[0]"),
    ({"faults": {"dropouts": [{"agent": 2, "at_s": 1.0}]}, "simulation.backend": "reference"}, "faults")])
def test_bad_faults_name_the_field(over, field):
    with pytest.raises(ConfigError) as e:
        run(base(**over))
    assert e.value.field.startswith(field), e.value.field


def test_a_run_without_events_has_the_phase_of_the_general_path():
    """Without switches, drop-outs or rotor faults the phases come from the topology's CSR (no dense scans):
    every array and the connectivity record equal the general path's (``phases_of`` without the built
    topology), for the ring and for a chain (unreachable followers are refused earlier; tests/test_graph.py
    checks the search)."""
    from quadswarm.faults import phases_of
    for s in (base(), base(**{"topology.edges": [[1, 2], [2, 3], [3, 4]]})):
        rs = build_run_set(s).groups[0]
        sc, dt, dur = rs.runs[0].scenario, rs.simulation.dt, rs.simulation.duration
        fast, general = phases_of(sc, dt, dur, rs.topology), phases_of(sc, dt, dur, None)
        for f in ("steps", "indptr", "indices", "weights", "dropped", "rotor"):
            a, b = getattr(fast, f), getattr(general, f)
            assert a.dtype == b.dtype and a.shape == b.shape, f
            np.testing.assert_array_equal(a, b, err_msg=f)
        assert fast.info == general.info and fast.info[0]["unreachable"] == []
