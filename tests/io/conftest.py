"""Small result files for the exporter tests: two short real simulations and one synthetic file.

* ``result_002``: paper-002-open, 2 s (rotation matrices, rotor speeds, a quintic leader plan);
* ``result_000``: paper-000-feasibility, 3 s (Euler attitude, adjacent pairs, open-ended leader);
* ``minco_result``: a synthetic file in the same layout whose leader plan is a MINCO (s = 3)
  trajectory and whose formation references change shape on breaks that differ from the plan's,
  with three cylinders and a one-polytope corridor.  Its positions are the references themselves.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from quadswarm.io.results import write_result
from quadswarm.planning.formation_shape import plan_formation
from quadswarm.planning.minco import Minco
from quadswarm.planning.polynomial import PiecewisePolynomial
from quadswarm.scenarios import build_run_set, load_scenario, with_overrides
from quadswarm.sim.runner import simulate


def _simulate(tmp_path_factory, name: str, duration: float):
    s = with_overrides(load_scenario(name), {"simulation.duration": duration})
    ds = simulate(build_run_set(s))
    path = tmp_path_factory.mktemp(name) / "result.nc"
    write_result(ds, path)
    return path


@pytest.fixture(scope="session")
def result_002(tmp_path_factory):
    return _simulate(tmp_path_factory, "paper-002-open", 2.0)


@pytest.fixture(scope="session")
def result_000(tmp_path_factory):
    return _simulate(tmp_path_factory, "paper-000-feasibility", 3.0)


def minco_plan() -> PiecewisePolynomial:
    """A 4-piece minimum-jerk (s = 3, quintic) MINCO trajectory, rest to rest, 7 s."""
    head = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    tail = np.array([[2.0, 1.0, 1.2], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    q = np.array([[0.4, 0.5, 1.1], [1.0, 0.2, 1.3], [1.6, 0.9, 1.1]])
    T = np.array([1.6, 2.0, 1.8, 1.6])
    m = Minco(3, head, tail)
    return m.trajectory(m.solve(q, T), T)


def formation_refs(n_followers: int) -> tuple[np.ndarray, np.ndarray]:
    """Formation references on breaks ``[1.3, 2.9, 4.4]`` (not the plan's): ``(breaks, (N+1, 2, 3, 6))``."""
    h0 = np.array([[-0.5, 0.0, 0.0], [0.25, 0.43, 0.0], [0.25, -0.43, 0.0]])[:n_followers]
    h1 = 1.5 * h0[:, [1, 0, 2]]
    coeffs = []
    for i in range(n_followers):
        z = np.zeros((2, 3))
        pp = plan_formation(np.vstack([h0[i], z]), np.vstack([h1[i], z]), 0.5 * (h0[i:i + 1] + h1[i:i + 1]) + 0.1,
                            [1.3, 2.9, 4.4], m=3, hold_before=False)
        coeffs.append(pp.coeffs)
        breaks = pp.breaks
    c = np.zeros((n_followers + 1, *coeffs[0].shape))
    c[1:] = coeffs
    return breaks, c


@pytest.fixture(scope="session")
def minco_result(tmp_path_factory):
    lead = minco_plan()
    hb, hc = formation_refs(3)
    t = np.round(np.arange(0.0, 7.0 + 1e-9, 0.01), 10)
    n_a = hc.shape[0]
    p = np.empty((t.size, 1, n_a, 3))
    v = np.empty_like(p)
    for i in range(n_a):
        d = lead(t, order=1) + PiecewisePolynomial(hb, hc[i])(t, order=1)
        p[:, 0, i], v[:, 0, i] = d[0], d[1]
    psi = 0.3 * np.sin(t)[:, None, None] * np.ones((1, 1, n_a))
    c, s_ = np.cos(psi), np.sin(psi)
    rot = np.zeros((t.size, 1, n_a, 3, 3))
    rot[..., 0, 0], rot[..., 0, 1], rot[..., 1, 0], rot[..., 1, 1], rot[..., 2, 2] = c, -s_, s_, c, 1.0
    scenario = {"name": "synthetic-minco", "vehicle": {"g": 9.81},
                "topology": {"followers": 3, "edges": [[1, 2], [2, 3]], "leader_links": [[1, 1.0], [3, 1.0]]},
                "formation": {"offsets": [[0, 0, 0]] * 3, "yaw": 0.0},
                "obstacles": {"kind": "cylinders", "height": 2.5}}
    box = [[1, 0, 0, -3.0], [-1, 0, 0, -1.0], [0, 1, 0, -2.0], [0, -1, 0, -1.0], [0, 0, 1, -2.0], [0, 0, -1, 0.0]]
    ds = xr.Dataset(
        {"position": (("time", "run", "agent", "axis"), p), "velocity": (("time", "run", "agent", "axis"), v),
         "rotation": (("time", "run", "agent", "row", "col"), rot),
         "angular_velocity": (("time", "run", "agent", "axis"), np.zeros_like(p)),
         "reference_position": (("time", "run", "agent", "axis"), p.copy()),
         "thrust": (("time", "run", "agent"), np.full((t.size, 1, n_a), 9.6)),
         "rotor_speed": (("time", "run", "agent", "rotor"), np.full((t.size, 1, n_a, 4), 16000.0)),
         "plan_breaks": (("plan_piece_edge",), lead.breaks), "plan_coeffs": (("plan_piece", "axis", "plan_power"),
                                                                              lead.coeffs),
         "formation_breaks": (("formation_piece_edge",), hb),
         "formation_coeffs": (("agent", "formation_piece", "axis", "formation_power"), hc)},
        coords={"time": t, "run": [0], "agent": np.arange(n_a), "axis": ["x", "y", "z"], "row": [0, 1, 2],
                "col": [0, 1, 2], "rotor": [0, 1, 2, 3]},
        attrs={"scenario": json.dumps(scenario), "scenario_name": "synthetic-minco",
               "record_dt_s": 0.01, "dt_s": 0.001, "obstacles": json.dumps([[0.5, -0.6, 0.2], [1.5, 1.6, 0.3],
                                                                            [3.0, 3.0, 0.25]]),
               "corridor_path": json.dumps([[0.0, 0.0, 1.0], [2.0, 1.0, 1.2]]),
               "corridor_polytopes": json.dumps([box])})
    path = tmp_path_factory.mktemp("minco") / "result.nc"
    write_result(ds, path)
    return path
