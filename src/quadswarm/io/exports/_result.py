"""Everything the exporters read from a result :class:`xarray.Dataset`, in one place.

The exporters never touch ``ds[...]`` or ``ds.attrs`` themselves: they call these accessors,
so a change of the result layout or of the scenario schema is adapted here only.  Every
accessor works from the channels a file has and returns ``None`` (or an empty list / array)
for what is absent, whichever paper produced the file.

Layout read (see :func:`quadswarm.sim.runner.simulate`): dims ``(time, run, agent, ...)``,
agent 0 = leader, SI units; ``position``, ``velocity`` (world frame); ``rotation`` (body to
world, paper 002) or ``attitude`` (Z-Y-X Euler angles, paper 000); ``angular_velocity`` (body
frame) or ``attitude_rate`` (Euler rates); ``reference_position``, ``thrust``, ``rotor_speed``;
the plan variables ``plan_breaks``/``plan_coeffs`` and ``formation_breaks``/``formation_coeffs``;
the attributes ``scenario`` (JSON), ``obstacles``, ``corridor_path``, ``corridor_polytopes``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from ...errors import ConfigError
from ...planning.polynomial import PiecewisePolynomial
from ...rotations import euler_zyx_to_matrix, matrix_to_euler_zyx

__all__ = [
    "load", "check_run", "require", "name", "times", "record_dt", "n_agents", "positions", "velocities",
    "rotations", "yaw_angles", "body_rates", "reference_positions", "thrust", "rotor_speeds", "formation_error",
    "graph_edges", "adjacent_pairs", "obstacles", "obstacle_height", "corridor", "leader_plan", "formation_plan",
    "has_plan", "yaw_reference", "gravity",
]


# --------------------------------------------------------------------------- file and run


def load(path: str | Path) -> xr.Dataset:
    """Open a result file, refusing (``ConfigError`` on ``RESULT``) what is not one."""
    from ..results import read_result
    path = Path(path)
    if not path.is_file():
        raise ConfigError("RESULT", f"file not found: {path}")
    try:
        ds = read_result(path)
    except (OSError, ValueError) as e:
        raise ConfigError("RESULT", f"{path} is not a quadswarm result file ({type(e).__name__})") from None
    if "scenario" not in ds.attrs or "position" not in ds:
        raise ConfigError("RESULT", f"{path} is not a quadswarm result file (no scenario or position)")
    return ds


def check_run(ds: xr.Dataset, run: int) -> int:
    """``run`` if it is a run of ``ds``, else ``ConfigError`` on ``--run``."""
    n = int(ds.sizes.get("run", 1))
    if not 0 <= int(run) < n:
        raise ConfigError("--run", f"run {run} does not exist: this result has {n} run(s), 0..{n - 1}")
    return int(run)


def require(ds: xr.Dataset, channels: list[str], what: str) -> None:
    """``ConfigError`` on ``RESULT`` naming the missing channels ``what`` needs."""
    missing = [c for c in channels if c not in ds]
    if missing:
        raise ConfigError("RESULT", f"{what} needs the channel(s) {', '.join(missing)}, which this result "
                          "does not have (record them: simulation.record: all)")


def _scenario(ds: xr.Dataset) -> dict[str, Any]:
    try:
        return json.loads(ds.attrs.get("scenario", "{}"))
    except (TypeError, ValueError):
        return {}


def name(ds: xr.Dataset) -> str:
    """The scenario's name (``""`` if unknown)."""
    return str(ds.attrs.get("scenario_name", _scenario(ds).get("name", "")))


# --------------------------------------------------------------------------- time series


def times(ds: xr.Dataset) -> np.ndarray:
    """Recorded times ``(T,)``, s."""
    return np.asarray(ds["time"].values, float)


def record_dt(ds: xr.Dataset) -> float:
    """Recording period, s (attribute ``record_dt_s``, else from the time axis)."""
    if "record_dt_s" in ds.attrs:
        return float(ds.attrs["record_dt_s"])
    t = times(ds)
    return float(t[1] - t[0]) if t.size > 1 else 0.0


def n_agents(ds: xr.Dataset) -> int:
    """Number of agents, leader included."""
    return int(ds.sizes["agent"])


