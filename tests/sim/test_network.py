"""The network stage (quadswarm.network): delay, loss, message rate, range -- behaviour, not bookkeeping.

Every test runs the paper-000 composition (Euler-angle vehicle, PID, consensus) on the generated kernel, so
they share one compiled kernel.
"""

import math

import numpy as np
import pytest
from ring_scenario import SPREAD, ring

from quadswarm.errors import ConfigError
from quadswarm.scenarios import build_run_set, with_overrides
from quadswarm.scenarios.loader import parse_scenario
from quadswarm.sim.runner import simulate

EDGES = [[1, 2], [2, 3], [3, 4], [4, 1]]
LEADER_LINKS = [[1, 1.0]]


def base(**over):
    """Four followers on a ring, leader linked to agent 1, linear consensus, short horizon."""
    return ring(["position", "virtual_position", "virtual_velocity"], **over)


def run(s, **kw):
    return simulate(build_run_set(s), **kw)


@pytest.fixture(scope="module")
def spread():
    """The comparison's (3, 5) m start: the consensus has work to do for the whole horizon."""
    return base(**{"initial.positions": SPREAD})


def test_an_ideal_network_is_the_unperturbed_loop_bit_for_bit(spread):
    a = run(spread)
    b = run(with_overrides(spread, {"network": {"delay_s": 0.0, "loss": 0.0, "seed": 7}}))
    np.testing.assert_array_equal(a.position.values, b.position.values)
    np.testing.assert_array_equal(a.virtual_velocity.values, b.virtual_velocity.values)
    # and a real network changes the result (the comparison above can fail)
    c = run(with_overrides(spread, {"network": {"delay_s": 0.04}}))
    assert np.nanmax(np.abs(c.position.values - a.position.values)) > 1e-3


def _tau_star(kv: float) -> float:
    """pi / (2 kv lambda_max(H)), H = L + diag(b) of the ring and its leader link (Olfati-Saber & Murray 2004)."""
    n = 4
    L = np.zeros((n, n))
    for i, j in EDGES:
        L[i - 1, j - 1] = L[j - 1, i - 1] = -1.0
    L += np.diag(-L.sum(axis=1))
    H = L + np.diag([1.0, 0.0, 0.0, 0.0])
    return math.pi / (2.0 * kv * np.linalg.eigvalsh(H).max())


def test_a_uniform_delay_destabilises_the_linear_velocity_consensus_at_tau_star():
    """The velocity layer of the linear protocol is v' = -kv (H (x) I3) v(t - tau) when both sides of every
    link are delayed alike (own_state: same-time); its characteristic roots s = -kv lambda e^(-s tau) cross the
    imaginary axis at tau* = pi / (2 kv lambda_max).  5 % either side of tau* the dominant mode grows or decays
    by exp(+-0.14) per period (d Re s / d tau = omega^2 / (1 + pi^2 / 4) at the crossing), i.e. ~x14 over
    the 19 periods simulated: a margin no quantisation of the delay to the 1 ms step (0.3 % of tau*) can flip."""
    kv = 1.0
    tau = _tau_star(kv)
    period = 4.0 * tau                              # omega = kv lambda_max = pi / (2 tau*)
    dur = math.ceil(19 * period)
    out = {}
    for f in (0.95, 1.05):
        s = base(**{"coordination.kv": kv, "coordination.kp": 1.0, "simulation.dt": 0.001,
                    "simulation.duration": float(dur),
                    "leader": {"kind": "hover", "mode": "prescribed", "position": [0.0, 0.0, 0.0]},
                    "initial.velocities": [[0.05, 0.0, 0.0], [-0.05, 0.0, 0.0], [0.05, 0.0, 0.0], [-0.05, 0.0, 0.0]],
                    "network": {"delay_s": f * tau, "own_state": "same-time"}})
        ds = run(s)
        assert int(ds.status.values[0]) == 0
        t = ds.time.values
        e = np.abs(ds.virtual_velocity.values[:, 0, 1:, :]).max(axis=(1, 2))   # |v_hat_i - v_0|, v_0 = 0
        first = e[(t >= 2 * period) & (t < 4 * period)].max()
        last = e[t >= t[-1] - 2 * period].max()
        out[f] = last / first
    assert out[0.95] < 0.25, out
    assert out[1.05] > 4.0, out


