"""The generated backend (quadswarm.sim.generated) against the reference engine (the composed per-run loop).

Both call the same lane laws in the same order; what differs is the layout (lanes x rows against
per-run rows) and FMA contraction, so they agree to rounding.  The tolerance of 1e-9 m (and 1e-9
of each other channel's largest magnitude) is the issue's agreement bound; the differences measured are
~1e-14 relative.
"""

import numpy as np
import pytest
from agreement import assert_agree

from quadswarm.scenarios import build_run_set
from quadswarm.scenarios.loader import load_scenario, with_overrides
from quadswarm.sim.generated import eligible
from quadswarm.sim.runner import kernel_of, simulate
from quadswarm.sim.status import DIVERGED_BOUND, RUNNING


def _groups(name: str, over: dict):
    s = with_overrides(load_scenario(name), {"simulation.duration": 1.0, "simulation.record": "all", **over})
    return [g for g in build_run_set(s).groups if eligible(g.composition)]


@pytest.mark.parametrize("name,over", [
    ("paper-002-open", {}),                                               # tracked leader, both presets
    ("paper-002-open", {"formation.yaw": 0.7, "attitude_law.yaw_rate_mode": "mellinger"}),
    ("paper-002-open", {"simulation.control_rate_hz": 100.0}),             # zero-order hold between ticks
    # rotor aerodynamics (RotorPy's Hummingbird coefficients per rpm, a small flapping term: 1e-5 flips this
    # vehicle at 5 m/s) and parasitic drag in a constant wind
    ("paper-002-open", {"actuation.rotor_drag": {"k_d": 1.25e-5, "k_z": 2.43e-5, "k_h": 3.39e-3, "k_flap": 1e-8},
                        "vehicle.parasitic_drag": [0.005, 0.005, 0.01], "wind": {"velocity": [3.0, -2.0, 0.5]}}),
    ("methods-on-rigid-body", {}),                    # prescribed leader: the three consensus layers and (18)
    # consensus with the leader feed-forwards on; the leader prescribed (the tracked leader with a consensus
    # layer compiles one more kernel, ~100 s of the suite's cold run, for a select the tracked case above has)
    ("paper-002-open", {"coordination": {"protocol": "fixed-time", "leader_accel_feedforward": True,
                                         "feedforward_derivatives": "leader"},
                        "position_law": {"law": "se3-tracking", "kp": 2.0, "kv": 1.8}, "leader.mode": "prescribed"}),
    ("distributed-law-piecewise-leader", {}),                              # a moving formation (piecewise h_i*)
])
def test_generated_agrees_with_reference(name, over):
    groups = _groups(name, over)
    assert groups
    for g in groups:
        assert kernel_of(g) == "generated"
        a = simulate(g)
        r = simulate(g, kernel="composed")
        assert a.kernel.values[0] == "generated" and r.kernel.values[0] == "composed"
        assert_agree(a, r)
        assert np.abs(a.position.values - r.position.values).max() < 1e-9


def test_generated_divergence_status_matches_reference():
    # |p| bound of 16 m: the followers starting at x = -17 / -18 m are beyond it at once, the leader later
    g = _groups("paper-002-open", {"simulation.position_bound_m": 16.0})[0]
    a = simulate(g)
    r = simulate(g, kernel="composed")
    assert (a.status.values == DIVERGED_BOUND).all()
    np.testing.assert_array_equal(a.status_time.values, r.status_time.values)
    np.testing.assert_array_equal(a.status_agent.values, r.status_agent.values)
    assert_agree(a, r)


def test_generated_is_independent_of_batch_and_chunks():
    """The same run gives the same bits alone, in a batch of identical-parameter runs, and in any chunking."""
    g = _groups("paper-002-open", {})[0]
    one = g.subset(np.array([0]))
    alone = simulate(one)
    batch = g.subset(np.array([0, 0, 0]))
    rng = np.random.default_rng(5)
    batch.x0[1:, 1:, 0:2] += rng.uniform(-0.2, 0.2, (2, batch.n_agents - 1, 2))
    many = simulate(batch, chunks=7)
    assert many.status.values.tolist() == [RUNNING] * 3
    np.testing.assert_array_equal(many.position.values[:, 0], alone.position.values[:, 0])
    np.testing.assert_array_equal(simulate(one, chunks=3).rotor_speed.values, alone.rotor_speed.values)
    assert not np.array_equal(many.position.values[:, 1], many.position.values[:, 0])


