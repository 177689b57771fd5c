"""Crazyflie / Crazyswarm2 export: the CSV read back the way Crazyswarm2 reads it, evaluated with numpy.

``load_pieces`` parses a file exactly as ``crazyflie_py.uav_trajectory.Trajectory.loadcsv`` does
(``np.loadtxt(..., delimiter=',', skiprows=1, usecols=range(33), ndmin=2)``: duration, then 8
ascending coefficients of x, y, z, yaw), and ``evaluate`` evaluates the pieces in local time with
:mod:`numpy.polynomial.polynomial` -- none of the exporter's own code.
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
import yaml
from numpy.polynomial import polynomial as P
from scipy.interpolate import CubicHermiteSpline

from quadswarm.cli import main
from quadswarm.io.exports import export
from quadswarm.io.exports.crazyflie import MAX_PIECES
from quadswarm.io.results import read_result, write_result
from quadswarm.planning.polynomial import PiecewisePolynomial

HEADER = ("Duration,x^0,x^1,x^2,x^3,x^4,x^5,x^6,x^7,y^0,y^1,y^2,y^3,y^4,y^5,y^6,y^7,"
          "z^0,z^1,z^2,z^3,z^4,z^5,z^6,z^7,yaw^0,yaw^1,yaw^2,yaw^3,yaw^4,yaw^5,yaw^6,yaw^7")


def load_pieces(path):
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=range(33), ndmin=2)
    return data[:, 0], data[:, 1:].reshape(-1, 4, 8)       # durations (K,), coeffs (K, [x y z yaw], 8)


def evaluate(durations, coeffs, t, t0=0.0, der=0):
    """Position/yaw derivative ``der`` at global times ``t``: ``(len(t), 4)``."""
    starts = t0 + np.concatenate([[0.0], np.cumsum(durations)[:-1]])
    k = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(durations) - 1)
    out = np.empty((len(t), 4))
    for j in range(len(durations)):
        sel = k == j
        for d in range(4):
            out[sel, d] = P.polyval(t[sel] - starts[j], P.polyder(coeffs[j, d], der))
    return out


def assert_joints_continuous(durations, coeffs, orders=(0, 1, 2)):
    for j in range(1, len(durations)):
        for m in orders:
            left = np.array([P.polyval(durations[j - 1], P.polyder(coeffs[j - 1, d], m)) for d in range(3)])
            right = np.array([P.polyder(coeffs[j, d], m)[0] for d in range(3)])
            # 1e-9 relative: the conversion is exact up to float64 rounding of the coefficients (~1e-13 seen)
            np.testing.assert_allclose(right, left, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(left).max()),
                                       err_msg=f"joint {j}, derivative {m}")


def test_minco_plan_is_converted_exactly(minco_result, tmp_path):
    res = export(minco_result, "crazyflie", tmp_path / "cf", source="plan")
    ds = read_result(minco_result)
    lead = PiecewisePolynomial(ds.plan_breaks.values, ds.plan_coeffs.values)
    hb, hc = ds.formation_breaks.values, ds.formation_coeffs.values
    # pieces on the union of the plan's breaks (0, 1.6, 3.6, 5.4, 7) and the formation's (1.3, 2.9, 4.4)
    want_breaks = np.array([0.0, 1.3, 1.6, 2.9, 3.6, 4.4, 5.4, 7.0])
    t = np.linspace(0.0, 7.0, 5601)
    for i in range(4):
        path = tmp_path / "cf" / f"cf{i + 1}.csv"
        assert path in res.paths
        assert path.read_text().splitlines()[0] == HEADER
        dur, c = load_pieces(path)
        # 1e-12 s: cumulative sums of float64 durations written with 17 digits
        np.testing.assert_allclose(np.concatenate([[0.0], np.cumsum(dur)]), want_breaks, atol=1e-12)
        ref = lead(t, order=2) + PiecewisePolynomial(hb, hc[i])(t, order=2)
        for der in range(3):
            got = evaluate(dur, c, t, der=der)[:, :3]
            # 1e-9 m (m/s, m/s^2): an exact re-expansion, only float64 rounding of the Taylor shifts remains
            np.testing.assert_allclose(got, ref[der], rtol=0, atol=1e-9)
        # C^2 at every joint (MINCO s = 3 is C^4 at its own joints; the formation start at 1.3 s is C^2)
        assert_joints_continuous(dur, c)
        np.testing.assert_array_equal(c[:, 3], 0.0)                  # yaw reference 0
        np.testing.assert_array_equal(c[:, :3, 6:], 0.0)             # quintics padded to 8 coefficients
    robots = yaml.safe_load((tmp_path / "cf" / "crazyflies.yaml").read_text())["robots"]
    assert list(robots) == ["cf1", "cf2", "cf3", "cf4"]
    for i, (name, r) in enumerate(robots.items()):
        assert set(r) == {"enabled", "uri", "initial_position", "type"} and r["enabled"] is True
        start = lead(0.0)[0] + PiecewisePolynomial(hb, hc[i])(0.0)[0]
        np.testing.assert_allclose(r["initial_position"], [start[0], start[1], 0.0], atol=1e-4)  # rounded to 0.1 mm
        assert r["uri"].startswith("radio://") and name == f"cf{i + 1}"


@pytest.mark.parametrize("which", ["result_000", "result_002"])
def test_simulated_path_is_fitted_within_the_bound(which, request, tmp_path):
    src = request.getfixturevalue(which)
    tol = 0.01
    res = export(src, "crazyflie", tmp_path / "cf", source="path", tolerance=tol, check=False)
    ds = read_result(src)
    t = ds.time.values
    p = ds.position.isel(run=0).values
    v = ds.velocity.isel(run=0).values
    fine = np.linspace(t[0], t[-1], 8 * (t.size - 1) + 1)
    for i in range(ds.sizes["agent"]):
        dur, c = load_pieces(tmp_path / "cf" / f"cf{i + 1}.csv")
        assert dur.sum() == pytest.approx(t[-1] - t[0], abs=1e-9)     # float64 sum of the piece durations
        err_samples = np.linalg.norm(evaluate(dur, c, t)[:, :3] - p[:, i], axis=1).max()
        assert err_samples <= tol                                      # the stated bound itself
        # between samples: against the cubic Hermite interpolant of the recorded positions and velocities
        ref = CubicHermiteSpline(t, p[:, i], v[:, i], axis=0)(fine)
        assert np.linalg.norm(evaluate(dur, c, fine)[:, :3] - ref, axis=1).max() <= tol
        assert_joints_continuous(dur, c)                            # C^2 at every joint
    assert any("max error" in n for n in res.notes)


def test_fitted_path_carries_the_recorded_yaw(minco_result, tmp_path):
    export(minco_result, "crazyflie", tmp_path / "cf", source="path", check=False)
    ds = read_result(minco_result)
    t = ds.time.values
    psi = 0.3 * np.sin(t)                                 # the synthetic attitude's yaw
    dur, c = load_pieces(tmp_path / "cf" / "cf2.csv")
    # the yaw is fitted on the same pieces with a 2 deg bound
    assert np.abs(evaluate(dur, c, t)[:, 3] - psi).max() <= np.radians(2.0)


def _cli(argv, capsys):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


def test_too_fast_for_the_crazyflie_is_refused(result_000, tmp_path, capsys):
    # the paper-000 leader reaches 1.7 m/s, above the profile's 1 m/s
    code, err = _cli([
        "export", str(result_000), "--format", "crazyflie", "--out", str(tmp_path / "cf")], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith("error: --vmax:")
    assert not (tmp_path / "cf").exists()                 # nothing written
    code, _ = _cli(["export", str(result_000), "--format", "crazyflie", "--out", str(tmp_path / "cf"),
                    "--vmax", "2.5"], capsys)
    assert code == 0 and len(list((tmp_path / "cf").glob("cf*.csv"))) == 5


def test_too_many_pieces_is_refused(tmp_path, capsys):
    # a 20 s path oscillating at 1.5 Hz needs more than 31 degree-7 pieces at 1 cm
    t = np.round(np.arange(0.0, 20.0 + 1e-9, 0.01), 10)
    w = 2 * np.pi * 1.5
    p = np.stack([0.2 * np.sin(w * t), 0.2 * np.cos(w * t), 1.0 + 0 * t], -1)[:, None, None, :]
    v = np.stack([0.2 * w * np.cos(w * t), -0.2 * w * np.sin(w * t), 0 * t], -1)[:, None, None, :]
    ds = xr.Dataset({"position": (("time", "run", "agent", "axis"), p),
                     "velocity": (("time", "run", "agent", "axis"), v)},
                    coords={"time": t, "run": [0], "agent": [0], "axis": ["x", "y", "z"]},
                    attrs={"scenario": "{}", "record_dt_s": 0.01})
    src = tmp_path / "wiggle.nc"
    write_result(ds, src)
    code, err = _cli(["export", str(src), "--format", "crazyflie", "--out", str(tmp_path / "cf"), "--vmax", "9",
                      "--amax", "99", "--tilt-max-deg", "89"], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith("error: --tolerance:")
    assert f"more than the {MAX_PIECES}" in err[0]
    code, _ = _cli(["export", str(src), "--format", "crazyflie", "--out", str(tmp_path / "cf"), "--no-check"], capsys)
    assert code == 0
    dur, _ = load_pieces(tmp_path / "cf" / "cf1.csv")
    assert len(dur) > MAX_PIECES


def test_plan_source_without_a_plan_is_refused(tmp_path, capsys, result_000):
    ds = read_result(result_000).drop_vars(["plan_breaks", "plan_coeffs"])
    src = tmp_path / "noplan.nc"
    write_result(ds, src)
    code, err = _cli(["export", str(src), "--format", "crazyflie", "--out", str(tmp_path / "cf"),
                      "--source", "plan"], capsys)
    assert code == 2 and len(err) == 1 and err[0].startswith("error: --source:")
