"""Paper-002 figures drawn from a result: files, panel structure, plotted data, NaN handling.

One module fixture runs the real simulator (``paper-002-open``, both gain presets) on a 1 s
horizon; no file outside ``tmp_path`` is read or written.
"""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from matplotlib.figure import Figure

from quadswarm.analysis.metrics import formation_error
from quadswarm.viz import flight as P

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def ds():
    from quadswarm.scenarios import build_run_set
    from quadswarm.scenarios.loader import load_scenario, with_overrides
    from quadswarm.sim.runner import simulate

    s = with_overrides(load_scenario("paper-002-open"), {"simulation.duration": 1.0})
    return simulate(build_run_set(s))


@pytest.fixture(scope="module")
def presets(ds):
    return [str(v) for v in ds.preset.values]


def _with_nans(ds, from_time: float = 0.5):
    """Run 1 diverged at ``from_time`` (every float state NaN afterwards, status 1)."""
    bad = ds.copy(deep=True)
    late = bad.time.values >= from_time
    for v in bad.data_vars.values():
        if "time" in v.dims and "run" in v.dims and v.dtype.kind == "f":
            a = v.values
            ax_t, ax_r = v.dims.index("time"), v.dims.index("run")
            idx = [slice(None)] * a.ndim
            idx[ax_t] = late
            idx[ax_r] = 1
            a[tuple(idx)] = np.nan
    bad["status"].values[1] = 1
    if "status_time" in bad:
        bad["status_time"].values[1] = from_time
    return bad


def _lines_by_gid(fig: Figure, prefix: str):
    return [ln for ax in fig.axes for ln in ax.get_lines() if (ln.get_gid() or "").startswith(prefix)]


def test_fixture_shape(ds, presets):
    assert ds.sizes["agent"] == 4 and ds.sizes["run"] == 2
    assert presets == ["paper", "hummingbird"]


def test_save_writes_nonempty_pngs_with_preset_names(ds, presets, tmp_path):
    paths = P.save_flight_figures(ds, tmp_path / "figs", prefix="open_", dpi=50)
    names = {p.name for p in paths}
    expected = {f"open_{base}_{pr}.png" for base in ("fig3_errors", "fig_rotors", "fig_paths_xy")
                for pr in presets}
    expected |= {"open_fig_formation_error.png", "open_fig_min_distance.png", "open_fig_attitude_error.png"}
    assert names == expected
    for p in paths:
        assert p.parent == tmp_path / "figs"
        data = p.read_bytes()
        assert len(data) > 1000 and data[:8] == PNG_MAGIC


def test_save_accepts_future_kwargs_and_obstacle_attrs(ds, tmp_path):
    d = ds.copy()
    d.attrs["obstacles"] = json.dumps([[0.0, 0.0, 1.0]])
    with pytest.warns(UserWarning, match="ignoring"):
        paths = P.save_flight_figures(d, tmp_path, dpi=40, runs=["hummingbird"], obstacle_style="x")
    assert "fig3_errors_hummingbird.png" in {p.name for p in paths}
    assert "fig3_errors_paper.png" not in {p.name for p in paths}


def test_fig3_structure_and_data(ds):
    fig = P.fig3_errors(ds, 0)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 6  # 3 axes x (e_p, e_v)
    # axes are in row-major order: (x, e_p), (x, e_v), (y, e_p), ...
    ep = ds.position_error_local.values[:, 0]
    ev = ds.velocity_error_local.values[:, 0]
    for c in range(3):
        for col, ref in enumerate((ep, ev)):
            ax = fig.axes[2 * c + col]
            lines = [ln for ln in ax.get_lines() if ln.get_label().startswith("follower")]
            assert [ln.get_label() for ln in lines] == ["follower 1", "follower 2", "follower 3"]
            assert [ln.get_color() for ln in lines] == list(P.PAPER002_FOLLOWER_COLORS[:3])
            for k, ln in enumerate(lines, start=1):
                np.testing.assert_array_equal(ln.get_ydata(), ref[:, k, c])
    # by preset label too
    assert len(P.fig3_errors(ds, "hummingbird").axes) == 6


def test_paper_colours():
    assert P.agent_color_002(0) == P.PAPER002_LEADER_COLOR
    assert [P.agent_color_002(i) for i in (1, 2, 3)] == ["#e6b400", "#8e44ad", "#2ca02c"]


def test_formation_error_line_equals_metric(ds, presets):
    fig = P.fig_formation_error(ds)
    fe = formation_error(ds.position, ds.reference_position)
    lines = _lines_by_gid(fig, "formation_error:")
    assert [ln.get_gid() for ln in lines] == [f"formation_error:{p}" for p in presets]
    for r, ln in enumerate(lines):
        np.testing.assert_array_equal(ln.get_xdata(), ds.time.values)
        np.testing.assert_array_equal(ln.get_ydata(), fe[:, r])
    (thr,) = _lines_by_gid(fig, "threshold")
    assert np.all(np.asarray(thr.get_ydata()) == 0.05)
    assert fig.axes[0].get_yscale() == "log"


