"""ROS 2 bag (rosbag2 directory, MCAP storage) of one run, written with ``rosbags``.

Topics (frame ``world``, ENU z-up; ``agent_i`` is the body frame, FLU):

=========================  ====================================  ==========================================
topic                      type                                  content
=========================  ====================================  ==========================================
``/agent_<i>/pose``        ``geometry_msgs/msg/PoseStamped``     position, attitude (quaternion of ``R``)
``/agent_<i>/odom``        ``nav_msgs/msg/Odometry``             pose + twist in the body frame
                                                                 (``R^T v``, body angular velocity)
``/tf``                    ``tf2_msgs/msg/TFMessage``            ``world -> agent_<i>`` for every agent
``/leader/plan``           ``nav_msgs/msg/Path``                 the leader's plan at the record times (the
                                                                 recorded leader path without a plan), once
``/obstacles``             ``visualization_msgs/msg/MarkerArray``  one CYLINDER per obstacle (empty if none), once
``/formation_error``       ``std_msgs/msg/Float64``              ``max_i ||p_i - p_0 - h_i||``, m
=========================  ====================================  ==========================================

Pose, odometry, tf and formation error have one message per recorded sample.  Time stamps
(header and bag) are the simulation time after the fixed epoch :data:`EPOCH_NS`
(2000-01-01T00:00:00Z): a sample at ``t`` s is stamped ``946684800 s + t``.  (Not 0: for tf2 a zero
stamp means "latest".)  ``/leader/plan`` and ``/obstacles`` are offered with transient-local
durability (latched).  Attitudes come from ``rotation`` or the Euler ``attitude``; a result
without them gets the identity and zero angular velocity (noted in the report).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import xarray as xr

from ...errors import ConfigError
from . import _result as R
from ._files import ExportResult, atomic_dir

__all__ = ["EPOCH_NS", "DISTROS", "FRAME", "export_mcap", "stamp_ns"]

EPOCH_NS = 946_684_800 * 1_000_000_000     # 2000-01-01T00:00:00Z in ns since the Unix epoch
FRAME = "world"
DISTROS = ("jazzy", "humble")


def stamp_ns(t: np.ndarray) -> np.ndarray:
    """Bag time stamps (ns) of simulation times ``t`` (s): ``EPOCH_NS + round(t * 1e9)``."""
    return EPOCH_NS + np.round(np.asarray(t, float) * 1e9).astype(np.int64)


def _is_bag(path: Path) -> bool:
    return (path / "metadata.yaml").is_file()


def export_mcap(ds: xr.Dataset, out: str | Path, *, run: int = 0, distro: str = "jazzy") -> ExportResult:
    """Write run ``run`` of ``ds`` as a rosbag2 directory ``out`` with MCAP storage.

    Parameters
    ----------
    ds : xarray.Dataset
        A result.
    out : path
        Bag directory to create (an earlier bag there is replaced; anything else is refused).
    run : int
        Run index.
    distro : {"jazzy", "humble"}
        ROS 2 distribution whose message definitions are used.

    Returns
    -------
    ExportResult
        The bag directory and a summary line.
    """
    from . import require_module
    require_module("rosbags.rosbag2", "rosbags", "--format mcap")
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from scipy.spatial.transform import Rotation

    run = R.check_run(ds, run)
    if distro not in DISTROS:
        raise ConfigError("--ros-distro", f"unknown distribution {distro!r}; choose from {', '.join(DISTROS)}")
    out = Path(out)
    if out.exists() and not (out.is_dir() and _is_bag(out)):
        raise ConfigError("--out", f"{out} exists and is not a rosbag2 directory (choose a new path)")
    ts = get_typestore(Stores.ROS2_JAZZY if distro == "jazzy" else Stores.ROS2_HUMBLE)
    M = ts.types
    Time, Header = M["builtin_interfaces/msg/Time"], M["std_msgs/msg/Header"]
    Point, Quat, Vec3 = M["geometry_msgs/msg/Point"], M["geometry_msgs/msg/Quaternion"], M["geometry_msgs/msg/Vector3"]
    Pose, PoseStamped = M["geometry_msgs/msg/Pose"], M["geometry_msgs/msg/PoseStamped"]
    PoseCov, Twist, TwistCov = (M["geometry_msgs/msg/PoseWithCovariance"], M["geometry_msgs/msg/Twist"],
                                M["geometry_msgs/msg/TwistWithCovariance"])
    Odometry, Transform, TfStamped = (M["nav_msgs/msg/Odometry"], M["geometry_msgs/msg/Transform"],
                                      M["geometry_msgs/msg/TransformStamped"])
    TFMessage, PathMsg, Float64 = M["tf2_msgs/msg/TFMessage"], M["nav_msgs/msg/Path"], M["std_msgs/msg/Float64"]
    Marker, MarkerArray, Color = (M["visualization_msgs/msg/Marker"], M["visualization_msgs/msg/MarkerArray"],
                                  M["std_msgs/msg/ColorRGBA"])
    Duration = M["builtin_interfaces/msg/Duration"]

    t = R.times(ds)
    stamps = stamp_ns(t)
    p = R.positions(ds, run)
    n_t, n_a = p.shape[:2]
    notes = []
    rot = R.rotations(ds, run)
    if rot is None:
        rot = np.broadcast_to(np.eye(3), (n_t, n_a, 3, 3))
        notes.append("no attitude in this result: identity orientations")
    quat = Rotation.from_matrix(rot.reshape(-1, 3, 3)).as_quat().reshape(n_t, n_a, 4)   # x, y, z, w
    vel = R.velocities(ds, run)
    v_body = np.zeros_like(p) if vel is None else np.einsum("taji,taj->tai", rot, vel)   # R^T v
    w_body = R.body_rates(ds, run)
    if vel is None or w_body is None:
        notes.append("velocities or rates missing: zero twist components")
    if w_body is None:
        w_body = np.zeros_like(p)
    err = R.formation_error(ds, run)
    lead = R.leader_plan(ds)
    plan_p = lead(t)[0] if lead is not None else p[:, 0]
    cyl = R.obstacles(ds)
    h_obs = R.obstacle_height(ds)
    zero36 = np.zeros(36)

    def header(k: int, frame: str = FRAME):
        s = int(stamps[k])
        return Header(stamp=Time(sec=s // 1_000_000_000, nanosec=s % 1_000_000_000), frame_id=frame)

    def pose(k: int, i: int):
        x, y, z = (float(c) for c in p[k, i])
        qx, qy, qz, qw = (float(c) for c in quat[k, i])
        return Pose(position=Point(x=x, y=y, z=z), orientation=Quat(x=qx, y=qy, z=qz, w=qw))

    def vec(a) -> object:
        return Vec3(x=float(a[0]), y=float(a[1]), z=float(a[2]))

    latched = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, QosTime(0, 0),
                  QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)

    def write(tmp: Path) -> None:
        with Writer(tmp, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            c_pose = [w.add_connection(f"/agent_{i}/pose", PoseStamped.__msgtype__, typestore=ts) for i in range(n_a)]
            c_odom = [w.add_connection(f"/agent_{i}/odom", Odometry.__msgtype__, typestore=ts) for i in range(n_a)]
            c_tf = w.add_connection("/tf", TFMessage.__msgtype__, typestore=ts)
            c_plan = w.add_connection("/leader/plan", PathMsg.__msgtype__, typestore=ts,
                                      offered_qos_profiles=[latched])
            c_obs = w.add_connection("/obstacles", MarkerArray.__msgtype__, typestore=ts,
                                     offered_qos_profiles=[latched])
            c_err = None if err is None else w.add_connection("/formation_error", Float64.__msgtype__, typestore=ts)
            ser = ts.serialize_cdr
            # once, at the first stamp: the plan and the obstacle map
            path_poses = [PoseStamped(header=header(k), pose=Pose(
                position=Point(x=float(plan_p[k, 0]), y=float(plan_p[k, 1]), z=float(plan_p[k, 2])),
                orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0))) for k in range(n_t)]
            w.write(c_plan, int(stamps[0]), ser(PathMsg(header=header(0), poses=path_poses), PathMsg.__msgtype__))
            markers = []
            for j, (cx, cy, r) in enumerate(cyl):
                m = Marker(header=header(0), ns="obstacles", id=j, type=Marker.CYLINDER, action=Marker.ADD,
                           pose=Pose(position=Point(x=float(cx), y=float(cy), z=h_obs / 2.0),
                                     orientation=Quat(x=0.0, y=0.0, z=0.0, w=1.0)),
                           scale=Vec3(x=2.0 * float(r), y=2.0 * float(r), z=h_obs),
                           color=Color(r=0.45, g=0.45, b=0.45, a=1.0), lifetime=Duration(sec=0, nanosec=0),
                           frame_locked=False, points=[], colors=[], text="", mesh_resource="",
                           mesh_use_embedded_materials=False, **_marker_extras(M, distro))
                markers.append(m)
            w.write(c_obs, int(stamps[0]), ser(MarkerArray(markers=markers), MarkerArray.__msgtype__))
            for k in range(n_t):
                st = int(stamps[k])
                tfs = []
                for i in range(n_a):
                    hd = header(k)
                    ps = pose(k, i)
                    w.write(c_pose[i], st, ser(PoseStamped(header=hd, pose=ps), PoseStamped.__msgtype__))
                    odom = Odometry(header=hd, child_frame_id=f"agent_{i}", pose=PoseCov(pose=ps, covariance=zero36),
                                    twist=TwistCov(twist=Twist(linear=vec(v_body[k, i]), angular=vec(w_body[k, i])),
                                                   covariance=zero36))
                    w.write(c_odom[i], st, ser(odom, Odometry.__msgtype__))
                    tfs.append(TfStamped(header=hd, child_frame_id=f"agent_{i}", transform=Transform(
                        translation=vec(p[k, i]), rotation=ps.orientation)))
                w.write(c_tf, st, ser(TFMessage(transforms=tfs), TFMessage.__msgtype__))
                if c_err is not None:
                    w.write(c_err, st, ser(Float64(data=float(err[k])), Float64.__msgtype__))

    try:
        atomic_dir(out, write, replaceable=_is_bag)
    except FileExistsError:
        raise ConfigError("--out", f"{out} exists and is not a rosbag2 directory (choose a new path)") from None
    n_topics = 2 * n_a + 3 + (err is not None)
    notes.insert(0, f"{n_topics} topics, {n_t} samples per agent from t = {t[0]:g} s to {t[-1]:g} s "
                 f"(stamps: 2000-01-01T00:00:00Z + sim time), ROS 2 {distro}")
    return ExportResult(paths=[out], notes=notes)


def _marker_extras(M, distro: str) -> dict:
    """Fields of ``visualization_msgs/msg/Marker`` that only newer distributions have (Jazzy: texture, mesh file)."""
    if distro == "humble":
        return {}
    return {"texture_resource": "",
            "texture": M["sensor_msgs/msg/CompressedImage"](
                header=M["std_msgs/msg/Header"](stamp=M["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=""),
                format="", data=np.zeros(0, np.uint8)),
            "uv_coordinates": [],
            "mesh_file": M["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, np.uint8))}
