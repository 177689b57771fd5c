"""Scenario files of quadswarm 0.1 (``paper: "000"`` / ``paper: "002"``) in the stage schema.

quadswarm 0.1 had one schema per paper.  :func:`translate` maps such a mapping onto the stage
sections of :mod:`quadswarm.scenarios.schema` (the same runs, labels and numbers):

* paper 000: ``tracking`` -> ``position_law`` (pid) + ``attitude_law`` (euler-pid);
  ``coordination.{fixed_time, finite_time, linear}`` -> one ``coordination`` block;
  ``comparison`` -> ``initial.range`` + two ``batch`` blocks (the deterministic sets, the
  Monte-Carlo draws), axes ``preset``, ``protocol``, ``range``;
* paper 002: the rotor fields of ``vehicle`` -> ``actuation``; ``controller`` -> the
  ``distributed-formation`` and ``se3`` laws and a ``preset`` batch axis; the leader's row of
  ``initial.positions`` -> ``initial.leader_position``; ``leader_mode: ideal`` -> ``leader.mode:
  prescribed``.

Unknown or malformed content is passed through so the schema reports it with its field.
"""

from __future__ import annotations

import copy
from typing import Any

__all__ = ["translate"]

_TRACK_POS = ("kp", "ki", "kd", "feedforward", "tilt_max_deg", "tilt_limit_enabled", "uz_min_g",
              "thrust_floor_enabled", "integrator_clamp", "integrator_clamp_enabled")


def _d(x: Any) -> dict:
    return dict(x) if isinstance(x, dict) else {}


def _protocol_block(coord: dict, protocol: str) -> dict:
    key = {"fixed-time": "fixed_time", "finite-time": "finite_time", "linear": "linear"}.get(protocol)
    out = {"protocol": protocol, **_d(coord.get(key))} if key else {"protocol": protocol}
    if "leader_accel_feedforward" in coord:
        out["leader_accel_feedforward"] = coord["leader_accel_feedforward"]
    return out


def _translate_000(d: dict) -> dict:
    out: dict[str, Any] = {k: d[k] for k in ("name", "description", "topology", "metrics") if k in d}
    out["category"] = "example"
    if "vehicle" in d:
        out["vehicle"] = d["vehicle"]
    out["actuation"] = {"model": "ideal"}
    leader = {"kind": "piecewise-constant-acceleration", **_d(d.get("leader")), "mode": "prescribed"}
    out["leader"] = leader
    form = _d(d.get("formation"))
    tr = _d(d.get("tracking"))
    if tr.get("psi_d") is not None:
        form["yaw"] = tr["psi_d"]
    out["formation"] = form
    ini = _d(d.get("initial"))
    coord = _d(d.get("coordination"))
    out["coordination"] = _protocol_block(coord, coord.get("protocol", "fixed-time"))
    out["position_law"] = {"law": "pid", "preset": tr.get("preset", "repro"),
                           **{k: tr[k] for k in _TRACK_POS if tr.get(k) is not None}}
    att = {"law": "euler-pid"}
    for old, new in (("kp_att", "kp"), ("ki_att", "ki"), ("kd_att", "kd"), ("attitude_integrator_clamp",
                                                                             "integrator_clamp")):
        if tr.get(old) is not None:
            att[new] = tr[old]
    out["attitude_law"] = att
    if "simulation" in d:
        out["simulation"] = d["simulation"]
    cmp_ = d.get("comparison")
    if isinstance(cmp_, dict):
        ini = {k: v for k, v in ini.items() if k == "velocities"}
        ranges = cmp_.get("ranges", [])
        ini.update({"range": ranges[0] if ranges else None, "unit_offsets": cmp_.get("unit_offsets"),
                    "special_sets": cmp_.get("special_sets", {}), "z0": cmp_.get("z0", 0.0)})
        protos = cmp_.get("protocols", ["fixed-time", "finite-time"])
        proto_axis = {"name": "protocol", "values": {p: {"coordination": _protocol_block(coord, p)}
                                                     for p in protos}}
        range_axis = {"name": "range", "field": "initial.range", "values": ranges}
        presets = cmp_.get("presets", ["repro"])
        blocks = [{"axes": [{"name": "preset", "field": "position_law.preset", "values": presets}, proto_axis,
                            range_axis]}]
        mc = _d(cmp_.get("monte_carlo"))
        if mc.get("draws", 0):
            blocks.append({"axes": [{"name": "preset", "field": "position_law.preset",
                                     "values": mc.get("presets", ["repro"])}, proto_axis, range_axis],
                           "draws": {"count": mc["draws"], "seed": mc.get("seed", 0)}})
        out["batch"] = blocks
    out["initial"] = ini
    return out