def test_min_distance_line(ds):
    fig = P.fig_min_distance(ds)
    p = ds.position.values
    n = p.shape[2]
    ref = np.min([np.linalg.norm(p[:, :, i] - p[:, :, j], axis=-1) for i in range(n) for j in range(i + 1, n)],
                 axis=0)
    lines = _lines_by_gid(fig, "min_distance:")
    assert len(lines) == 2
    for r, ln in enumerate(lines):
        np.testing.assert_allclose(ln.get_ydata(), ref[:, r])
    (two_r,) = _lines_by_gid(fig, "two_radii")
    assert np.allclose(two_r.get_ydata(), 0.5)


def test_rotor_limits_at_scenario_values(ds):
    veh = json.loads(ds.attrs["scenario"])["actuation"]
    fig = P.fig_rotors(ds, 0)
    agent_axes = [ax for ax in fig.axes if ax.get_lines()]
    assert len(agent_axes) == ds.sizes["agent"]
    for ax in agent_axes:
        lo = [ln for ln in ax.get_lines() if ln.get_gid() == "rpm_min"]
        hi = [ln for ln in ax.get_lines() if ln.get_gid() == "rpm_max"]
        assert len(lo) == 1 and len(hi) == 1
        assert np.allclose(lo[0].get_ydata(), veh["rpm_min"])
        assert np.allclose(hi[0].get_ydata(), veh["rpm_max"])
    # the rotor speeds and the faint raw commands of follower 1 are drawn
    ax1 = agent_axes[1]
    ys = [np.asarray(ln.get_ydata()) for ln in ax1.get_lines() if ln.get_gid() is None]
    w = ds.rotor_speed.values[:, 0, 1]
    u = ds.rotor_command_raw.values[:, 0, 1]
    for q in range(4):
        assert any(y.shape == w[:, q].shape and np.array_equal(y, w[:, q]) for y in ys)
        assert any(y.shape == u[:, q].shape and np.array_equal(y, u[:, q]) for y in ys)


def test_attitude_error_and_paths(ds):
    fig = P.fig_attitude_error(ds)
    assert len([ax for ax in fig.axes if ax.get_lines()]) == 2
    for r, ax in enumerate(fig.axes[:2]):
        assert ax.get_yscale() == "log"
        np.testing.assert_array_equal(ax.get_lines()[1].get_ydata(), ds.attitude_error_psi.values[:, r, 1])
    fig = P.fig_paths_xy(ds, 1)
    ax = fig.axes[0]
    labels = [ln.get_label() for ln in ax.get_lines()]
    for lab in ("leader (agent 0)", "follower 1", "follower 2", "follower 3"):
        assert lab in labels
    assert any("reference" in lab for lab in labels)
    (lead,) = [ln for ln in ax.get_lines() if ln.get_label() == "leader (agent 0)"]
    np.testing.assert_array_equal(lead.get_xdata(), ds.position.values[:, 1, 0, 0])


def test_nans_do_not_raise(ds, tmp_path):
    bad = _with_nans(ds)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numerical warnings from NaN are fine, exceptions are not
        paths = P.save_flight_figures(bad, tmp_path, dpi=40)
    assert len(paths) == 9 and all(p.stat().st_size > 0 for p in paths)
    fig = P.fig_formation_error(bad)
    y = np.asarray(_lines_by_gid(fig, "formation_error:hummingbird")[0].get_ydata())
    assert np.isnan(y[bad.time.values >= 0.5]).all() and np.isfinite(y[bad.time.values < 0.5]).all()
    assert "diverged" in fig.axes[0].get_legend().get_texts()[1].get_text()


def test_fully_nan_dataset_does_not_raise(ds, tmp_path):
    bad = _with_nans(_with_nans(ds, from_time=-1.0).isel(run=[1, 0]), from_time=-1.0)  # both runs all NaN
    assert np.isnan(bad.position.values).all()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        paths = P.save_flight_figures(bad, tmp_path, dpi=30)
    assert all(p.stat().st_size > 0 for p in paths)


def test_run_selection_errors(ds):
    with pytest.raises(KeyError):
        P.fig3_errors(ds, "nope")
    with pytest.raises(IndexError):
        P.fig_rotors(ds, 5)


def test_forest_figures_draw_obstacles_corridor_and_clearance(tmp_path):
    """Fig. 2 with the map: obstacles and corridor patches come from the result's attributes."""
    import json as _json

    from quadswarm.scenarios import build_run_set
    from quadswarm.scenarios.batching import restrict
    from quadswarm.scenarios.loader import load_scenario, with_overrides
    from quadswarm.sim.runner import simulate
    from quadswarm.viz.flight import fig_clearance, fig_paths_xy, save_flight_figures

    s = restrict(with_overrides(load_scenario("paper-002-forest"),
                                {"simulation.duration": 1.0, "simulation.extend_to_plan_s": None, "obstacles.count": 20,
                                 "leader.corridor.resolution": 0.25}), preset=["hummingbird"])
    ds = simulate(build_run_set(s))
    n_obs = len(_json.loads(ds.attrs["obstacles"]))
    n_poly = len(_json.loads(ds.attrs["corridor_polytopes"]))
    fig = fig_paths_xy(ds, 0)
    ax = fig.axes[0]
    circles = [p for p in ax.patches if type(p).__name__ == "Circle"]
    polys = [p for p in ax.patches if type(p).__name__ == "Polygon"]
    assert len(circles) == 2 * n_obs and len(polys) == n_poly
    fc = fig_clearance(ds)
    assert len(fc.axes[0].get_lines()) >= 2
    files = save_flight_figures(ds, tmp_path)
    assert (tmp_path / "fig_clearance.png") in files
