"""ROS 2 bag export, read back with rosbags' own reader and typestore (not our code)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from quadswarm.io.exports import export
from quadswarm.io.results import read_result
from quadswarm.planning.polynomial import PiecewisePolynomial

rosbag2 = pytest.importorskip("rosbags.rosbag2")
typesys = pytest.importorskip("rosbags.typesys")

EPOCH_NS = 946_684_800 * 10**9      # 2000-01-01T00:00:00Z, the documented epoch of the bag's stamps


def read_bag(path):
    ts = typesys.get_typestore(typesys.Stores.ROS2_JAZZY)
    out: dict[str, list] = {}
    types = {}
    with rosbag2.Reader(path) as rd:
        assert rd.connections and all(c.msgtype for c in rd.connections)
        for c in rd.connections:
            types[c.topic] = c.msgtype
        for c, stamp, raw in rd.messages():
            out.setdefault(c.topic, []).append((stamp, ts.deserialize_cdr(raw, c.msgtype)))
    return types, out


def stamp(header) -> int:
    return header.stamp.sec * 10**9 + header.stamp.nanosec


@pytest.mark.parametrize("which", ["result_002", "result_000", "minco_result"])
def test_bag_reproduces_the_result(which, request, tmp_path):
    src = request.getfixturevalue(which)
    out = tmp_path / "bag"
    export(src, "mcap", out)
    assert any(out.glob("*.mcap")) and (out / "metadata.yaml").is_file()
    ds = read_result(src)
    t = ds.time.values
    n_t, n_a = t.size, ds.sizes["agent"]
    p = ds.position.isel(run=0).values
    if "rotation" in ds:
        rot = ds.rotation.isel(run=0).values
    else:   # paper 000: R = Rz(psi) Ry(theta) Rx(phi), built here with scipy's intrinsic Z-Y-X Euler angles
        eta = ds.attitude.isel(run=0).values
        rot = Rotation.from_euler("ZYX", eta[..., ::-1].reshape(-1, 3)).as_matrix().reshape(n_t, n_a, 3, 3)
    types, msgs = read_bag(out)
    want = {**{f"/agent_{i}/pose": "geometry_msgs/msg/PoseStamped" for i in range(n_a)},
            **{f"/agent_{i}/odom": "nav_msgs/msg/Odometry" for i in range(n_a)},
            "/tf": "tf2_msgs/msg/TFMessage", "/leader/plan": "nav_msgs/msg/Path",
            "/obstacles": "visualization_msgs/msg/MarkerArray", "/formation_error": "std_msgs/msg/Float64"}
    assert types == want
    stamps = EPOCH_NS + np.round(t * 1e9).astype(np.int64)
    for topic in [k for k in want if k not in ("/leader/plan", "/obstacles")]:
        assert len(msgs[topic]) == n_t, topic                              # one message per recorded sample
        np.testing.assert_array_equal([s for s, _ in msgs[topic]], stamps)
    vel = ds.velocity.isel(run=0).values
    for i in range(n_a):
        poses = [m for _, m in msgs[f"/agent_{i}/pose"]]
        assert [stamp(m.header) for m in poses] == list(stamps) and poses[0].header.frame_id == "world"
        pos = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for m in poses])
        np.testing.assert_array_equal(pos, p[:, i])                         # float64 in, float64 out
        q = np.array([[m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w]
                      for m in poses])
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)   # unit, to float64 rounding
        # quaternion -> matrix equals the recorded attitude; 1e-9: conversion rounding only (~1e-15)
        np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(), rot[:, i], atol=1e-9)
        odom = [m for _, m in msgs[f"/agent_{i}/odom"]]
        assert odom[0].child_frame_id == f"agent_{i}"
        lin = np.array([[m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z] for m in odom])
        # body-frame linear twist R^T v; 1e-9 m/s: the quaternion round trip perturbs R by ~1e-15
        np.testing.assert_allclose(lin, np.einsum("tji,tj->ti", rot[:, i], vel[:, i]), atol=1e-9)
        if "angular_velocity" in ds:
            ang = np.array([[m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z]
                            for m in odom])
            np.testing.assert_array_equal(ang, ds.angular_velocity.isel(run=0, agent=i).values)
    tf = [m for _, m in msgs["/tf"]]
    assert all(len(m.transforms) == n_a for m in tf)
    tr = np.array([[[x.transform.translation.x, x.transform.translation.y, x.transform.translation.z]
                    for x in m.transforms] for m in tf])
    np.testing.assert_array_equal(tr, p)
    assert [x.child_frame_id for x in tf[0].transforms] == [f"agent_{i}" for i in range(n_a)]
    ref = ds.reference_position.isel(run=0).values
    err = np.linalg.norm(p[:, 1:] - p[:, :1] - (ref[:, 1:] - ref[:, :1]), axis=-1).max(axis=1)
    # the same formula on the same float64 data: 1e-12 m allows for a different order of operations
    np.testing.assert_allclose([m.data for _, m in msgs["/formation_error"]], err, rtol=0, atol=1e-12)
    (s_plan, plan), = msgs["/leader/plan"]
    assert s_plan == stamps[0] and len(plan.poses) == n_t
    lead = PiecewisePolynomial(ds.plan_breaks.values, ds.plan_coeffs.values)(t)[0]
    got = np.array([[x.pose.position.x, x.pose.position.y, x.pose.position.z] for x in plan.poses])
    np.testing.assert_allclose(got, lead, rtol=0, atol=1e-12)      # the same evaluation of the stored plan
    (_, obs), = msgs["/obstacles"]
    cyl = np.asarray(__import__("json").loads(ds.attrs.get("obstacles", "[]")), float).reshape(-1, 3)
    assert len(obs.markers) == len(cyl)
    for m, (x, y, r) in zip(obs.markers, cyl, strict=True):
        assert m.type == 3 and (m.pose.position.x, m.pose.position.y) == (x, y)     # 3 = CYLINDER
        assert m.scale.x == pytest.approx(2 * r) and m.header.frame_id == "world"


def test_existing_bag_is_replaced_and_other_paths_refused(result_002, tmp_path):
    out = tmp_path / "bag"
    export(result_002, "mcap", out)
    first = sorted(p.name for p in out.iterdir())
    export(result_002, "mcap", out)                         # an earlier bag: replaced
    assert sorted(p.name for p in out.iterdir()) == first
    assert [p.name for p in tmp_path.iterdir()] == ["bag"]  # no temporaries left behind
    other = tmp_path / "notes"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    from quadswarm.errors import ConfigError
    with pytest.raises(ConfigError, match="--out"):
        export(result_002, "mcap", other)
    assert (other / "keep.txt").read_text() == "x"


def test_humble_definitions(result_002, tmp_path):
    export(result_002, "mcap", tmp_path / "bag", distro="humble")
    ts = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
    with rosbag2.Reader(tmp_path / "bag") as rd:
        (c,) = [c for c in rd.connections if c.topic == "/obstacles"]
        for conn, _, raw in rd.messages(connections=[c]):
            assert ts.deserialize_cdr(raw, conn.msgtype).markers == []     # paper-002-open has no obstacles