def _translate_002(d: dict) -> dict:
    out: dict[str, Any] = {k: d[k] for k in ("name", "description", "topology", "obstacles", "certificates",
                                             "metrics") if k in d}
    out["category"] = "example"
    v = _d(d.get("vehicle"))
    rotor_keys = ("kF", "kM", "motor_time_constant", "rpm_min", "rpm_max")
    out["vehicle"] = {"model": "rigid-body", **{k: v[k] for k in ("mass", "g", "inertia", "arm_length", "drag",
                                                                  "floor") if k in v}}
    if v.get("motors", True):
        out["actuation"] = {"model": "rotors", **{k: v[k] for k in rotor_keys if k in v}}
    else:
        out["actuation"] = {"model": "ideal"}
    c = _d(d.get("controller"))
    leader = {"kind": "min-jerk-line", **_d(d.get("leader"))}
    leader["mode"] = "prescribed" if c.get("leader_mode") == "ideal" else "tracked"
    out["leader"] = leader
    form = _d(d.get("formation"))
    form["yaw"] = c.get("yaw", 0.0)
    out["formation"] = form
    ini = _d(d.get("initial"))
    pos = ini.get("positions")
    if isinstance(pos, list) and pos:
        out["initial"] = {"positions": pos[1:], "leader_position": pos[0]}
    else:
        out["initial"] = ini
    out["coordination"] = {"protocol": "none"}
    presets = _d(c.get("presets")) or {"paper": {"kp": 2.0, "kv": 1.8, "kR": 1.0, "kw": 0.7},
                                       "hummingbird": {"kp": 2.0, "kv": 1.8, "kR": 1.0, "kw": 0.07}}
    run = c.get("run_presets", ["paper", "hummingbird"])
    first = _d(presets.get(run[0])) if run else {}
    out["position_law"] = {"law": "distributed-formation", **{k: first[k] for k in ("kp", "kv") if k in first}}
    out["attitude_law"] = {"law": "se3", **{k: first[k] for k in ("kR", "kw") if k in first},
                           "yaw_rate_mode": c.get("yaw_rate_mode", "exact")}
    out["batch"] = [{"axes": [{"name": "preset", "values": {
        name: {"position_law.kp": _d(presets.get(name)).get("kp"), "position_law.kv": _d(presets.get(name)).get("kv"),
               "attitude_law.kR": _d(presets.get(name)).get("kR"), "attitude_law.kw": _d(presets.get(name)).get("kw")}
        for name in run}}]}]
    sim = _d(d.get("simulation"))
    if sim:
        out["simulation"] = sim
    return out


def translate(data: dict) -> dict:
    """The stage-schema mapping of a quadswarm 0.1 scenario mapping (module docstring)."""
    d = copy.deepcopy(data)
    version = str(d.pop("paper", "000"))
    if version not in _TRANSLATORS:
        from ..errors import ConfigError
        raise ConfigError("paper", f"must be one of '000', '002' (quadswarm 0.1 files), got {version!r}")
    return _TRANSLATORS[version](d)


#: quadswarm 0.1 had one file layout per paper, named by its ``paper`` field
_TRANSLATORS = {"000": _translate_000, "002": _translate_002}
