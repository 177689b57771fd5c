"""Rerun recording (``.rrd``) of one run, written with ``rerun-sdk`` (no viewer is started).

Entities (timeline ``sim_time``, a duration in s from the result's clock; world frame z-up):

* ``world/agent_<i>`` -- ``Transform3D`` (position, attitude quaternion) per sample; below it a
  static body box and axes (``world/agent_<i>/body``);
* ``world/trails`` -- ``LineStrips3D``, one strip per agent: its last ``trail_seconds``;
* ``world/graph`` -- ``LineStrips3D`` between communicating agents, per sample;
* ``world/leader_plan`` -- the leader's plan (the recorded leader path without a plan), static;
* ``world/obstacles`` -- ``Cylinders3D`` (if any); ``world/corridor/<k>`` -- corridor polytopes as
  translucent ``Mesh3D`` and ``world/corridor/path`` (if stored);
* ``plots/formation_error``, ``plots/adjacent_distance/<i>-<j>`` (pairs of
  ``formation.adjacent_pairs``), ``plots/thrust/agent_<i>``, ``plots/rotor_speed/agent_<i>``
  (four series) -- ``Scalars``, where the result has the channels.

Time-varying data go through :func:`rerun.send_columns` (one call per entity).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from ...errors import ConfigError
from . import _result as R
from ._files import ExportResult, atomic_file
from ._style import agent_colors

__all__ = ["export_rerun", "write_rrd", "TIMELINE"]

TIMELINE = "sim_time"


def _trail_indices(n_t: int, window: int, points: int) -> np.ndarray:
    """``(T, m)`` sample indices of each sample's trail: the last ``window`` samples, at most ``points`` vertices."""
    stride = max(1, int(np.ceil(window / max(points - 1, 1))))
    m = window // stride + 1
    k = np.arange(n_t)[:, None] - stride * np.arange(m - 1, -1, -1)[None, :]
    return np.clip(k, 0, None)


