"""The leader plan and formation references stored in result files (``plan_*``, ``formation_*``)."""

from __future__ import annotations

import numpy as np
import pytest

from quadswarm.planning.polynomial import PiecewisePolynomial
from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.sim.runner import simulate


@pytest.mark.parametrize("name", ["paper-002-open", "paper-000-feasibility"])
def test_plan_variables_reproduce_the_run_set(name):
    s = with_overrides(load_scenario(name), {"simulation.duration": 4.0})
    runs = build_run_set(s).groups[0]
    ds = simulate(runs)
    assert ds.plan_breaks.dims == ("plan_piece_edge",)
    assert ds.plan_coeffs.dims == ("plan_piece", "axis", "plan_power")
    assert ds.formation_breaks.dims == ("formation_piece_edge",)
    assert ds.formation_coeffs.dims == ("agent", "formation_piece", "axis", "formation_power")
    assert ds.sizes["agent"] == runs.n_agents
    t = np.linspace(0.0, 4.0, 101)
    lead = PiecewisePolynomial(ds.plan_breaks.values, ds.plan_coeffs.values)
    # the stored arrays are copies of the ones the kernel integrates: equal bit for bit
    np.testing.assert_array_equal(lead(t, order=2), runs.leader(t, order=2))
    fb = ds.formation_breaks.values
    for i in range(runs.n_agents):
        h = PiecewisePolynomial(fb, ds.formation_coeffs.values[i])(t)[0]
        np.testing.assert_array_equal(h, runs.formation(i)(t)[0])   # the references the kernel tracked
        if i:
            np.testing.assert_array_equal(h[0], s.formation.offsets[i - 1])
    assert np.any(ds.formation_coeffs.values[1:] != 0.0)   # followers have non-zero offsets
    np.testing.assert_array_equal(ds.formation_coeffs.values[0], 0.0)  # the leader has none
