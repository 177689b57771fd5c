"""The batch result of several groups: the runner's one-copy concatenation against xarray's ``concat`` + ``sortby``.

``quadswarm.sim.runner._concat`` writes each group's channels into their batch-order places (blocks of
consecutive runs) when the groups share their channels and times; xarray's own concatenation is the oracle.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from quadswarm import pipeline
from quadswarm.scenarios.batching import with_draws
from quadswarm.scenarios.loader import with_overrides
from quadswarm.sim.runner import _concat, _concat_same_layout, _simulate_group, _with_every_channel


def _parts(name: str, over: dict, draws: int | None = None) -> list[xr.Dataset]:
    s = with_overrides(pipeline.load(name), over)
    if draws is not None:
        s = with_draws(s, draws)
    return [_simulate_group(g, progress=False, chunks=1) for g in pipeline.build(s).groups]


def _oracle(parts: list[xr.Dataset]) -> xr.Dataset:
    return xr.concat(parts, dim="run", join="outer").sortby("run")


def test_groups_of_one_layout_concatenate_as_xarray_does():
    # paper 000's Table-2 batch, 0.1 s: three groups (one per preset's step), the repro group holding the
    # deterministic runs 0-11 and the draws after the other presets' runs (two blocks), float32 channels
    parts = _parts("paper-000-comparison", {"simulation.duration": 0.1}, draws=2)
    assert len(parts) >= 3
    runs = [p["run"].values for p in parts]
    assert any(np.any(np.diff(r) != 1) for r in runs)       # a group whose runs are not one block of the batch
    fast = _concat_same_layout(parts)
    assert fast is not None
    oracle = _oracle(parts)
    xr.testing.assert_identical(fast, oracle)
    for k in oracle.variables:
        assert fast[k].dtype == oracle[k].dtype, k
    assert (fast.position.values.view(np.uint32) == oracle.position.values.view(np.uint32)).all()


def test_groups_of_different_channels_concatenate_as_xarray_does():
    # the methods batch: the consensus groups record the virtual states and have coordination parameters, the
    # distributed-law group has neither: NaN-filled there, float32 channels promoted to float64 as xarray does
    parts = _parts("methods-on-rigid-body", {"simulation.duration": 0.05, "simulation.record_dtype": "float32"})
    assert len({tuple(p.data_vars) for p in parts}) > 1
    assert _concat_same_layout(parts) is None                # the groups alone do not share their channels
    filled = _with_every_channel(parts)
    ds = _concat(parts)
    oracle = _oracle(filled)
    xr.testing.assert_identical(ds, oracle)
    for k in oracle.variables:
        assert ds[k].dtype == oracle[k].dtype, k
    assert ds["virtual_position"].dtype == np.float64 and parts[0]["virtual_position"].dtype == np.float32
    for p in parts:
        sel = ds.sel(run=p["run"].values)
        for k in p.data_vars:
            np.testing.assert_array_equal(sel[k].values, p[k].values)
        for k in set(ds.data_vars) - set(p.data_vars):
            if "run" in ds[k].dims and np.issubdtype(ds[k].dtype, np.floating):
                assert np.isnan(sel[k].values).all(), k          # a channel the group does not have


def test_groups_of_different_horizons_are_not_concatenated_in_place():
    parts = _parts("paper-000-comparison", {"simulation.duration": 0.1}, draws=0)
    short = parts[1].isel(time=slice(0, 5))
    assert _concat_same_layout([parts[0], short]) is None
    ds = _concat([parts[0], short])
    assert ds.sizes["time"] == parts[0].sizes["time"]
    assert np.isnan(ds.position.sel(run=short["run"].values).values[5:]).all()
