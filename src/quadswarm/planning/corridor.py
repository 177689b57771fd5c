"""Safe flight corridor through a cylinder forest (docs/paper-002.md, the Python substitute).

1. Configuration space: every cylinder radius grows by the formation-aware ``r_inf``.
2. Path search on an 8-connected occupancy grid at flight altitude (Dijkstra of
   ``scipy.sparse.csgraph`` -- a tested shortest-path solver; A* returns the same path length),
   then a line-of-sight shortcut on the inflated discs.
3. One convex polygon per path segment (segments longer than ``progress`` are split): the
   box ``[min(a, b) - range, max(a, b) + range]`` clipped to the map, ``z in [z_lo, z_hi]``, and one
   separating half-space per disc that still intersects it, ``n . x - (n . c - rho) <= 0`` with
   ``n`` from the closest point of the segment to the disc centre -- the whole segment stays
   strictly inside, every disc ends up outside.
4. Polytopes are stored as rows ``[n_x, n_y, n_z, d]`` meaning ``n . x + d <= 0`` (GCOPTER's
   sign convention), with unit normals.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..errors import ConfigError

__all__ = ["CorridorSpec", "Corridor", "grid_path", "shortcut", "build_corridor", "segment_disc_distance"]


@dataclass(frozen=True)
class CorridorSpec:
    """Parameters of the corridor (docs/paper-002.md)."""

    inflation: float = 1.75                       # r_inf, m
    resolution: float = 0.1                       # grid cell, m
    bounds: tuple[float, float, float, float] = (-25.0, 25.0, -25.0, 25.0)  # x_min, x_max, y_min, y_max
    z_range: tuple[float, float] = (0.5, 2.5)     # corridor height, m
    progress: float = 7.0                         # max segment length per polytope, m
    box_range: float = 3.0                        # half-width of the bounding box around a segment, m


@dataclass(frozen=True)
class Corridor:
    """A chain of convex polytopes from start to goal.

    Attributes
    ----------
    path : (K+1, 3) float
        Shortcut path vertices (m); segment k lies in polytope k.
    polytopes : list of (m_k, 4) float
        Half-space rows ``[n, d]``, ``n . x + d <= 0`` inside, ``|n| = 1``.
    discs : (D, 3) float
        Inflated discs ``(x, y, rho)`` used (radius already includes ``r_inf``).
    """

    path: np.ndarray
    polytopes: list[np.ndarray]
    discs: np.ndarray

    @property
    def n_polytopes(self) -> int:
        return len(self.polytopes)

    def violation(self, k: int, p: np.ndarray) -> np.ndarray:
        """``max_rows (n . p + d)`` of polytope ``k`` at points ``p (..., 3)``: <= 0 inside."""
        h = self.polytopes[k]
        return (np.asarray(p, float) @ h[:, :3].T + h[:, 3]).max(axis=-1)

    def contains(self, k: int, p: np.ndarray, tol: float = 0.0) -> np.ndarray:
        return self.violation(k, p) <= tol


def segment_disc_distance(a: np.ndarray, b: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Distance from each disc centre ``(D, 2)`` to the segment ``[a, b]`` in the plane, ``(D,)``."""
    a, b = np.asarray(a, float)[:2], np.asarray(b, float)[:2]
    ab = b - a
    L2 = float(ab @ ab)
    t = np.zeros(len(centres)) if L2 == 0 else np.clip((centres - a) @ ab / L2, 0.0, 1.0)
    closest = a + t[:, None] * ab
    return np.linalg.norm(centres - closest, axis=1)