def _run(ds: xr.Dataset, var: str, run: int) -> np.ndarray | None:
    if var not in ds:
        return None
    v = ds[var]
    return np.asarray((v.isel(run=run) if "run" in v.dims else v).values, float)


def positions(ds: xr.Dataset, run: int) -> np.ndarray:
    """Positions ``(T, A, 3)``, m, world frame."""
    require(ds, ["position"], "this export")
    return _run(ds, "position", run)


def velocities(ds: xr.Dataset, run: int) -> np.ndarray | None:
    """Velocities ``(T, A, 3)``, m/s, world frame."""
    return _run(ds, "velocity", run)


def rotations(ds: xr.Dataset, run: int) -> np.ndarray | None:
    """Body-to-world rotation matrices ``(T, A, 3, 3)``.

    From ``rotation`` (paper 002) or from the Z-Y-X Euler ``attitude`` (paper 000,
    :func:`quadswarm.rotations.euler_zyx_to_matrix`); ``None`` without either.
    """
    r = _run(ds, "rotation", run)
    if r is not None:
        return r
    eta = _run(ds, "attitude", run)
    return None if eta is None else euler_zyx_to_matrix(eta)


def yaw_angles(ds: xr.Dataset, run: int) -> np.ndarray | None:
    """Yaw ``psi`` of the Z-Y-X convention ``(T, A)``, rad in (-pi, pi] (``None`` without attitude)."""
    eta = _run(ds, "attitude", run)
    if eta is not None:
        return eta[..., 2]
    r = _run(ds, "rotation", run)
    return None if r is None else matrix_to_euler_zyx(r)[..., 2]


def body_rates(ds: xr.Dataset, run: int) -> np.ndarray | None:
    """Angular velocity in body coordinates ``(T, A, 3)``, rad/s.

    ``angular_velocity`` as recorded (paper 002), or from the Z-Y-X Euler angles and rates
    (paper 000): ``p = phi' - psi' sin(theta)``, ``q = theta' cos(phi) + psi' sin(phi) cos(theta)``,
    ``r = -theta' sin(phi) + psi' cos(phi) cos(theta)``.
    """
    w = _run(ds, "angular_velocity", run)
    if w is not None:
        return w
    eta, rate = _run(ds, "attitude", run), _run(ds, "attitude_rate", run)
    if eta is None or rate is None:
        return None
    ph, th = eta[..., 0], eta[..., 1]
    dph, dth, dps = rate[..., 0], rate[..., 1], rate[..., 2]
    return np.stack([dph - dps * np.sin(th),
                     dth * np.cos(ph) + dps * np.sin(ph) * np.cos(th),
                     -dth * np.sin(ph) + dps * np.cos(ph) * np.cos(th)], -1)


def reference_positions(ds: xr.Dataset, run: int) -> np.ndarray | None:
    """Each agent's position reference ``(T, A, 3)``, m (leader plan + formation reference)."""
    return _run(ds, "reference_position", run)


def thrust(ds: xr.Dataset, run: int) -> np.ndarray | None:
    """Collective thrust ``(T, A)``, N."""
    return _run(ds, "thrust", run)


def rotor_speeds(ds: xr.Dataset, run: int) -> np.ndarray | None:
    """Rotor speeds ``(T, A, 4)``, rpm."""
    return _run(ds, "rotor_speed", run)


def formation_error(ds: xr.Dataset, run: int) -> np.ndarray | None:
    """``max_i ||p_i - p_0 - h_i||`` over the followers ``(T,)``, m.

    ``h_i = ref_i - ref_0`` from ``reference_position``; without it, ``h_i(t)`` from the stored
    formation plan; ``None`` without either (or without followers).
    """
    p = positions(ds, run)
    if p.shape[1] < 2:
        return None
    ref = reference_positions(ds, run)
    if ref is not None:
        h = ref[:, 1:] - ref[:, :1]
    else:
        fp = formation_plan(ds)
        if fp is None:
            return None
        t = times(ds)
        h = np.stack([PiecewisePolynomial(fp[0], fp[1][i])(t)[0] for i in range(1, p.shape[1])], 1)
    return np.linalg.norm(p[:, 1:] - p[:, :1] - h, axis=-1).max(axis=1)


# --------------------------------------------------------------------------- scenario facts


