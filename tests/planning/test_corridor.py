"""Obstacle map and safe flight corridor (spec 002 Sec. 3.9, 8.5)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quadswarm.errors import ConfigError
from quadswarm.planning.corridor import CorridorSpec, build_corridor, segment_disc_distance, shortcut
from quadswarm.planning.forest import ForestSpec, clearance_to_cylinders, random_forest

START, GOAL = np.array([-15.0, 0.0, 1.0]), np.array([15.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def forest():
    return random_forest(ForestSpec(), START[:2], GOAL[:2])


def test_forest_respects_its_sampling_rules(forest):
    assert forest.shape == (100, 3)
    assert np.all((forest[:, 2] >= 0.125 - 1e-12) & (forest[:, 2] <= 0.525 + 1e-12))   # r = w inf / 2
    d = np.linalg.norm(forest[:, None, :2] - forest[None, :, :2], axis=-1) + np.eye(100) * 1e9
    assert d.min() >= 0.8
    assert np.linalg.norm(forest[:, :2] - START[:2], axis=1).min() >= 3.5
    assert np.linalg.norm(forest[:, :2] - GOAL[:2], axis=1).min() >= 3.5
    np.testing.assert_array_equal(forest, random_forest(ForestSpec(), START[:2], GOAL[:2]))  # seeded


def test_corridor_is_obstacle_free_and_contains_its_path(forest):
    spec = CorridorSpec()
    c = build_corridor(forest, START, GOAL, spec)
    np.testing.assert_allclose(c.path[0], START) and np.testing.assert_allclose(c.path[-1], GOAL)
    for k, h in enumerate(c.polytopes):
        np.testing.assert_allclose(np.linalg.norm(h[:, :3], axis=1), 1.0, atol=1e-12)  # unit normals
        seg = np.linspace(c.path[k], c.path[k + 1], 200)
        assert np.all(c.violation(k, seg) < 0), k                                        # path strictly inside
        # every inflated disc lies outside the polygon: sample the disc boundary and centre
        ang = np.linspace(0, 2 * np.pi, 64, endpoint=False)
        for cx, cy, rho in c.discs:
            ring = np.stack([cx + rho * np.cos(ang), cy + rho * np.sin(ang), np.full_like(ang, 1.0)], -1)
            inside = c.violation(k, np.vstack([ring, [[cx, cy, 1.0]]])) < -1e-9
            assert not inside.any(), (k, cx, cy)
        if k + 1 < c.n_polytopes:  # consecutive polytopes overlap at the shared vertex
            assert c.violation(k, c.path[k + 1]) < 0 and c.violation(k + 1, c.path[k + 1]) < 0
    # the inflated forest is impassable for the formation: the route goes around (spec 8.5)
    length = np.linalg.norm(np.diff(c.path, axis=0), axis=1).sum()
    assert 44.0 < length < 50.0 and np.abs(c.path[:, 1]).max() > 10.0
    assert clearance_to_cylinders(c.path, forest, inflate=spec.inflation).min() > 0


def test_no_path_is_a_clear_error():
    wall = np.array([[0.0, y, 0.5] for y in np.arange(-25.0, 25.5, 0.8)])  # a wall across the map
    with pytest.raises(ConfigError) as e:
        build_corridor(wall, START, GOAL, CorridorSpec(resolution=0.25))
    assert e.value.field == "obstacles" and "no collision-free path" in str(e.value)


def test_start_inside_an_obstacle_is_refused():
    with pytest.raises(ConfigError) as e:
        build_corridor(np.array([[-14.0, 0.0, 0.3]]), START, GOAL, CorridorSpec())
    assert e.value.field == "leader.start"


@settings(max_examples=100)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5), st.floats(-8, 8), st.floats(-8, 8))
def test_segment_disc_distance_matches_dense_sampling(ax, ay, bx, by, cx, cy):
    a, b, c = np.array([ax, ay]), np.array([bx, by]), np.array([[cx, cy]])
    pts = a + np.linspace(0, 1, 20001)[:, None] * (b - a)
    dense = np.linalg.norm(pts - c, axis=1).min()
    # sampling step <= |b - a| / 20000 <= 7e-4 m bounds the sampled distance error
    assert abs(segment_disc_distance(a, b, c)[0] - dense) <= 1e-3


def test_shortcut_keeps_a_collision_free_polyline():
    discs = np.array([[0.0, 0.0, 1.0]])
    pts = np.array([[-3.0, 0.0], [-2.0, 1.5], [0.0, 1.5], [2.0, 1.5], [3.0, 0.0]])
    out = shortcut(pts, discs)
    for a, b in zip(out[:-1], out[1:], strict=True):
        assert segment_disc_distance(a, b, discs[:, :2])[0] > 1.0
    assert len(out) < len(pts)


@pytest.mark.parametrize("z_range", [(0.5, 2.5), (0.9, 1.1), (0.2, 2.9)])
def test_every_disc_is_excluded_whatever_the_corridor_height(forest, z_range):
    """The 'already outside a face' shortcut must only use the vertical faces (discs are cylinders)."""
    c = build_corridor(forest, START, GOAL, CorridorSpec(z_range=z_range))
    for k in range(c.n_polytopes):
        centres = np.column_stack([c.discs[:, :2], np.ones(len(c.discs))])
        assert np.all(c.violation(k, centres) > 0), k


def test_bad_corridor_heights_are_refused():
    with pytest.raises(ConfigError) as e:
        build_corridor(np.zeros((0, 3)), START, GOAL, CorridorSpec(z_range=(2.6, 2.5)))
    assert e.value.field == "leader.corridor.z_range"
    with pytest.raises(ConfigError) as e:
        build_corridor(np.zeros((0, 3)), START, GOAL, CorridorSpec(z_range=(1.5, 2.5)))
    assert e.value.field == "leader.start"
