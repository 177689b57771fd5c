"""Leader trajectory optimisation (spec 002 Sec. 3.6-3.8; checks 6 and 7 of Sec. 9.2)."""

import numpy as np
import pytest

from quadswarm.errors import ConfigError
from quadswarm.planning.corridor import CorridorSpec, build_corridor
from quadswarm.planning.forest import ForestSpec, clearance_to_cylinders, random_forest
from quadswarm.planning.leader import LeaderPlanner, PlannerSpec, plan_leader

START, GOAL = np.array([-15.0, 0.0, 1.0]), np.array([15.0, 0.0, 1.0])
SPEC = PlannerSpec()


@pytest.fixture(scope="module")
def setup():
    forest = random_forest(ForestSpec(), START[:2], GOAL[:2])
    corridor = build_corridor(forest, START, GOAL, CorridorSpec())
    return forest, corridor


@pytest.fixture(scope="module")
def plan(setup):
    return plan_leader(setup[1], START, GOAL, SPEC)


def _planner(corridor):
    head, tail = np.zeros((3, 3)), np.zeros((3, 3))
    head[0], tail[0] = START, GOAL
    return LeaderPlanner(corridor, head, tail, SPEC)


def _violating_point(pl, rng):
    """A perturbed decision vector that activates every penalty (so every gradient term is tested)."""
    T = pl.T0 * rng.uniform(0.15, 0.4, pl.T0.shape)   # fast: speed, tilt, tilt-rate and thrust active
    q = pl.q0 + rng.normal(scale=1.5, size=pl.q0.shape)  # off the path: corridor active
    return pl.pack(T, q)


def test_penalty_partials_match_finite_differences(setup):
    """Check 6 (partials): dP/dc and dP/dT at fixed c against central differences."""
    pl = _planner(setup[1])
    rng = np.random.default_rng(0)
    T, q = pl.unpack(_violating_point(pl, rng))
    c = pl.minco.solve(q, T)
    P, dc, dT, terms = pl.penalty(c, T)
    assert all(v > 0 for v in terms.values()), terms  # every penalty term is active here
    h = 1e-6
    for _ in range(40):
        i, n, a = rng.integers(len(T)), rng.integers(6), rng.integers(3)
        cp, cm = c.copy(), c.copy()
        cp[i, n, a] += h
        cm[i, n, a] -= h
        fd = (pl.penalty(cp, T, grad=False)[0] - pl.penalty(cm, T, grad=False)[0]) / (2 * h)
        # relative 1e-5 of the gradient scale (the spec's tolerance); FD rounding ~ P eps / h
        assert abs(fd - dc[i, n, a]) <= 1e-5 * max(1.0, np.abs(dc).max()), (i, n, a, fd, dc[i, n, a])
    for i in range(len(T)):
        Tp, Tm = T.copy(), T.copy()
        Tp[i] += h
        Tm[i] -= h
        fd = (pl.penalty(c, Tp, grad=False)[0] - pl.penalty(c, Tm, grad=False)[0]) / (2 * h)
        assert abs(fd - dT[i]) <= 1e-5 * max(1.0, np.abs(dT).max())


def test_full_cost_gradient_matches_finite_differences(setup):
    """Check 6 (full cost): d/d(tau, q) of E + rho sum T + penalties through MINCO and the time map."""
    pl = _planner(setup[1])
    rng = np.random.default_rng(1)
    for x in (pl.pack(pl.T0, pl.q0), _violating_point(pl, rng)):
        f, g = pl.cost(x)
        h = 1e-6
        idx = rng.choice(x.size, 30, replace=False)
        for k in idx:
            xp, xm = x.copy(), x.copy()
            xp[k] += h
            xm[k] -= h
            fd = (pl.cost(xp)[0] - pl.cost(xm)[0]) / (2 * h)
            assert abs(fd - g[k]) <= 1e-5 * max(1.0, np.abs(g).max()), (k, fd, g[k])


def test_final_plan_passes_check7(setup, plan):
    forest, corridor = setup
    assert plan.converged, plan.message
    assert plan.iterations <= SPEC.max_iter
    traj = plan.trajectory
    # boundary states exact (1e-9)
    d0 = traj(0.0, order=2)
    d1 = traj(plan.total_duration, order=2)
    np.testing.assert_allclose(d0[0], START, atol=1e-9)
    np.testing.assert_allclose(d1[0], GOAL, atol=1e-9)
    np.testing.assert_allclose(d0[1:], 0.0, atol=1e-9)
    # the end state of the last piece itself (not the held value): exact to 1e-9
    from numpy.polynomial import polynomial as npp
    last = traj.coeffs[-1]
    Tl = plan.durations[-1]
    end = np.array([[npp.polyval(Tl, npp.polyder(last[a], d)) if d else npp.polyval(Tl, last[a]) for a in range(3)]
                    for d in range(3)])
    np.testing.assert_allclose(end[0], GOAL, atol=1e-9)
    np.testing.assert_allclose(end[1:], 0.0, atol=1e-9)
    t = np.arange(0.0, plan.total_duration, 0.01)
    p, v, a, j = traj(t, order=3)
    # corridor violation <= 0.02 m (each sample in the polytope of its piece)
    breaks = traj.breaks
    piece = np.clip(np.searchsorted(breaks, t, side="right") - 1, 0, len(plan.durations) - 1)
    viol = np.array([corridor.violation(plan.piece_polytope[k], pt) for k, pt in zip(piece, p, strict=True)])
    assert viol.max() <= 0.02
    assert clearance_to_cylinders(p, forest, inflate=1.75).min() >= -0.02
    assert np.linalg.norm(v, axis=-1).max() <= 1.03 * SPEC.v_max
    u = a + [0, 0, SPEC.g]
    nu = np.linalg.norm(u, axis=-1)
    assert np.arccos(u[:, 2] / nu).max() <= SPEC.theta_max + 0.02
    f = SPEC.mass * nu
    assert f.min() >= SPEC.f_min - 0.2 and f.max() <= SPEC.f_max + 0.2
    z = u / nu[:, None]
    s = (z * j).sum(-1)
    tilt_rate = np.sqrt(np.maximum((j * j).sum(-1) - s * s, 0.0)) / nu
    assert tilt_rate.max() <= 1.05 * SPEC.omega_max
    assert np.all(plan.durations > 0)
    assert 25.0 <= plan.total_duration <= 40.0


def test_plan_is_c4_at_the_waypoints(plan):
    """MINCO s = 3: derivatives 0..4 continuous at the interior waypoints (Assumption 2)."""
    b = plan.trajectory.breaks[1:-1]
    before = plan.trajectory(b - 1e-9, order=4)
    after = plan.trajectory(b + 1e-9, order=4)
    scale = 1.0 + np.abs(plan.trajectory(b, order=4))
    # 1e-9 s offsets: the next derivative changes the value by <= |p^(k+1)| 1e-9
    assert np.max(np.abs(after - before) / scale) < 1e-6


def test_iteration_budget_is_respected_and_reported(setup):
    short = PlannerSpec(max_iter=5)
    res = plan_leader(setup[1], START, GOAL, short)
    assert res.iterations <= 5 and not res.converged
    assert "ITERATIONS" in res.message.upper() or "LIMIT" in res.message.upper()


def test_no_path_raises_a_planning_error_naming_obstacles():
    wall = np.array([[0.0, y, 0.5] for y in np.arange(-25.0, 25.5, 0.8)])
    with pytest.raises(ConfigError) as e:
        build_corridor(wall, START, GOAL, CorridorSpec(resolution=0.25))
    assert e.value.field == "obstacles"
