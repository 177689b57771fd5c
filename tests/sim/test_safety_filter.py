"""The CBF safety filter (quadswarm.safety_filter): two followers that the formation law sends through
each other are kept apart."""

import numpy as np
import pytest

from quadswarm.analysis.metrics import run_metrics
from quadswarm.errors import ConfigError
from quadswarm.safety_filter import SafetyConfig, cbf_filter_t, safety_row
from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.scenarios.loader import parse_scenario
from quadswarm.sim.runner import simulate


def swap(**over):
    """Two followers exchange their places (x = -2 <-> 2 m, 0.3 m apart in y): their paths pass 0.3 m apart
    at the same time (the formation law has no collision avoidance)."""
    s = load_scenario("paper-000-comparison")
    d = s.model_dump(mode="json")
    d["batch"] = None
    d["topology"] = {"followers": 2, "edges": [[1, 2]], "leader_links": [[1, 1.0], [2, 1.0]]}
    d["formation"] = {"offsets": [[2.0, 3.0, 1.0], [-2.0, 3.3, 1.0]]}
    d["initial"] = {"positions": [[-2.0, 3.0, 1.0], [2.0, 3.3, 1.0]]}
    d["leader"] = {"kind": "hover", "mode": "prescribed", "position": [0.0, 0.0, 0.0]}
    d["coordination"] = {"protocol": "linear", "kv": 3.6, "kp": 4.2}
    d["simulation"].update({"dt": 0.002, "duration": 10.0, "record": ["position", "velocity", "reference_position"],
                            "record_dtype": "float64", "record_rate_hz": 100.0})
    d["metrics"] = {"epsilons": [0.05], "vehicle_radius_m": 0.2}
    s = parse_scenario(d, source="test")
    return with_overrides(s, over) if over else s


def closest(ds) -> float:
    return float(run_metrics(ds)[0]["closest_approach_m"])


def test_the_filter_keeps_two_crossing_agents_apart_where_the_law_alone_collides():
    """Unfiltered, the two followers pass 0.3 m apart (closer than two 0.2 m radii: a collision); with a
    1.0 m filter distance their closest approach (between the record samples too) stays above 1.0 m (the
    vehicles track the filtered command through their attitude loop: 5 % are allowed for that lag, none was
    needed here), and the formation still forms: the agents go around each other."""
    free = simulate(build_run_set(swap()))
    assert closest(free) < 0.4 and run_metrics(free, vehicle_radius=0.2)[0]["colliding_pairs"] > 0
    safe = simulate(build_run_set(swap(safety={"distance_m": 1.0, "sensing_range_m": 4.0})))
    assert int(safe.status.values[0]) == 0
    assert closest(safe) > 0.95, closest(safe)
    m = run_metrics(safe, vehicle_radius=0.2)[0]
    assert np.isfinite(m["formation_time_s@0.05"]) and m["colliding_pairs"] == 0


def test_a_head_on_swap_is_kept_apart_but_deadlocks():
    """The known limit of a CBF filter: exactly head on, the projections only brake (along p_ij), so the
    agents stop at the filter distance facing each other and the formation never forms."""
    over = {"initial.positions": [[-2.0, 3.0, 1.0], [2.0, 3.0, 1.0]],
            "formation.offsets": [[2.0, 3.0, 1.0], [-2.0, 3.0, 1.0]], "safety": {"distance_m": 1.0}}
    ds = simulate(build_run_set(swap(**over)))
    m = run_metrics(ds)[0]
    assert closest(ds) > 0.95 and not np.isfinite(m["formation_time_s@0.05"])


def test_one_constraint_is_the_exact_minimum_norm_projection():
    """One neighbour: the filter returns argmin |u - u_nom| s.t. p.u >= c (closed form), and leaves a
    command that already satisfies it alone."""
    saf = tuple(safety_row(SafetyConfig(distance_m=1.0, k1=2.0, k2=3.0)))
    p = np.array([0.8, 0.3, 0.0])
    v = np.array([-1.0, 0.2, 0.0])
    px = np.zeros(28)
    px[0:3], px[3:6], px[6] = p, v, 1.0
    u_nom = np.array([-2.0, 0.5, 0.1])
    h = p @ p - 1.0
    hd = 2 * p @ v
    c = -(2 * v @ v + 5.0 * hd + 6.0 * h) / 4
    out = np.array(cbf_filter_t((u_nom[0], u_nom[1], u_nom[2] + 9.8), tuple(px), 9.8, saf))
    lam = max(c - p @ u_nom, 0.0) / (p @ p)
    assert lam > 0
    np.testing.assert_allclose(out[3:], u_nom + lam * p, rtol=1e-12)
    np.testing.assert_allclose(out[:3], out[3:] + [0, 0, 9.8], rtol=1e-12)
    ok = np.array(cbf_filter_t((5.0, 0.0, 9.8), tuple(px), 9.8, saf))
    np.testing.assert_array_equal(ok[3:], [5.0, 0.0, 0.0])


def test_the_reference_backend_refuses_the_filter():
    with pytest.raises(ConfigError) as e:
        simulate(build_run_set(swap(safety={"distance_m": 1.0}, **{"simulation.backend": "reference"})))
    assert e.value.field == "safety"


def test_the_filtered_kernel_gives_the_same_bits_in_a_fresh_process(tmp_path):
    """The process that compiled the safety-filter kernel used to run other code than the processes that load it
    from the cache (8.9e-15 m apart after one second: quadswarm._jit.FirstCallLocked).  Kernels are now compiled
    in a subprocess and every process runs the cached code: this process (which may have compiled it, with an
    empty cache) and a fresh one give the same bits."""
    import subprocess
    import sys
    from pathlib import Path

    from quadswarm._jit import FirstCallLocked
    from quadswarm.sim import generated
    over = {"safety": {"distance_m": 1.0, "sensing_range_m": 4.0}, "simulation.duration": 2.0}
    here = simulate(build_run_set(swap(**over))).position.values
    ran = [k for k in generated._KERNELS.values() if isinstance(k, FirstCallLocked) and k._compiled]
    assert ran and all(k.loaded for k in ran)
    child = ("import sys, numpy as np; sys.path.insert(0, sys.argv[1]); from test_safety_filter import swap\n"
             "from quadswarm.scenarios import build_run_set; from quadswarm.sim.runner import simulate\n"
             "over = {'safety': {'distance_m': 1.0, 'sensing_range_m': 4.0}, 'simulation.duration': 2.0}\n"
             "np.save(sys.argv[2], simulate(build_run_set(swap(**over))).position.values)\n")
    out = tmp_path / "fresh.npy"
    done = subprocess.run([sys.executable, "-c", child, str(Path(__file__).parent), str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    fresh = np.load(out)
    assert np.array_equal(here, fresh, equal_nan=True), float(np.nanmax(np.abs(here - fresh)))