def _corridor_meshes(path: np.ndarray, polys: list[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Vertices and triangles of each corridor polytope (``n . x + d <= 0``), skipping degenerate ones."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection
    out = []
    for k, h in enumerate(polys):
        if k + 1 >= len(path):
            break
        inner = 0.5 * (path[k] + path[k + 1])
        try:
            v = HalfspaceIntersection(h, inner).intersections
            out.append((v, ConvexHull(v).simplices))
        except Exception:  # noqa: BLE001 - qhull refuses a degenerate polytope: draw the others
            continue
    return out


def write_rrd(ds: xr.Dataset, path: str | Path, *, run: int = 0, trail_seconds: float = 4.0,
              trail_points: int = 40) -> None:
    """Log run ``run`` of ``ds`` to the file ``path`` (not atomic; see :func:`export_rerun`)."""
    import rerun as rr
    from scipy.spatial.transform import Rotation

    t = R.times(ds)
    p = R.positions(ds, run)
    n_t, n_a = p.shape[:2]
    col = agent_colors(n_a)
    rec = rr.RecordingStream("quadswarm")     # a new recording id each time: two exports never merge
    rec.save(str(path))
    idx = [rr.TimeColumn(TIMELINE, duration=t)]

    def send(entity: str, columns) -> None:
        rr.send_columns(entity, indexes=idx, columns=columns, recording=rec)

    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    rot = R.rotations(ds, run)
    quat = (np.tile([0.0, 0.0, 0.0, 1.0], (n_t, n_a, 1)) if rot is None
            else Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat().reshape(n_t, n_a, 4))
    size = 0.15
    for i in range(n_a):
        ent = f"world/agent_{i}"
        send(ent, rr.Transform3D.columns(translation=p[:, i], quaternion=quat[:, i]))
        rec.log(ent, rr.TransformAxes3D(2.0 * size), static=True)
        rec.log(f"{ent}/body", rr.Boxes3D(half_sizes=[[size, size, 0.2 * size]], colors=[col[i]],
                                          labels=["leader" if i == 0 else f"agent {i}"]), static=True)
    # trails: the last trail_seconds of every agent, at every sample
    dt = R.record_dt(ds) or 1.0
    ti = _trail_indices(n_t, max(1, int(round(trail_seconds / dt))), trail_points)      # (T, m)
    strips = np.transpose(p[ti], (0, 2, 1, 3)).reshape(n_t * n_a, ti.shape[1], 3)    # (T*A, m, 3)
    send("world/trails", rr.LineStrips3D.columns(strips=strips, colors=np.tile(col, (n_t, 1)))
         .partition(np.full(n_t, n_a)))
    edges = R.graph_edges(ds)
    if edges:
        e = np.asarray(edges)
        seg = np.stack([p[:, e[:, 0]], p[:, e[:, 1]]], axis=2).reshape(n_t * len(e), 2, 3)
        send("world/graph", rr.LineStrips3D.columns(strips=seg).partition(np.full(n_t, len(e))))
    lead = R.leader_plan(ds)
    plan = lead(t)[0] if lead is not None else p[:, 0]
    rec.log("world/leader_plan", rr.LineStrips3D([plan], colors=[[214, 39, 40, 160]], radii=[0.02]), static=True)
    cyl = R.obstacles(ds)
    if len(cyl):
        h = R.obstacle_height(ds)
        rec.log("world/obstacles", rr.Cylinders3D(lengths=np.full(len(cyl), h), radii=cyl[:, 2],
                                                  centers=np.column_stack([cyl[:, :2], np.full(len(cyl), h / 2)]),
                                                  colors=[[110, 110, 110, 255]]), static=True)
    cor = R.corridor(ds)
    if cor is not None:
        path_c, polys = cor
        rec.log("world/corridor/path", rr.LineStrips3D([path_c], colors=[[31, 119, 180, 255]]), static=True)
        for k, (v, tri) in enumerate(_corridor_meshes(path_c, polys)):
            rec.log(f"world/corridor/{k}", rr.Mesh3D(vertex_positions=v, triangle_indices=tri,
                                                     albedo_factor=[31, 119, 180, 40]), static=True)
    # time series
    err = R.formation_error(ds, run)
    if err is not None:
        send("plots/formation_error", rr.Scalars.columns(scalars=err))
    for a, b in R.adjacent_pairs(ds):
        if 0 <= a < n_a and 0 <= b < n_a:
            d = np.linalg.norm(p[:, a] - p[:, b], axis=1)
            send(f"plots/adjacent_distance/{a}-{b}", rr.Scalars.columns(scalars=d))
    thr = R.thrust(ds, run)
    if thr is not None:
        for i in range(n_a):
            send(f"plots/thrust/agent_{i}", rr.Scalars.columns(scalars=thr[:, i]))
    rpm = R.rotor_speeds(ds, run)
    if rpm is not None:
        for i in range(n_a):
            ent = f"plots/rotor_speed/agent_{i}"
            rec.log(ent, rr.SeriesLines(names=[f"rotor {k}" for k in range(rpm.shape[2])]), static=True)
            send(ent, rr.Scalars.columns(scalars=rpm[:, i].ravel()).partition(np.full(n_t, rpm.shape[2])))
    rec.flush()
    rec.disconnect()


def export_rerun(ds: xr.Dataset, out: str | Path, *, run: int = 0, trail_seconds: float = 4.0) -> ExportResult:
    """Write run ``run`` of ``ds`` to the Rerun recording ``out`` (``.rrd``), atomically.

    Parameters
    ----------
    ds : xarray.Dataset
        A result.
    out : path
        Output file; ``.rrd`` is appended if it has another suffix.
    run : int
        Run index.
    trail_seconds : float
        Length of the agents' trails, s.
    """
    from . import require_module
    require_module("rerun", "rerun-sdk", "--format rerun")
    run = R.check_run(ds, run)
    if not trail_seconds > 0:
        raise ConfigError("--trail-seconds", f"must be > 0, got {trail_seconds}")
    out = Path(out)
    if out.suffix != ".rrd":
        out = out.with_name(out.name + ".rrd")
    atomic_file(out, lambda tmp: write_rrd(ds, tmp, run=run, trail_seconds=trail_seconds))
    t = R.times(ds)
    return ExportResult(paths=[out], notes=[f"{R.n_agents(ds)} agents, timeline '{TIMELINE}' "
                                            f"{t[0]:g} .. {t[-1]:g} s; open with: rerun {out}"])
