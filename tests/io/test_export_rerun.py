"""Rerun export, read back with rerun's own RRD reader (``rerun.chunk.RrdReader``)."""

from __future__ import annotations

import numpy as np
import pytest

from quadswarm.io.exports import export
from quadswarm.io.results import read_result

chunk = pytest.importorskip("rerun.chunk")


def read_rrd(path):
    """Per entity: rows, the ``sim_time`` values (s) and the concatenated translations, from every chunk."""
    reader = chunk.RrdReader(path)
    (store,) = [s for s in reader.recordings()]
    ents: dict[str, dict] = {}
    for ch in reader.stream():
        rb = ch.to_record_batch()
        e = ents.setdefault(ch.entity_path, {"rows": 0, "time": [], "translation": [], "static": True})
        e["rows"] += ch.num_rows
        if "sim_time" in rb.schema.names:
            e["static"] = False
            e["time"].append(rb.column("sim_time").to_numpy().astype("timedelta64[ns]").astype(np.int64) / 1e9)
            if "Transform3D:translation" in rb.schema.names:
                col = rb.column("Transform3D:translation").to_pylist()
                e["translation"].append(np.array([c[0] for c in col], float))
    return store, ents


@pytest.mark.parametrize("which", ["result_002", "result_000", "minco_result"])
def test_recording_has_the_entities_and_the_time_range(which, request, tmp_path):
    src = request.getfixturevalue(which)
    res = export(src, "rerun", tmp_path / "run.rrd")
    assert res.paths == [tmp_path / "run.rrd"]
    ds = read_result(src)
    t = ds.time.values
    n_a = ds.sizes["agent"]
    store, ents = read_rrd(tmp_path / "run.rrd")
    assert store.kind == "recording" and store.application_id == "quadswarm"
    want = {f"/world/agent_{i}" for i in range(n_a)} | {f"/world/agent_{i}/body" for i in range(n_a)} | {
        "/world/trails", "/world/graph", "/world/leader_plan", "/plots/formation_error"}
    if "thrust" in ds:
        want |= {f"/plots/thrust/agent_{i}" for i in range(n_a)}
    if "rotor_speed" in ds:
        want |= {f"/plots/rotor_speed/agent_{i}" for i in range(n_a)}
    if which == "result_000":   # formation.adjacent_pairs of paper-000-feasibility
        want |= {"/plots/adjacent_distance/1-2", "/plots/adjacent_distance/4-1"}
    if which == "minco_result":  # three cylinders and a one-polytope corridor
        want |= {"/world/obstacles", "/world/corridor/path", "/world/corridor/0"}
    missing = want - set(ents)
    assert not missing, missing
    if which != "minco_result":
        assert "/world/obstacles" not in ents          # paper-002-open / paper-000 have no obstacles
    p = ds.position.isel(run=0).values
    for name, e in ents.items():
        if e["static"]:
            continue
        tt = np.concatenate(e["time"])
        # the same timeline as the result: first and last recorded times, every sample once
        assert tt.min() == pytest.approx(t[0], abs=1e-9) and tt.max() == pytest.approx(t[-1], abs=1e-9), name
        assert np.unique(tt).size == t.size, name
    for i in range(n_a):
        e = ents[f"/world/agent_{i}"]
        got = np.concatenate(e["translation"])
        order = np.argsort(np.concatenate(e["time"]), kind="stable")
        # rerun stores translations as float32: 1e-5 m covers its rounding at |p| <= 20 m
        np.testing.assert_allclose(got[order], p[:, i], rtol=0, atol=1e-5)