def test_reference_backend_keeps_the_composed_engine():
    s = with_overrides(load_scenario("paper-002-open"), {"simulation.duration": 0.1, "simulation.backend": "reference"})
    g = build_run_set(s).groups[0]
    assert kernel_of(g) == "composed"


def test_leaders_per_run_hooks_and_lane_prescribe_laws_give_the_same_bits():
    """A composition with a hook that has no lane form runs its prescribed leaders run by run through the hooks
    (``_PRESCRIBE_PER_RUN``); the built-in rigid body and rotors run them as one lane loop.  Both call the same
    laws (``rigid_prescribe_t``, ``rotors_prescribe_t``), so every recorded channel has the same bits."""
    from dataclasses import replace
    from typing import Literal

    from quadswarm import components as C
    from quadswarm.vehicles.actuators import RotorActuation

    class PerRunRotors(RotorActuation):
        model: Literal["rotors-per-run"] = "rotors-per-run"

    base = C.components("actuate")["rotors"]
    C.register(replace(base, name="rotors-per-run", config=PerRunRotors,
                       lane=replace(base.lane, prescribe=None, prescribe_inputs=(), prescribe_outputs=())),
               replace=True)
    try:
        over = {"batch": None, "simulation.duration": 0.3, "simulation.record": "all"}
        lane = with_overrides(load_scenario("methods-on-rigid-body"), over)
        per_run = with_overrides(lane, {"actuation.model": "rotors-per-run"})
        a, b = (simulate(build_run_set(s).groups[0]) for s in (lane, per_run))
        assert a.kernel.values[0] == b.kernel.values[0] == "generated"
        floats = [v for v in a.data_vars if a[v].dtype.kind == "f"]
        assert "rotor_speed" in floats and "position" in floats
        for v in floats:
            np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=v)
    finally:                                                           # leave the registry as it was
        del C._REGISTRY["actuate"]["rotors-per-run"]
        C._VERSION[0] += 1


@pytest.mark.parametrize("name", ["paper-000-feasibility", "methods-on-rigid-body"])
@pytest.mark.parametrize("sampled", [False, True])
def test_the_loops_that_allocate_nothing_compile_without_reference_counting(name, sampled):
    """Every generated loop named in ``_BORROWED`` carries ``njit_borrowed`` (``_nrt=False``: numba's atomic
    increfs of each array argument and view were 7 % of a small-group batch): the decorator is swapped by name in
    the generated source, and a loop whose decorator line changed would silently count references again."""
    import re

    from quadswarm.sim.generated import _BORROWED, source
    g = build_run_set(with_overrides(load_scenario(name), {"batch": None})).groups[0]
    widths = {st: g.params[st].shape[1] for st in ("coordinate", "position", "attitude", "actuate", "vehicle")}
    src = source(g.composition, widths, g.limits.shape[1], 1032, sampled)
    defined = set(re.findall(r"^def (\w+)\(", src, flags=re.M))
    present = [fn for fn in _BORROWED if fn in defined]
    assert {"gather", "prescribe", "post_check", "stage_rows" if not sampled else "plant_step"} <= set(present)
    for fn in present:
        assert f"@njit_borrowed\ndef {fn}(" in src, fn
    assert "@njit_nogil\ndef integrate(" in src          # the driver allocates the group's rows: counted


def test_the_per_step_helpers_the_driver_calls_compile_without_reference_counting():
    """The package's loops the generated driver calls at every step or stage (the plan rows, the network, sensor,
    turbulence and proximity passes, the recording) allocate nothing: compiled with ``_nrt=False`` (at one run of
    five agents numba's increfs and decrefs were 8 % of the samples, 7 % after these)."""
    from quadswarm import network, safety_filter, sensors, wind
    from quadswarm.planning import polynomial
    from quadswarm.sim import lane_support
    helpers = [lane_support.plan_lanes, lane_support._plan_rows_one_run, lane_support.offsets_eval,
               lane_support.record_group, lane_support.pack, lane_support.unpack, polynomial.pp_eval,
               network.network_step, network.network_init, sensors.noise_step, sensors.noise_init,
               wind.turbulence_step, wind.turbulence_init, safety_filter.proximity]
    for f in helpers:
        assert f.targetoptions.get("_nrt") is False, f.py_func.__name__