def graph_edges(ds: xr.Dataset) -> list[tuple[int, int]]:
    """Communication links as agent pairs ``(i, j)``, ``i < j``: follower edges and leader links ``(0, i)``."""
    topo = _scenario(ds).get("topology", {})
    pairs = {tuple(sorted((int(e[0]), int(e[1])))) for e in topo.get("edges", [])}
    pairs |= {(0, int(link[0])) for link in topo.get("leader_links", [])}
    n = n_agents(ds)
    return sorted(p for p in pairs if p[0] != p[1] and 0 <= p[0] < n and 0 <= p[1] < n)


def adjacent_pairs(ds: xr.Dataset) -> list[tuple[int, int]]:
    """Agent pairs whose distance the scenario monitors (``formation.adjacent_pairs``; may be empty)."""
    return [(int(a), int(b)) for a, b in _scenario(ds).get("formation", {}).get("adjacent_pairs", [])]


def obstacles(ds: xr.Dataset) -> np.ndarray:
    """Vertical cylinders ``(K, 3)`` rows ``(x, y, radius)``, m (``(0, 3)`` without obstacles)."""
    try:
        cyl = np.asarray(json.loads(ds.attrs.get("obstacles", "[]")), float)
    except (TypeError, ValueError):
        return np.zeros((0, 3))
    return cyl.reshape(-1, 3)


def obstacle_height(ds: xr.Dataset) -> float:
    """Height of the cylinders, m (``obstacles.height`` of the scenario; 3 m if not stated)."""
    ob = _scenario(ds).get("obstacles") or {}
    return float(ob.get("height", 3.0))


def corridor(ds: xr.Dataset) -> tuple[np.ndarray, list[np.ndarray]] | None:
    """The leader's safe flight corridor: ``path (M+1, 3)`` m and ``M`` polytopes ``(m_k, 4)``.

    Polytope rows ``[n_x, n_y, n_z, d]`` mean ``n . x + d <= 0`` inside; ``None`` if not stored.
    """
    if "corridor_path" not in ds.attrs or "corridor_polytopes" not in ds.attrs:
        return None
    path = np.asarray(json.loads(ds.attrs["corridor_path"]), float).reshape(-1, 3)
    polys = [np.asarray(h, float).reshape(-1, 4) for h in json.loads(ds.attrs["corridor_polytopes"])]
    return path, polys


def has_plan(ds: xr.Dataset) -> bool:
    """Whether the file stores the leader plan and the formation references."""
    return all(v in ds for v in ("plan_breaks", "plan_coeffs", "formation_breaks", "formation_coeffs"))


def leader_plan(ds: xr.Dataset) -> PiecewisePolynomial | None:
    """The leader's planned trajectory ``p_0*(t)`` (``plan_breaks``, ``plan_coeffs``), or ``None``."""
    if "plan_breaks" not in ds or "plan_coeffs" not in ds:
        return None
    return PiecewisePolynomial(np.asarray(ds["plan_breaks"].values, float),
                               np.asarray(ds["plan_coeffs"].values, float))


def formation_plan(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray] | None:
    """Formation references ``h_i*(t)``: ``breaks (K+1,)`` s and ``coeffs (A, K, 3, D+1)``, or ``None``.

    Row 0 (the leader) is zero; follower ``i``'s reference is ``p_0*(t) + h_i*(t)``.
    """
    if "formation_breaks" not in ds or "formation_coeffs" not in ds:
        return None
    return (np.asarray(ds["formation_breaks"].values, float), np.asarray(ds["formation_coeffs"].values, float))


def yaw_reference(ds: xr.Dataset) -> float:
    """The agents' yaw reference, rad (``formation.yaw``; quadswarm 0.1 files: ``controller.yaw`` /
    ``tracking.psi_d``; 0 if not stated)."""
    s = _scenario(ds)
    for block, key in (("formation", "yaw"), ("controller", "yaw"), ("tracking", "psi_d")):
        v = (s.get(block) or {}).get(key)
        if v is not None:
            return float(v)
    return 0.0


def gravity(ds: xr.Dataset) -> float:
    """Gravitational acceleration of the scenario's vehicle, m/s^2 (9.81 if not stated)."""
    return float((_scenario(ds).get("vehicle") or {}).get("g", 9.81))
