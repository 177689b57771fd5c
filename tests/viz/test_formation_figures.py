"""Paper-000 figures drawn from results: files, panel structure, plotted data, NaN and inf.

Most tests use a small synthetic result built here with numpy (same layout as
:func:`quadswarm.sim.runner.simulate`); one module fixture runs the real simulator on a
0.5 s horizon to check the figures accept a genuine result. No file outside ``tmp_path``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from quadswarm.viz import formation as P

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
PAIRS = [(1, 2), (2, 3), (3, 4), (4, 1)]
OFFSETS = np.array([[0, 0, 0], [0.5, 0.5, 0], [-0.5, 0.5, 0], [-0.5, -0.5, 0], [0.5, -0.5, 0]], float)
RANGE_SCALE = {"(0,2)": 1.0, "(3,5)": 4.0, "(5,10)": 7.5, "(10,20)": 15.0}


def synthetic(protocols=("fixed-time", "finite-time", "linear"), presets=("repro",), draws=(-1, 0, 1),
              duration=6.0, dt=0.05, full=True) -> xr.Dataset:
    """A result with followers converging exponentially onto the leader + offsets.

    ``linear`` keeps a constant 0.3 m error on follower 1, so it never converges (T_c = inf).
    """
    t = np.arange(0.0, duration + dt / 2, dt)
    labels = [(p, s, r, d) for s in presets for p in protocols for r in RANGE_SCALE for d in draws
              if d == -1 or s == "repro"]
    nr = len(labels)
    p0 = np.stack([0.5 * t, 0.5 * t, 0.05 * t], -1)  # (T, 3)
    v0 = np.broadcast_to([0.5, 0.5, 0.05], p0.shape)
    pos = np.empty((t.size, nr, 5, 3))
    rng = np.random.default_rng(1)
    for r, (proto, _, rg, d) in enumerate(labels):
        e0 = rng.uniform(-1, 1, (5, 3)) * RANGE_SCALE[rg]
        e0[:, 2] = 0.0
        e0[0] = 0.0
        k = {"fixed-time": 4.0, "finite-time": 1.5}.get(proto, 2.0) * (1.0 + 0.05 * max(d, 0))
        pos[:, r] = p0[:, None] + OFFSETS[None] + e0[None] * np.exp(-k * t)[:, None, None]
        if proto == "linear":
            pos[:, r, 1, 0] += 0.3
    data = {"position": (("time", "run", "agent", "axis"), pos),
            "reference_position": (("time", "run", "agent", "axis"), p0[:, None, None] + OFFSETS[None, None]
                                   + np.zeros((1, nr, 1, 1))),
            "status": (("run",), np.zeros(nr, np.int64)),
            "status_time": (("run",), np.full(nr, np.nan)),
            "status_agent": (("run",), np.full(nr, -1, np.int64)),
            "formation_offset": (("run", "agent", "axis"), np.broadcast_to(OFFSETS, (nr, 5, 3)).copy())}
    vel = np.gradient(pos, t, axis=0)
    data["velocity"] = (("time", "run", "agent", "axis"), vel)
    data["virtual_velocity"] = (("time", "run", "agent", "axis"), vel * 0.9)
    if full:
        data["leader_velocity"] = (("time", "run", "agent", "axis"),
                                   np.broadcast_to(v0[:, None, None], pos.shape).copy())
        att = np.zeros_like(pos)
        att[..., 0] = 0.3 * np.sin(3 * t)[:, None, None]
        att[..., 1] = -0.2 * np.sin(2 * t)[:, None, None]
        data["attitude"] = (("time", "run", "agent", "axis"), att)
    coords = {"time": t, "run": np.arange(nr), "agent": np.arange(5), "axis": ["x", "y", "z"],
              "protocol": ("run", np.array([lab[0] for lab in labels])),
              "preset": ("run", np.array([lab[1] for lab in labels])),
              "range": ("run", np.array([lab[2] for lab in labels])),
              "draw": ("run", np.array([lab[3] for lab in labels], np.int64))}
    ds = xr.Dataset(data, coords=coords)
    ds.attrs["scenario"] = json.dumps({"name": "synthetic", "formation": {
        "offsets": OFFSETS[1:].tolist(), "adjacent_pairs": [list(p) for p in PAIRS],
        "adjacent_distance": 1.0}})
    ds.attrs["status_codes"] = json.dumps({"0": "ok", "1": "diverged: non-finite state"})
    return ds


def feasibility_like() -> xr.Dataset:
    ds = synthetic(protocols=("fixed-time",), draws=(-1,)).isel(run=[0])
    return ds.assign_coords(range=("run", np.array([""])))


def numpy_distances(ds: xr.Dataset, r: int) -> np.ndarray:
    p = np.asarray(ds.position.values, float)[:, r]
    return np.stack([np.linalg.norm(p[:, i] - p[:, j], axis=-1) for i, j in PAIRS], -1)


def is_png(path, min_size: int = 1000) -> bool:
    return path.is_file() and path.stat().st_size > min_size and path.read_bytes()[:8] == PNG_MAGIC


def span_y(patch) -> tuple[float, float]:
    if isinstance(patch, Rectangle):
        return patch.get_y(), patch.get_y() + patch.get_height()
    y = patch.get_xy()[:, 1]
    return float(y.min()), float(y.max())


def texts(fig: Figure) -> list[str]:
    out = [t.get_text() for t in fig.findobj(lambda a: hasattr(a, "get_text"))]
    return [s for s in out if s]


# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("panel, n_axes", [("a", 1), ("b", 1), ("c", 3), ("d", 3), ("e", 3), ("f", 3)])
def test_fig3_panels_have_the_expected_axes(panel, n_axes):
    fig = P.fig3_panel(feasibility_like(), panel)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == n_axes
    if panel == "a":
        assert fig.axes[0].name == "3d"


def test_fig3_on_one_page_has_all_fourteen_axes():
    fig = P.fig3(feasibility_like())
    assert len(fig.axes) == 1 + 1 + 4 * 3


def test_fig3b_lines_are_the_adjacent_distances():
    ds = feasibility_like()
    ax = P.fig3_panel(ds, "b").axes[0]
    ref = numpy_distances(ds, 0)
    for k in range(len(PAIRS)):
        np.testing.assert_allclose(ax.get_lines()[k].get_ydata(), ref[:, k], rtol=1e-12)
        np.testing.assert_allclose(ax.get_lines()[k].get_xdata(), ds.time.values)
    # d* is the dashed line after the pairs
    dstar = ax.get_lines()[len(PAIRS)]
    assert dstar.get_linestyle() == "--" and np.allclose(dstar.get_ydata(), 1.0)


def test_fig3f_is_in_degrees():
    ds = feasibility_like()
    axs = P.fig3_panel(ds, "f").axes
    np.testing.assert_allclose(axs[0].get_lines()[0].get_ydata(),
                               np.degrees(ds.attitude.values[:, 0, 1, 0]), rtol=1e-12)


def test_fig3_panel_of_a_missing_channel_says_so():
    ds = feasibility_like().drop_vars("attitude")
    fig = P.fig3_panel(ds, "f")
    assert any("not recorded" in s for s in texts(fig))


def test_adjacent_by_range_plots_the_deterministic_run_of_each_range():
    ds = synthetic()
    fig = P.fig_adjacent_by_range(ds, "finite-time")
    axs = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axs) == 4
    # the paper's Fig. 4 is the finite-time law (34)
    assert "finite-time" in fig.get_suptitle() and fig.get_suptitle().startswith("Fig. 4:")
    for ax, rng in zip(axs, P.RANGES, strict=True):
        assert rng in ax.get_title()
        (r,) = P.select_runs(ds, protocol="finite-time", preset="repro", range=rng, draw=-1)
        ref = numpy_distances(ds, int(r))
        for k in range(len(PAIRS)):
            np.testing.assert_allclose(ax.get_lines()[k].get_ydata(), ref[:, k], rtol=1e-12)
        # band d* +- 0.05 m
        assert any(np.allclose(span_y(p), (0.95, 1.05)) for p in ax.patches)


def test_adjacent_by_range_marks_the_settling_time():
    ds = synthetic()
    fig = P.fig_adjacent_by_range(ds, "fixed-time")
    assert sum("T_c" in s for s in texts(fig)) == 4
    fig = P.fig_adjacent_by_range(ds, "linear")
    assert sum("not converged" in s for s in texts(fig)) == 4


def test_paper_figure_numbers_fixed_time_is_fig5_finite_time_is_fig4():
    """Paper 000: Fig. 4 is the finite-time law (34), Fig. 5 the proposed fixed-time law (8)."""
    ds = synthetic()
    assert P.fig_adjacent_by_range(ds, "fixed-time").get_suptitle().startswith("Fig. 5:")
    assert P.fig_adjacent_by_range(ds, "finite-time").get_suptitle().startswith("Fig. 4:")
    assert not P.fig_adjacent_by_range(ds, "linear").get_suptitle().startswith("Fig.")


def test_fig6_panel_a_is_finite_time_and_panel_b_the_proposed_law():
    """Paper 000 Fig. 6: (a) the finite-time law (34), (b) the proposed fixed-time law."""
    fig = P.fig6(synthetic())
    a, b = fig.axes
    assert a.get_title().startswith("(a) ") and "(34)" in a.get_title()
    assert b.get_title().startswith("(b) ") and "proposed" in b.get_title()
    # the panels show those runs: panel (a)'s first line is follower 1 of the finite-time run
    for ax, proto in ((a, "finite-time"), (b, "fixed-time")):
        (r,) = P.select_runs(synthetic(), protocol=proto, preset="repro", range="(10,20)", draw=-1)
        x = synthetic().position.values[:, int(r), 1, 0]
        assert any(np.array_equal(np.asarray(ln.get_data_3d()[0]), x) for ln in ax.get_lines())


def test_fig6_two_3d_panels_with_shared_limits():
    fig = P.fig6(synthetic())
    assert len(fig.axes) == 2 and all(ax.name == "3d" for ax in fig.axes)
    a, b = fig.axes
    assert a.get_xlim() == b.get_xlim() and a.get_ylim() == b.get_ylim() and a.get_zlim() == b.get_zlim()


def test_nan_after_divergence_does_not_raise(tmp_path):
    ds = synthetic(presets=("repro", "paper-literal"))
    pos = ds.position.values.copy()
    (r,) = P.select_runs(ds, protocol="fixed-time", preset="repro", range="(10,20)", draw=-1)
    pos[20:, r] = np.nan
    pos[25, r, 2, 1] = np.inf
    status = ds.status.values.copy()
    status[r] = 1
    st = ds.status_time.values.copy()
    st[r] = float(ds.time.values[20])
    ds = ds.assign(position=(ds.position.dims, pos), status=("run", status), status_time=("run", st))
    feas = feasibility_like()
    fp = feas.position.values.copy()
    fp[30:, 0, 3] = np.nan
    feas = feas.assign(position=(feas.position.dims, fp))
    # rendering (not only building) must cope with the gaps
    figs = [P.fig3_panel(feas, "a"), P.fig3_panel(feas, "b"), P.fig3_panel(feas, "e"),
            P.fig_adjacent_by_range(ds, "fixed-time"), P.fig6(ds), P.fig_monte_carlo(ds)]
    for k, fig in enumerate(figs):
        fig.savefig(tmp_path / f"{k}.png", dpi=30)
        assert is_png(tmp_path / f"{k}.png", min_size=100)
    assert any("diverged" in ax.get_title() for ax in figs[3].axes)
    # the diverged run counts as not converged in the Monte-Carlo-free table as well
    rows = P.convergence_table(ds)
    bad = [x for x in rows
           if x["protocol"] == "fixed-time" and x["preset"] == "repro" and x["range"] == "(10,20)"]
    assert math.isinf(bad[0]["convergence_time_s"])


def test_convergence_summary_draws_inf_at_the_horizon():
    def row(rng, proto, t, paper):
        return {"range": rng, "protocol": proto, "preset": "repro", "convergence_time_s": t, "paper_s": paper}

    table = [row("(0,2)", "fixed-time", 1.2, 2.53), row("(0,2)", "finite-time", 3.0, None),
             row("(10,20)", "fixed-time", 3.6, 2.79), row("(10,20)", "finite-time", math.inf, math.inf)]
    fig = P.fig_convergence_summary(table, horizon_s=15.0)
    ax = fig.axes[0]
    heights = sorted(round(p.get_height(), 9) for p in ax.patches if isinstance(p, Rectangle))
    assert heights == [1.2, 3.0, 3.6, 15.0]
    hatched = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_hatch()]
    assert len(hatched) == 1 and hatched[0].get_height() == 15.0
    assert any(s == ">15" for s in texts(fig))
    assert any("paper >15" in s for s in texts(fig))


def test_monte_carlo_shows_non_converged_draws():
    ds = synthetic(draws=(-1, 0, 1, 2))
    fig = P.fig_monte_carlo(ds)
    ax = fig.axes[0]
    # linear never converges in this data: 3 of 3 draws in each of the 4 ranges
    assert sum("3/3" in s for s in texts(fig)) == 4
    xs = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
    assert sum(len(ln.get_ydata()) for ln in xs) == 12
    assert all(np.all(ln.get_ydata() == ds.time.values[-1]) for ln in xs)


def test_monte_carlo_without_draws_is_an_empty_note():
    fig = P.fig_monte_carlo(synthetic(draws=(-1,)))
    assert any("no Monte-Carlo" in s for s in texts(fig))


def test_save_with_no_dataset_writes_nothing(tmp_path):
    assert P.save_formation_figures(None, None, tmp_path) == []


def test_save_synthetic_file_names(tmp_path, monkeypatch):
    # names only: rendering every PNG is covered (once) by test_save_from_a_simulated_result
    def fake_save(fig, path, dpi=120):
        assert isinstance(fig, Figure) and dpi == 120
        path.write_bytes(PNG_MAGIC + bytes(2000))
        return path

    monkeypatch.setattr(P, "save_figure", fake_save)
    cmp_ = synthetic(presets=("repro", "paper-literal"))
    paths = P.save_formation_figures(feasibility_like(), cmp_, tmp_path)
    names = {p.name for p in paths}
    assert {f"fig3{c}.png" for c in "abcdef"} <= names
    assert {"fig5_fixed-time.png", "fig4_finite-time.png", "fig_adjacent_linear.png", "fig6.png",
            "fig5_fixed-time_paper-literal.png", "fig4_finite-time_paper-literal.png",
            "fig_adjacent_linear_paper-literal.png", "fig6_paper-literal.png", "convergence_times.png",
            "monte_carlo_convergence.png"} == names - {f"fig3{c}.png" for c in "abcdef"}
    assert len(paths) == len(names)


# --------------------------------------------------------------------------------------
# a genuine (very short) simulation


@pytest.fixture(scope="module")
def simulated():
    from quadswarm.scenarios import build_run_set as build_runs
    from quadswarm.scenarios.batching import restrict, with_draws
    from quadswarm.scenarios.loader import load_scenario, parse_scenario
    from quadswarm.sim.runner import simulate

    c = restrict(with_draws(load_scenario("paper-000-comparison"), 2), preset=["repro"]).model_dump()
    c["simulation"]["duration"] = 0.5
    f = load_scenario("paper-000-feasibility").model_dump()
    f["simulation"]["duration"] = 0.5
    f["simulation"]["record_dtype"] = "float32"  # same kernel signature as the comparison: one compile
    return simulate(build_runs(parse_scenario(f))), simulate(build_runs(parse_scenario(c)))


def test_save_from_a_simulated_result(simulated, tmp_path):
    feas, cmp_ = simulated
    paths = P.save_formation_figures(feas, cmp_, tmp_path, dpi=40)
    names = {p.name for p in paths}
    assert {f"fig3{c}.png" for c in "abcdef"} | {
        "fig5_fixed-time.png", "fig4_finite-time.png", "fig_adjacent_linear.png", "fig6.png",
        "convergence_times.png", "monte_carlo_convergence.png"} == names
    assert all(is_png(p) for p in paths)
    assert all(p.parent == tmp_path for p in paths)


def test_simulated_adjacent_lines_match_numpy(simulated):
    feas, cmp_ = simulated
    ax = P.fig3_panel(feas, "b").axes[0]
    ref = numpy_distances(feas, 0)
    for k in range(len(PAIRS)):
        np.testing.assert_allclose(ax.get_lines()[k].get_ydata(), ref[:, k], rtol=1e-6)
    fig = P.fig_adjacent_by_range(cmp_, "fixed-time")
    (r,) = P.select_runs(cmp_, protocol="fixed-time", preset="repro", range="(5,10)", draw=-1)
    ax = fig.axes[2]
    ref = numpy_distances(cmp_, int(r))
    for k in range(len(PAIRS)):
        np.testing.assert_allclose(ax.get_lines()[k].get_ydata(), ref[:, k], rtol=1e-6)


def test_readme_figure_caption_and_file_name_agree_with_the_paper_numbering():
    """README's image: the caption's figure number, the file name and the protocol agree."""
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    imgs = re.findall(r"!\[Fig\. (\d+): ([^\]]*)\]\((docs/img/fig(\d+)_([a-z-]+)\.png)\)",
                      (root / "README.md").read_text())
    assert imgs, "README has no paper-figure image"
    for no, caption, path, file_no, proto in imgs:
        assert (root / path).is_file(), path
        assert no == file_no and P._ADJ_FIGNO[proto] == int(no)
        assert proto in caption