def grid_path(discs: np.ndarray, start: np.ndarray, goal: np.ndarray, spec: CorridorSpec) -> np.ndarray:
    """Shortest 8-connected grid path from start to goal avoiding the discs, ``(P, 2)`` (m).

    Raises
    ------
    ConfigError
        ``leader.start`` / ``leader.goal`` inside an inflated obstacle or outside the map, or
        ``obstacles``: no collision-free path exists.
    """
    x0, x1, y0, y1 = spec.bounds
    res = spec.resolution
    nx = int(round((x1 - x0) / res)) + 1
    ny = int(round((y1 - y0) / res)) + 1
    xs = x0 + res * np.arange(nx)
    ys = y0 + res * np.arange(ny)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    free = np.ones((nx, ny), bool)
    margin = res  # a cell centre farther than rho + res keeps every edge between free cells clear
    for cx, cy, rho in discs:
        i0, i1 = np.searchsorted(xs, [cx - rho - 2 * res, cx + rho + 2 * res])
        j0, j1 = np.searchsorted(ys, [cy - rho - 2 * res, cy + rho + 2 * res])
        sub = (gx[i0:i1, j0:j1] - cx) ** 2 + (gy[i0:i1, j0:j1] - cy) ** 2 <= (rho + margin) ** 2
        free[i0:i1, j0:j1] &= ~sub

    def cell(p, field):
        i, j = int(round((p[0] - x0) / res)), int(round((p[1] - y0) / res))
        if not (0 <= i < nx and 0 <= j < ny):
            raise ConfigError(field, f"({p[0]:.2f}, {p[1]:.2f}) is outside the map {spec.bounds}")
        if not free[i, j]:
            raise ConfigError(field, f"({p[0]:.2f}, {p[1]:.2f}) lies inside an obstacle inflated by "
                                     f"r_inf = {spec.inflation} m")
        return i * ny + j

    s_idx, g_idx = cell(start, "leader.start"), cell(goal, "leader.goal")
    idx = np.arange(nx * ny).reshape(nx, ny)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):   # each undirected 8-neighbour edge once
        sa = (slice(0, nx - di), slice(max(0, -dj), ny - max(0, dj)))
        sb = (slice(di, nx), slice(max(0, dj), ny + min(0, dj)))
        ok = free[sa] & free[sb]
        rows.append(idx[sa][ok])
        cols.append(idx[sb][ok])
        w.append(np.full(int(ok.sum()), res * float(np.hypot(di, dj))))
    r = np.concatenate(rows)
    c = np.concatenate(cols)
    g = coo_matrix((np.concatenate(w), (r, c)), shape=(nx * ny, nx * ny)).tocsr()
    dist, pred = dijkstra(g, directed=False, indices=s_idx, return_predecessors=True, limit=np.inf)
    if not np.isfinite(dist[g_idx]):
        raise ConfigError("obstacles", f"no collision-free path from start to goal for the formation "
                                       f"(obstacles inflated by r_inf = {spec.inflation} m)")
    path = [g_idx]
    while path[-1] != s_idx:
        path.append(int(pred[path[-1]]))
    path = np.asarray(path[::-1])
    pts = np.stack([xs[path // ny], ys[path % ny]], -1)
    pts[0], pts[-1] = np.asarray(start, float)[:2], np.asarray(goal, float)[:2]
    return pts


def shortcut(points: np.ndarray, discs: np.ndarray) -> np.ndarray:
    """Greedy line-of-sight shortcut: keep a vertex only where the straight line would hit a disc."""
    out = [points[0]]
    i = 0
    n = len(points)
    while i < n - 1:
        j = n - 1
        while j > i + 1:
            if discs.size == 0 or np.all(segment_disc_distance(points[i], points[j], discs[:, :2]) > discs[:, 2]):
                break
            j -= 1
        out.append(points[j])
        i = j
    return np.asarray(out)


def _polygon(a: np.ndarray, b: np.ndarray, discs: np.ndarray, spec: CorridorSpec) -> np.ndarray:
    x0, x1, y0, y1 = spec.bounds
    lo = np.maximum(np.minimum(a, b) - spec.box_range, [x0, y0])
    hi = np.minimum(np.maximum(a, b) + spec.box_range, [x1, y1])
    rows = [[1, 0, 0, -hi[0]], [-1, 0, 0, lo[0]], [0, 1, 0, -hi[1]], [0, -1, 0, lo[1]],
            [0, 0, 1, -spec.z_range[1]], [0, 0, -1, spec.z_range[0]]]
    if discs.size:
        order = np.argsort(segment_disc_distance(a, b, discs[:, :2]))
        ab = b - a
        L2 = float(ab @ ab)
        for k in order:
            c, rho = discs[k, :2], discs[k, 2]
            h = np.asarray(rows, float)
            vert = np.abs(h[:, 2]) == 0.0      # only vertical faces can separate a vertical cylinder
            if np.any(h[vert, :2] @ c + h[vert, 3] >= rho):
                continue  # already fully outside some vertical face
            t = 0.0 if L2 == 0 else float(np.clip((c - a) @ ab / L2, 0.0, 1.0))
            s = a + t * ab
            n = c - s
            n /= np.linalg.norm(n)
            rows.append([n[0], n[1], 0.0, -(n @ c - rho)])
    return np.asarray(rows, float)


def build_corridor(discs: np.ndarray, start: np.ndarray, goal: np.ndarray, spec: CorridorSpec) -> Corridor:
    """Grid path, shortcut and one polygon per segment (segments split at ``progress`` m).

    ``discs`` are the raw cylinders ``(x, y, r)``; they are inflated by ``spec.inflation`` here.
    ``start``/``goal`` are 3-D points at flight altitude.
    """
    z_lo, z_hi = spec.z_range
    if not z_lo < z_hi:
        raise ConfigError("leader.corridor.z_range", f"must have lo < hi, got {spec.z_range}")
    for name, p in (("leader.start", start), ("leader.goal", goal)):
        z = float(np.asarray(p)[2])
        if not z_lo < z < z_hi:
            raise ConfigError(name, f"height {z:g} m is outside the corridor z_range {spec.z_range}")
    inflated = np.asarray(discs, float).reshape(-1, 3).copy()
    inflated[:, 2] += spec.inflation
    pts = shortcut(grid_path(inflated, start, goal, spec), inflated)
    z = float(np.asarray(start)[2])
    verts = [pts[0]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spec.progress)))
        for k in range(1, n + 1):
            verts.append(a + (b - a) * k / n)
    verts = np.asarray(verts)
    polys = [_polygon(a, b, inflated, spec) for a, b in zip(verts[:-1], verts[1:], strict=True)]
    path3 = np.column_stack([verts, np.full(len(verts), z)])
    path3[-1, 2] = float(np.asarray(goal)[2])
    return Corridor(path=path3, polytopes=polys, discs=inflated)