def test_bernoulli_and_burst_losses_have_their_rates(spread):
    """Packets used / packets sent = 1 - loss (no delay: a packet that is not lost is used at once);
    n ~ 6e3 packets per run: 5 sigma of a binomial fraction is 0.03.  The Gilbert-Elliott chain's stationary
    loss is p_gb / (p_gb + p_bg) with loss 1 in the bad state; its losses are correlated (rho = 1 - p_gb - p_bg
    = 0.6 per packet, variance x (1 + rho) / (1 - rho) = 4), so 5 sigma is 0.06."""
    s = with_overrides(spread, {"network": {"loss": 0.3, "seed": 3}})
    ds = run(s)
    frac = ds.packets_used.values.sum() / ds.packets_sent.values.sum()
    assert abs(frac - 0.7) < 0.03
    s = with_overrides(spread, {"network": {"burst": {"p_good_to_bad": 0.1, "p_bad_to_good": 0.3}, "seed": 3}})
    ds = run(s)
    frac = ds.packets_used.values.sum() / ds.packets_sent.values.sum()
    assert abs(frac - 0.75) < 0.06


def test_the_message_rate_sets_the_packets_sent(spread):
    """At 50 Hz with dt = 2 ms a packet every 10 steps: steps 10, 20, ... < n_steps on each of the ring's 8
    directed links and the leader link (packet 0, the initial state, is not counted)."""
    ds = run(with_overrides(spread, {"network": {"message_rate_hz": 50.0}}))
    n_steps = round(2.0 / 0.002)
    per_link = (n_steps - 1) // 10
    assert int(ds.packets_sent.values.sum()) == 9 * per_link
    assert int(ds.packets_used.values.sum()) == 9 * per_link      # no loss, no delay


def test_the_same_seed_gives_the_same_network_whatever_the_batch_and_chunks(spread):
    s = with_overrides(spread, {"network": {"delay_s": 0.01, "jitter_s": 0.03, "loss": 0.2, "seed": 11}})
    a = run(s)
    b = run(s, chunks=7)
    np.testing.assert_array_equal(a.position.values, b.position.values)
    np.testing.assert_array_equal(a.packets_used.values, b.packets_used.values)
    # the run in a batch of three (other seeds beside it) is the run alone
    d = s.model_dump(mode="json")
    d["batch"] = [{"axes": [{"name": "seed", "field": "network.seed", "values": [5, 11, 12]}]}]
    batch = run(parse_scenario(d, source="test"))
    np.testing.assert_array_equal(batch.position.values[:, 1], a.position.values[:, 0])
    assert not np.array_equal(batch.position.values[:, 0], a.position.values[:, 0])


def test_groups_run_by_threads_give_the_same_bits_as_one_thread(spread):
    """Sixty runs of five agents with a network are two groups of at most 256 lanes (network.MAX_LANES_NETWORK);
    runner.run_groups gives each its own thread: the result is the one-thread result bit for bit, and each run
    is the run alone."""
    import numba

    from quadswarm.network import MAX_LANES_NETWORK

    s = with_overrides(spread, {"network": {"delay_s": 0.01, "jitter_s": 0.01, "loss": 0.2, "seed": 3}})
    d = s.model_dump(mode="json")
    seeds = list(range(60))
    d["batch"] = [{"axes": [{"name": "seed", "field": "network.seed", "values": seeds}]}]
    many = parse_scenario(d, source="test")
    assert len(seeds) * 5 > MAX_LANES_NETWORK                     # more than one group
    old = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = run(many)
        numba.set_num_threads(2)
        two = run(many)
    finally:
        numba.set_num_threads(old)
    np.testing.assert_array_equal(one.position.values, two.position.values)
    np.testing.assert_array_equal(one.packets_used.values, two.packets_used.values)
    alone = run(s)
    np.testing.assert_array_equal(two.position.values[:, 3], alone.position.values[:, 0])


def test_links_out_of_range_carry_nothing(spread):
    """Agents 0.57 m or more apart with a 0.5 m range: no link is up, so every virtual state keeps its initial
    velocity (zero) and position exactly."""
    ds = run(with_overrides(spread, {"network": {"range_m": 0.5}}))
    vp = ds.virtual_position.values[:, 0, 1:, :]
    np.testing.assert_array_equal(vp, np.broadcast_to(vp[:1], vp.shape))
    assert int(ds.packets_used.values.sum()) == 0


@pytest.mark.parametrize("field, value, words", [
    ("loss", 1.0, "less than 1"), ("delay_s", -0.1, "greater than or equal"), ("jitter_s", math.inf, "finite"),
    ("message_rate_hz", 0.0, "greater than 0"), ("range_m", -1.0, "greater than 0")])
def test_bad_network_values_name_the_field(spread, field, value, words):
    d = spread.model_dump(mode="json")
    d["network"] = {field: value}
    with pytest.raises(ConfigError) as e:
        parse_scenario(d, source="test")
    assert f"network.{field}" in str(e.value) and words in str(e.value)


def test_the_reference_backend_refuses_a_network(spread):
    s = with_overrides(spread, {"network": {"delay_s": 0.01}, "simulation.backend": "reference"})
    with pytest.raises(ConfigError) as e:
        run(s)
    assert e.value.field == "network"
