"""Obstacle maps: the seeded random cylinder forest of paper 002's Sec. 5 (docs/paper-002.md).

Cylinders are vertical, full height ``[0, height]``, stored as rows ``(x, y, r)`` in m.
The forest follows the Swarm Playground's ``random_forest_sensing.cpp`` settings:
centres uniform in the box, rejection of centres closer than ``min_distance`` to an accepted
one or within ``keep_out`` (horizontally) of the start or the goal, radius ``w * inf / 2`` with
``w ~ U(w_min, w_max)`` and ``inf ~ U(inf_min, inf_max)``.  RNG ``default_rng(seed)``; per
candidate the draws are x, y, w, inf in that order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ForestSpec", "random_forest", "clearance_to_cylinders"]


@dataclass(frozen=True)
class ForestSpec:
    """Parameters of the random forest (docs/paper-002.md defaults)."""

    count: int = 100
    x_range: tuple[float, float] = (-13.0, 13.0)
    y_range: tuple[float, float] = (-10.0, 10.0)
    min_distance: float = 0.8            # m between accepted centres
    keep_out: float = 3.5                # m around the start and the goal
    width_range: tuple[float, float] = (0.5, 0.7)      # w (a diameter), m
    inflation_range: tuple[float, float] = (0.5, 1.5)  # inf, dimensionless
    height: float = 3.0                  # m
    seed: int = 1
    max_candidates: int = 100000


def random_forest(spec: ForestSpec, start_xy: np.ndarray, goal_xy: np.ndarray) -> np.ndarray:
    """Draw the forest: ``(K, 3)`` rows ``(x, y, r)`` (K = ``spec.count`` unless the box is full).

    Raises
    ------
    ValueError
        If ``count`` cylinders cannot be placed within ``max_candidates`` draws.
    """
    rng = np.random.default_rng(spec.seed)
    start = np.asarray(start_xy, float)[:2]
    goal = np.asarray(goal_xy, float)[:2]
    out: list[tuple[float, float, float]] = []
    for _ in range(spec.max_candidates):
        if len(out) >= spec.count:
            break
        x = rng.uniform(*spec.x_range)
        y = rng.uniform(*spec.y_range)
        w = rng.uniform(*spec.width_range)
        inf = rng.uniform(*spec.inflation_range)
        c = np.array([x, y])
        if np.linalg.norm(c - start) < spec.keep_out or np.linalg.norm(c - goal) < spec.keep_out:
            continue
        if out and np.min(np.linalg.norm(np.asarray(out)[:, :2] - c, axis=1)) < spec.min_distance:
            continue
        out.append((x, y, w * inf / 2.0))
    if len(out) < spec.count:
        raise ValueError(f"could place only {len(out)} of {spec.count} cylinders")
    return np.asarray(out, float).reshape(-1, 3)


def clearance_to_cylinders(p: np.ndarray, cylinders: np.ndarray, inflate: float = 0.0,
                           height: float = 3.0) -> np.ndarray:
    """Horizontal distance from points to the nearest cylinder surface (radius + ``inflate``), m.

    Points above ``height`` or below 0 see no cylinder (``inf``).  ``p (..., 3) -> (...)``.
    """
    p = np.asarray(p, float)
    if cylinders.size == 0:
        return np.full(p.shape[:-1], np.inf)
    d = np.linalg.norm(p[..., None, :2] - cylinders[:, :2], axis=-1) - (cylinders[:, 2] + inflate)
    d = d.min(axis=-1)
    inside = (p[..., 2] >= 0.0) & (p[..., 2] <= height)
    return np.where(inside, d, np.inf)
