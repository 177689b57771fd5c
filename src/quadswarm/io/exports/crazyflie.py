"""Crazyflie / Crazyswarm2 trajectories: one uav_trajectories CSV per agent and a ``crazyflies.yaml``.

File format (what Crazyswarm2's ``crazyflie_py.uav_trajectory.Trajectory.loadcsv`` reads and
``Crazyflie.uploadTrajectory`` sends to the firmware's high-level commander): one header line
``Duration,x^0,...,x^7,y^0,...,y^7,z^0,...,z^7,yaw^0,...,yaw^7``, then one row per piece: its
duration (s) and the ascending coefficients of x, y, z (m) and yaw (rad) as polynomials of
degree 7 in the time local to the piece, ``p(tau) = sum_k c_k tau^k``, ``0 <= tau <= duration``.
The pieces are flown one after the other from the trajectory's start.  Coefficients are written
with 17 significant digits (exact round trip); the firmware stores them as float32.

Two sources:

* ``plan`` -- the leader's piecewise-polynomial plan (MINCO, quintic pieces) and, for a
  follower, the plan plus its formation reference, converted exactly: the two are spliced on
  the union of their breaks, every piece re-expanded about its new start (Taylor shift) and
  padded to 8 coefficients;
* ``path`` -- the simulated positions, fitted by a degree-7 spline with knots of multiplicity 5
  (continuous position, velocity and acceleration at every joint), least squares with
  :func:`scipy.interpolate.make_lsq_spline`; a piece whose error exceeds the tolerance is split
  in two until every piece is within it.  The error is measured on a grid 8 times finer than
  the recording, against a cubic Hermite interpolant of the recorded positions and velocities
  (a cubic spline of the positions when velocities are not recorded).

Before anything is written, the trajectory is checked against the Crazyflie: at most
:data:`MAX_PIECES` pieces, and speed, acceleration and tilt within a :class:`VehicleLimits`
profile (:data:`PROFILES`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import xarray as xr

from ...errors import ConfigError
from . import _result as R
from ._files import ExportResult, atomic_file

__all__ = ["VehicleLimits", "PROFILES", "MAX_PIECES", "PIECE_BYTES", "TRAJECTORY_MEMORY_BYTES", "Trajectory4D",
           "plan_trajectory", "fit_trajectory", "trajectory_extremes", "check_trajectory", "csv_text",
           "export_crazyflie", "limits_with"]

# Trajectory memory of the Crazyflie firmware's high-level commander (bitcraze/crazyflie-firmware,
# src/modules/src/crtp_commander_high_level.c: ``#define TRAJECTORY_MEMORY_SIZE 4096``, "4k allows
# us to store 31 poly4d pieces"); one uncompressed piece is ``struct poly4d { float p[4][PP_SIZE];
# float duration; }`` with ``PP_SIZE = PP_DEGREE + 1 = 8`` (src/modules/interface/pptraj.h):
# 4 * 8 + 1 floats of 4 bytes = 132 bytes.
TRAJECTORY_MEMORY_BYTES = 4096
PIECE_BYTES = (4 * 8 + 1) * 4
MAX_PIECES = TRAJECTORY_MEMORY_BYTES // PIECE_BYTES      # 31

DEGREE = 7
N_COEF = DEGREE + 1
HEADER = "Duration," + ",".join(f"{a}^{k}" for a in ("x", "y", "z", "yaw") for k in range(N_COEF))


@dataclass(frozen=True)
class VehicleLimits:
    """Feasibility limits of a vehicle: speed (m/s), acceleration (m/s^2) and tilt (deg)."""

    name: str
    vmax: float
    amax: float
    tilt_max_deg: float
    source: str = ""


# Crazyflie 2.x with the firmware's default (PID) controllers; bitcraze/crazyflie-firmware,
# src/platform/interface/platform_defaults_cf2.h:
# * vmax: PID_POS_VEL_X_MAX = PID_POS_VEL_Y_MAX = PID_POS_VEL_Z_MAX = 1.0 m/s, the velocity the
#   position controller commands at most (position_controller_pid.c: outputLimit = xVelMax * 1.1);
# * tilt: PID_VEL_ROLL_MAX = PID_VEL_PITCH_MAX = 20 deg, the roll/pitch the velocity controller
#   commands at most;
# * amax: 4 motors * THRUST_MAX 0.1125 N / CF_MASS 0.029 kg = 15.5 m/s^2 of specific thrust (2.1+
#   propellers), minus g: 5.7 m/s^2 is available in every direction, straight up included.
PROFILES: dict[str, VehicleLimits] = {
    "crazyflie-2.x": VehicleLimits(
        name="crazyflie-2.x", vmax=1.0, amax=round(4 * 0.1125 / 0.029 - 9.81, 2), tilt_max_deg=20.0,
        source="crazyflie-firmware platform_defaults_cf2.h (PID_POS_VEL_*_MAX, PID_VEL_ROLL/PITCH_MAX, "
               "THRUST_MAX, CF_MASS)"),
}


@dataclass(frozen=True)
class Trajectory4D:
    """A piecewise degree-7 trajectory in x, y, z, yaw (the Crazyflie's ``poly4d`` pieces).

    Attributes
    ----------
    t0 : float
        Start time in the result's clock, s.
    durations : (K,) float
        Piece durations, s.
    coeffs : (K, 4, 8) float
        Ascending coefficients per piece of x, y, z (m/s^k) and yaw (rad/s^k) in local time.
    max_error : float or None
        Largest position error of a fitted path, m (``None`` for an exact conversion).
    max_yaw_error : float or None
        Largest yaw error of a fitted path, rad.
    """

    t0: float
    durations: np.ndarray
    coeffs: np.ndarray
    max_error: float | None = None
    max_yaw_error: float | None = None

    @property
    def n_pieces(self) -> int:
        return int(self.durations.size)

    @property
    def breaks(self) -> np.ndarray:
        """Piece boundaries ``(K+1,)``, s."""
        return self.t0 + np.concatenate([[0.0], np.cumsum(self.durations)])

    def __call__(self, t: np.ndarray, order: int = 0) -> np.ndarray:
        """Derivatives 0..order at times ``t (M,)``: ``(order+1, M, 4)``."""
        t = np.asarray(t, float)
        b = self.breaks
        k = np.clip(np.searchsorted(b, t, side="right") - 1, 0, self.n_pieces - 1)
        tau = t - b[k]
        c = self.coeffs[k]                                   # (M, 4, 8)
        out = []
        for _ in range(order + 1):
            out.append(np.polynomial.polynomial.polyval(tau[:, None], np.moveaxis(c, -1, 0), tensor=False))
            c = c[..., 1:] * np.arange(1, c.shape[-1])
            if c.shape[-1] == 0:
                c = np.zeros((*c.shape[:-1], 1))
        return np.stack(out)


# --------------------------------------------------------------------------- exact plan conversion


def _taylor_shift(c: np.ndarray, s: float) -> np.ndarray:
    """Coefficients of ``q(tau) = p(tau + s)`` from ascending ``c (..., D+1)`` of ``p``."""
    n = c.shape[-1]
    j = np.arange(n)
    binom = np.array([[math.comb(a, b) for b in range(n)] for a in range(n)], float)   # C(n, j)
    pw = np.clip(j[:, None] - j[None, :], 0, None)
    m = np.where(j[:, None] >= j[None, :], binom * np.power(float(s), pw), 0.0)         # (n, j)
    return c @ m


def _local_coeffs(breaks: np.ndarray, coeffs: np.ndarray, a: float) -> np.ndarray:
    """``(3, D+1)`` coefficients, in time local to ``a``, of a piecewise polynomial on a piece starting at ``a``.

    The segment starting at ``a`` must not contain a break (the callers cut at the union of all
    breaks). Before the first break the first position is held and after the last break the
    final one (degree 0), as :class:`~quadswarm.planning.polynomial.PiecewisePolynomial` does.
    """
    k_last = coeffs.shape[0] - 1
    if a < breaks[0]:                       # before the start: the first position is held
        out = np.zeros_like(coeffs[0])
        out[:, 0] = coeffs[0][:, 0]
        return out
    if a >= breaks[-1]:
        end = _taylor_shift(coeffs[k_last], float(breaks[-1] - breaks[k_last]))
        out = np.zeros_like(end)
        out[:, 0] = end[:, 0]
        return out
    k = int(np.clip(np.searchsorted(breaks, a, side="right") - 1, 0, k_last))
    return _taylor_shift(coeffs[k], float(max(a - breaks[k], 0.0)))


def _pad(c: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros((*c.shape[:-1], n))
    out[..., :c.shape[-1]] = c
    return out


def plan_trajectory(ds: xr.Dataset, agent: int, *, t_end: float | None = None) -> Trajectory4D:
    """The planned trajectory of ``agent`` (leader plan + formation reference), converted exactly.

    Parameters
    ----------
    ds : xarray.Dataset
        A result with the plan variables (:func:`._result.has_plan`).
    agent : int
        Agent index (0 = leader).
    t_end : float, optional
        End of the export, s (default: the last finite break of the plan or of the formation
        references, at most the recorded horizon).

    Returns
    -------
    Trajectory4D
        Pieces on the union of the plan's and the formation references' breaks; yaw is the
        scenario's constant yaw reference.
    """
    lead = R.leader_plan(ds)
    fp = R.formation_plan(ds)
    if lead is None or fp is None:
        raise ConfigError("--source", "this result stores no plan (plan_* / formation_* variables); "
                          "use --source path to fit the simulated path")
    hb, hc = fp[0], fp[1][agent]
    t = R.times(ds)
    t0 = float(t[0])
    if t_end is None:
        finite = np.concatenate([lead.breaks[np.isfinite(lead.breaks)], hb[np.isfinite(hb)]])
        t_end = min(float(t[-1]), float(finite.max())) if finite.size else float(t[-1])
    cuts = np.concatenate([[t0, t_end], lead.breaks, hb])
    cuts = np.unique(cuts[np.isfinite(cuts) & (cuts >= t0) & (cuts <= t_end)])
    cuts = cuts[np.concatenate([[True], np.diff(cuts) > 1e-12])]
    if cuts.size < 2:
        raise ConfigError("--source", f"the plan has no duration after t = {t0:g} s")
    rows = []
    for a in cuts[:-1]:
        c = _local_coeffs(lead.breaks, lead.coeffs, a)
        h = _local_coeffs(hb, hc, a)
        n = max(c.shape[-1], h.shape[-1])
        xyz = _pad(c, n) + _pad(h, n)
        if n > N_COEF:
            if np.any(xyz[:, N_COEF:] != 0.0):
                raise ConfigError("--source", f"the plan has degree {n - 1} pieces; the Crazyflie takes degree "
                                  f"{DEGREE} at most (use --source path to fit the path)")
            xyz = xyz[:, :N_COEF]
        piece = np.zeros((4, N_COEF))
        piece[:3] = _pad(xyz, N_COEF)
        piece[3, 0] = R.yaw_reference(ds)
        rows.append(piece)
    return Trajectory4D(t0=t0, durations=np.diff(cuts), coeffs=np.stack(rows))


# --------------------------------------------------------------------------- fitted path


def _dense_times(t: np.ndarray, sub: int) -> np.ndarray:
    h = np.diff(t)
    inner = (t[:-1, None] + h[:, None] * (np.arange(sub) / sub)[None, :]).ravel()
    return np.concatenate([inner, t[-1:]])


def fit_trajectory(t: np.ndarray, p: np.ndarray, *, v: np.ndarray | None = None, yaw: np.ndarray | None = None,
                   tolerance: float = 0.01, yaw_tolerance: float = math.radians(2.0), min_piece_samples: int = 8,
                   max_splits: int = 40) -> Trajectory4D:
    """Fit recorded samples with C^2 degree-7 pieces, each within ``tolerance`` of the path.

    Parameters
    ----------
    t : (T,) float
        Sample times, s, increasing.
    p : (T, 3) float
        Positions, m.
    v : (T, 3) float, optional
        Velocities, m/s: the path between samples is their cubic Hermite interpolant.
    yaw : (T,) float, optional
        Yaw, rad (unwrapped here); 0 if not given.
    tolerance : float
        Largest position error allowed, m (on the dense grid).
    yaw_tolerance : float
        Largest yaw error allowed, rad.
    min_piece_samples : int
        A piece is never split below this many recording intervals (keeps the least-squares
        problem well posed); if such a piece is still too far, ``ConfigError`` on ``--tolerance``.
    max_splits : int
        Rounds of splitting at most.

    Returns
    -------
    Trajectory4D
        With ``max_error`` (m) and ``max_yaw_error`` (rad) measured on the dense grid.
    """
    from scipy.interpolate import CubicHermiteSpline, make_interp_spline, make_lsq_spline

    t = np.asarray(t, float)
    p = np.asarray(p, float)
    if t.size < min_piece_samples + 1:
        raise ConfigError("--run", f"the run has {t.size} samples; fitting needs at least {min_piece_samples + 1}")
    if not (np.all(np.isfinite(p)) and (v is None or np.all(np.isfinite(v)))):
        raise ConfigError("--run", "the run has non-finite positions (it diverged): nothing to fit")
    psi = np.zeros(t.size) if yaw is None else np.unwrap(np.asarray(yaw, float))
    y = np.column_stack([p, psi])
    ref_p = CubicHermiteSpline(t, p, v, axis=0) if v is not None else make_interp_spline(t, p, k=3, axis=0)
    ref_psi = make_interp_spline(t, psi, k=3) if yaw is not None else None
    td = _dense_times(t, 8)
    want_p = ref_p(td)
    want_psi = ref_psi(td) if ref_psi is not None else np.zeros(td.size)
    min_len = min_piece_samples * float(np.min(np.diff(t)))
    breaks = np.array([t[0], t[-1]])
    for _ in range(max_splits):
        inner = np.repeat(breaks[1:-1], DEGREE - 2)               # multiplicity 5: C^2 joints
        knots = np.concatenate([np.full(N_COEF, breaks[0]), inner, np.full(N_COEF, breaks[-1])])
        spl = make_lsq_spline(t, y, knots, k=DEGREE, axis=0)
        got = spl(td)
        e_p = np.linalg.norm(got[:, :3] - want_p, axis=1)
        e_psi = np.abs(got[:, 3] - want_psi)
        piece = np.clip(np.searchsorted(breaks, td, side="right") - 1, 0, breaks.size - 2)
        worst_p = np.zeros(breaks.size - 1)
        worst_psi = np.zeros(breaks.size - 1)
        np.maximum.at(worst_p, piece, e_p)
        np.maximum.at(worst_psi, piece, e_psi)
        bad = (worst_p > tolerance) | (worst_psi > yaw_tolerance)
        if not bad.any():
            break
        lengths = np.diff(breaks)
        stuck = bad & (lengths < 2.0 * min_len)
        if stuck.any():
            k = int(np.flatnonzero(stuck)[0])
            raise ConfigError("--tolerance", f"cannot fit the path within {tolerance * 1000:g} mm near "
                              f"t = {breaks[k]:.2f} s with pieces of at least {min_piece_samples} samples "
                              f"(error {worst_p[k] * 1000:.3g} mm); loosen --tolerance")
        mids = 0.5 * (breaks[:-1] + breaks[1:])[bad]
        breaks = np.sort(np.concatenate([breaks, mids]))
    else:
        raise ConfigError("--tolerance", f"no fit within {tolerance * 1000:g} mm after {max_splits} rounds")
    # local monomials of each piece: derivatives at its start (right-sided at a knot) / k!
    starts = breaks[:-1]
    der = np.stack([spl(starts, nu=k) / math.factorial(k) for k in range(N_COEF)])   # (8, K, 4)
    coeffs = np.ascontiguousarray(np.transpose(der, (1, 2, 0)))                      # (K, 4, 8)
    return Trajectory4D(t0=float(t[0]), durations=np.diff(breaks), coeffs=coeffs,
                        max_error=float(e_p.max()), max_yaw_error=float(e_psi.max()))


# --------------------------------------------------------------------------- feasibility


def trajectory_extremes(traj: Trajectory4D, g: float, *, dt: float = 0.005) -> dict[str, tuple[float, float]]:
    """Largest speed (m/s), acceleration (m/s^2) and tilt (deg) of ``traj`` with the time they occur.

    The tilt is the angle between the thrust direction ``a + g e_z`` and the vertical, as
    a differentially flat quadrotor must tilt to fly the trajectory.
    """
    n = max(int(math.ceil((traj.breaks[-1] - traj.t0) / dt)) + 1, 2)
    ts = np.linspace(traj.t0, traj.breaks[-1], n)
    ts = np.unique(np.concatenate([ts, traj.breaks]))
    d = traj(ts, order=2)
    speed = np.linalg.norm(d[1, :, :3], axis=1)
    acc = np.linalg.norm(d[2, :, :3], axis=1)
    f = d[2, :, :3] + np.array([0.0, 0.0, g])
    tilt = np.degrees(np.arccos(np.clip(f[:, 2] / np.maximum(np.linalg.norm(f, axis=1), 1e-12), -1.0, 1.0)))
    return {k: (float(x.max()), float(ts[int(np.argmax(x))])) for k, x in
            (("speed", speed), ("acceleration", acc), ("tilt", tilt))}


def check_trajectory(traj: Trajectory4D, limits: VehicleLimits, g: float, label: str) -> None:
    """``ConfigError`` (naming the option to change) if ``traj`` cannot be flown by the vehicle."""
    ext = trajectory_extremes(traj, g)
    for key, opt, lim, unit in (("speed", "--vmax", limits.vmax, "m/s"), ("acceleration", "--amax", limits.amax,
                                "m/s^2"), ("tilt", "--tilt-max-deg", limits.tilt_max_deg, "deg")):
        val, at = ext[key]
        if val > lim:
            raise ConfigError(opt, f"{label} needs a {key} of {val:.3g} {unit} (t = {at:.2f} s), above the "
                              f"{limits.name} limit {lim:g} {unit}; change {opt} or pass --no-check")


# --------------------------------------------------------------------------- files


def csv_text(traj: Trajectory4D) -> str:
    """The uav_trajectories CSV of ``traj`` (header + one row per piece, 17 significant digits)."""
    rows = np.column_stack([traj.durations, traj.coeffs.reshape(traj.n_pieces, 4 * N_COEF)])
    body = "\n".join(",".join(f"{x:.17g}" for x in r) for r in rows)
    return HEADER + "\n" + body + "\n"


def _yaml_text(ds: xr.Dataset, run: int, agents: Sequence[int], trajs: dict[int, Trajectory4D], source: str) -> str:
    import yaml
    robots = {}
    for i in agents:
        p0 = trajs[i](np.array([trajs[i].t0]))[0, 0, :3]
        robots[f"cf{i + 1}"] = {
            "enabled": True,
            "uri": f"radio://0/80/2M/E7E7E7E7{i + 1:02X}",
            "initial_position": [round(float(p0[0]), 4), round(float(p0[1]), 4), 0.0],
            "type": "cf21",
        }
    head = (f"# Crazyswarm2 robots for the quadswarm result {R.name(ds) or '?'} (run {run}, {source}).\n"
            "# cfN flies cfN.csv = agent N-1 (agent 0 is the leader); initial_position is on the floor below\n"
            "# the trajectory's start. The uri values are placeholders: set each robot's radio address.\n")
    return head + yaml.safe_dump({"robots": robots}, sort_keys=False, default_flow_style=None)


def _agents(ds: xr.Dataset, agents: Sequence[int] | None) -> list[int]:
    n = R.n_agents(ds)
    if agents is None:
        return list(range(n))
    bad = [a for a in agents if not 0 <= int(a) < n]
    if bad or not agents:
        raise ConfigError("--agents", f"agents must be in 0..{n - 1} (0 = leader), got {list(agents)}")
    return sorted({int(a) for a in agents})


def export_crazyflie(ds: xr.Dataset, out: str | Path, *, run: int = 0, agents: Sequence[int] | None = None,
                     source: str = "auto", tolerance: float = 0.01, limits: VehicleLimits | None = None,
                     check: bool = True) -> ExportResult:
    """Write ``OUT/cfN.csv`` for every agent and ``OUT/crazyflies.yaml``.

    Parameters
    ----------
    ds : xarray.Dataset
        A result.
    out : path
        Output directory (created).
    run : int
        Run index.
    agents : sequence of int, optional
        Agents to export (default all; 0 = leader).
    source : {"auto", "plan", "path"}
        ``plan``: the stored plan, converted exactly; ``path``: the simulated positions, fitted;
        ``auto``: the plan when the file stores one, else the path.
    tolerance : float
        Position error bound of a fitted path, m.
    limits : VehicleLimits, optional
        Vehicle profile (default :data:`PROFILES` ``["crazyflie-2.x"]``).
    check : bool
        Refuse (``ConfigError``) a trajectory with more than :data:`MAX_PIECES` pieces or beyond ``limits``.

    Returns
    -------
    ExportResult
        The files written and one note per agent (pieces, error).
    """
    run = R.check_run(ds, run)
    if source not in ("auto", "plan", "path"):
        raise ConfigError("--source", f"unknown source {source!r}; choose from auto, plan, path")
    if not tolerance > 0:
        raise ConfigError("--tolerance", f"must be > 0 m, got {tolerance}")
    limits = limits or PROFILES["crazyflie-2.x"]
    chosen = _agents(ds, agents)
    if source == "auto":
        source = "plan" if R.has_plan(ds) else "path"
    trajs: dict[int, Trajectory4D] = {}
    if source == "plan":
        for i in chosen:
            trajs[i] = plan_trajectory(ds, i)
    else:
        t = R.times(ds)
        p = R.positions(ds, run)
        v = R.velocities(ds, run)
        psi = R.yaw_angles(ds, run)
        for i in chosen:
            trajs[i] = fit_trajectory(t, p[:, i], v=None if v is None else v[:, i],
                                      yaw=None if psi is None else psi[:, i], tolerance=tolerance)
    g = R.gravity(ds)
    notes = []
    for i in chosen:
        tr = trajs[i]
        label = f"cf{i + 1} (agent {i})"
        if check:
            if tr.n_pieces > MAX_PIECES:
                hint = ("loosen --tolerance or export a shorter run" if source == "path"
                        else "export the fitted path (--source path) or a shorter plan")
                raise ConfigError("--tolerance" if source == "path" else "--source",
                                  f"{label} needs {tr.n_pieces} pieces, more than the {MAX_PIECES} that fit in "
                                  f"the Crazyflie's {TRAJECTORY_MEMORY_BYTES}-byte trajectory memory "
                                  f"({PIECE_BYTES} bytes per piece); {hint}, or pass --no-check")
            check_trajectory(tr, limits, g, label)
        err = ("exact" if tr.max_error is None
               else f"max error {tr.max_error * 1000:.2f} mm (bound {tolerance * 1000:g} mm)")
        ext = trajectory_extremes(tr, g)
        notes.append(f"cf{i + 1}.csv: agent {i}, {tr.n_pieces} piece(s), {tr.breaks[-1] - tr.t0:.2f} s, {err}, "
                     f"max speed {ext['speed'][0]:.2f} m/s, tilt {ext['tilt'][0]:.1f} deg")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} exists and is not a directory")
    texts = {out / f"cf{i + 1}.csv": csv_text(trajs[i]) for i in chosen}
    texts[out / "crazyflies.yaml"] = _yaml_text(ds, run, chosen, trajs, source)
    written = []
    for path, text in texts.items():
        written.append(atomic_file(path, lambda tmp, text=text: tmp.write_text(text)))
    return ExportResult(paths=written, notes=notes)


def limits_with(base: VehicleLimits, vmax: float | None = None, amax: float | None = None,
                tilt_max_deg: float | None = None) -> VehicleLimits:
    """``base`` with the given limits overridden (``None`` keeps the profile's value)."""
    over = {k: float(v) for k, v in (("vmax", vmax), ("amax", amax), ("tilt_max_deg", tilt_max_deg)) if v is not None}
    for k, v in over.items():
        if not v > 0:
            raise ConfigError(f"--{k.replace('_', '-')}", f"must be > 0, got {v}")
    return replace(base, **over, name=f"{base.name} (overridden)" if over else base.name)
