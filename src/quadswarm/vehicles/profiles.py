"""Named vehicle profiles: published parameter sets for the rigid body (eq. (3) of paper 002) and its rotors.

A profile fills the ``vehicle`` block (``model: rigid-body``, ``mass``, ``inertia``, ``arm_length``) and,
when the actuation is the rotor chain (or not given), the ``actuation`` block (``model: rotors``, ``kF``,
``kM``, ``motor_time_constant``, ``rpm_min``, ``rpm_max``) of a scenario::

    vehicle:
      profile: crazyflie-2.x      # the profile's values ...
      mass: 0.032                 # ... and the fields written beside it override them

Setting ``vehicle.profile`` by an override or a batch axis writes the profile's values over the current
ones; later keys of the same overlay override them again (:func:`quadswarm.scenarios.build.apply_overlay`).

The rotor model is the "+" layout of :mod:`quadswarm.vehicles.motors` (rotor 0 on +x_B, 1 on -x_B, 2 on
+y_B, 3 on -y_B, speeds in rpm, one first-order motor time constant).  A vehicle built in the "x" layout
(the Crazyflie) is the same rigid body with its body x axis turned 45 deg about z_B, onto a motor arm;
with ``I_xx = I_yy`` and no products of inertia its inertia is the same in both frames, and ``arm_length``
is the distance from the centre to a rotor axis.  Constants given per (rad/s)^2 are converted with
``1 rad/s = 60 / (2 pi) rpm``.

Every value carries its source in :attr:`VehicleProfile.sources`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError

__all__ = ["VehicleProfile", "PROFILES", "PROFILE_NAMES", "RAD_S_PER_RPM", "expand_profile", "profile_overlay"]

#: (rad/s) per rpm
RAD_S_PER_RPM = 2.0 * math.pi / 60.0
VEHICLE_FIELDS = ("mass", "inertia", "arm_length")
ROTOR_FIELDS = ("kF", "kM", "motor_time_constant", "rpm_min", "rpm_max")


@dataclass(frozen=True)
class VehicleProfile:
    """One published parameter set: rigid body (``mass`` kg, ``inertia`` kg m^2, ``arm_length`` m) and rotors
    (``kF`` N/rpm^2, ``kM`` N m/rpm^2, ``motor_time_constant`` s, ``rpm_min``, ``rpm_max`` rpm)."""

    name: str
    description: str
    mass: float
    inertia: tuple[float, float, float]
    arm_length: float
    kF: float
    kM: float
    motor_time_constant: float
    rpm_min: float
    rpm_max: float
    sources: dict[str, str] = field(default_factory=dict)

    def vehicle_block(self) -> dict[str, Any]:
        """The ``vehicle`` fields this profile sets."""
        return {"model": "rigid-body", "mass": self.mass, "inertia": list(self.inertia),
                "arm_length": self.arm_length}

    def actuation_block(self) -> dict[str, Any]:
        """The ``actuation`` fields this profile sets (the rotor chain)."""
        return {"model": "rotors", "kF": self.kF, "kM": self.kM, "motor_time_constant": self.motor_time_constant,
                "rpm_min": self.rpm_min, "rpm_max": self.rpm_max}

    def hover_rpm(self, g: float = 9.81) -> float:
        """Rotor speed (rpm) at which the four rotors carry the weight: ``sqrt(m g / (4 kF))``."""
        return math.sqrt(self.mass * g / (4.0 * self.kF))


def _per_rpm2(per_rad_s2: float) -> float:
    """A constant per (rad/s)^2 as per rpm^2."""
    return per_rad_s2 * RAD_S_PER_RPM ** 2


# Crazyflie 2.x: gym-pybullet-drones' cf2x.urdf (Panerati et al., "Learning to Fly", IROS 2021), whose
# values come from the identification of Foerster (ETH Zurich, 2015) and Landry (MIT, 2015).
_CF_MASS, _CF_KF, _CF_T2W = 0.027, 3.16e-10, 2.25
_CRAZYFLIE = VehicleProfile(
    name="crazyflie-2.x",
    description="Bitcraze Crazyflie 2.x nano quadrotor (27 g, 'x' layout flown as '+', brushed motors)",
    mass=_CF_MASS,
    inertia=(1.4e-5, 1.4e-5, 2.17e-5),
    arm_length=0.0397,
    kF=_CF_KF,
    kM=7.94e-12,
    motor_time_constant=0.072,
    rpm_min=0.0,
    rpm_max=math.sqrt(_CF_T2W * 9.81 * _CF_MASS / (4.0 * _CF_KF)),
    sources={
        "mass": "gym-pybullet-drones cf2x.urdf (mass 0.027 kg; Panerati et al. 2021)",
        "inertia": "gym-pybullet-drones cf2x.urdf (ixx = iyy = 1.4e-5, izz = 2.17e-5 kg m^2)",
        "arm_length": "gym-pybullet-drones cf2x.urdf (arm 0.0397 m, centre to rotor axis)",
        "kF": "gym-pybullet-drones cf2x.urdf (kf 3.16e-10 N/rpm^2)",
        "kM": "gym-pybullet-drones cf2x.urdf (km 7.94e-12 N m/rpm^2)",
        "motor_time_constant": "RotorPy crazyflie_params.py (tau_m 0.072 s; its sources: Eschmann et al. 2024, "
                               "arXiv:2404.07837)",
        "rpm_min": "none given by the sources (brushed motors can stop)",
        "rpm_max": "derived: the speed at which 4 rotors give cf2x.urdf's thrust-to-weight ratio 2.25, "
                   "sqrt(2.25 m g / (4 kF)) = 21 714 rpm",
    },
)

# AscTec Hummingbird: RotorS (Furrer et al., "RotorS - A Modular Gazebo MAV Simulator Framework", 2016),
# rotors_description/urdf/hummingbird.xacro, a '+' quadrotor.
_HB_KF_RAD = 8.54858e-6          # N / (rad/s)^2, RotorS motor_constant
_HB_MOMENT = 0.016               # m, RotorS moment_constant: yaw torque = moment_constant * thrust
_HUMMINGBIRD = VehicleProfile(
    name="asctec-hummingbird",
    description="Ascending Technologies Hummingbird (0.68 kg, '+' layout), as modelled by RotorS",
    mass=0.68,
    inertia=(0.007, 0.007, 0.012),
    arm_length=0.17,
    kF=_per_rpm2(_HB_KF_RAD),
    kM=_per_rpm2(_HB_MOMENT * _HB_KF_RAD),
    motor_time_constant=0.0125,
    rpm_min=0.0,
    rpm_max=838.0 / RAD_S_PER_RPM,
    sources={
        "mass": "RotorS hummingbird.xacro (mass 0.68 kg: its body link; RotorS adds the four rotor links' own small "
                "masses, not included here)",
        "inertia": "RotorS hummingbird.xacro (body inertia ixx = iyy = 0.007, izz = 0.012 kg m^2; rotor links not "
                   "included)",
        "arm_length": "RotorS hummingbird.xacro (arm_length 0.17 m)",
        "kF": "RotorS hummingbird.xacro (motor_constant 8.54858e-6 N/(rad/s)^2), converted to N/rpm^2",
        "kM": "RotorS hummingbird.xacro (moment_constant 0.016 m times motor_constant), converted to N m/rpm^2",
        "motor_time_constant": "RotorS hummingbird.xacro (time_constant_up 0.0125 s; its time_constant_down "
                               "0.025 s has no counterpart in the one-constant motor model)",
        "rpm_min": "none given by the source",
        "rpm_max": "RotorS hummingbird.xacro (max_rot_velocity 838 rad/s = 8002 rpm)",
    },
)

# The vehicle of paper 002's simulations (docs/paper-002.md: Sec. 5 values; J from the so3 simulator).
_PAPER_002 = VehicleProfile(
    name="paper-002",
    description="paper 002's simulated quadrotor (Sec. 5; inertia from the so3 simulator)",
    mass=0.98,
    inertia=(2.64e-3, 2.64e-3, 4.96e-3),
    arm_length=0.2,
    kF=8.98e-9,
    kM=2.5e-9,
    motor_time_constant=0.033,
    rpm_min=1200.0,
    rpm_max=35000.0,
    sources={k: "paper 002, Sec. 5 (docs/paper-002.md)" for k in VEHICLE_FIELDS + ROTOR_FIELDS}
    | {"inertia": "the so3 simulator's default (paper 002's eq. (40) is lost; docs/paper-002.md)"},
)

PROFILES: dict[str, VehicleProfile] = {p.name: p for p in (_CRAZYFLIE, _HUMMINGBIRD, _PAPER_002)}
PROFILE_NAMES: tuple[str, ...] = tuple(PROFILES)


def _profile(name: Any, where: str = "vehicle.profile") -> VehicleProfile:
    if not isinstance(name, str) or name not in PROFILES:
        raise ConfigError(where, f"unknown vehicle profile {name!r}; known: {', '.join(PROFILE_NAMES)}")
    return PROFILES[name]


def _check_model(vehicle: dict, where: str) -> None:
    model = vehicle.get("model", "rigid-body")
    if model != "rigid-body":
        raise ConfigError(where, f"a profile describes a rigid body with rotors; vehicle.model is {model!r} "
                          "(use model: rigid-body)")


def expand_profile(data: dict) -> dict:
    """A scenario mapping with its ``vehicle.profile`` expanded: the profile's values for every field the
    ``vehicle`` block (and a rotor ``actuation`` block, or a missing one) does not give itself."""
    vehicle = data.get("vehicle")
    if not isinstance(vehicle, dict) or vehicle.get("profile") is None:
        return data
    p = _profile(vehicle["profile"])
    _check_model(vehicle, "vehicle.profile")
    out = dict(data)
    out["vehicle"] = {**p.vehicle_block(), **vehicle}
    act = data.get("actuation")
    if act is None or (isinstance(act, dict) and act.get("model", "rotors") == "rotors"):
        out["actuation"] = {**p.actuation_block(), **(act or {})}
    return out


def profile_overlay(data: dict, name: Any, where: str) -> None:
    """Set ``vehicle.profile`` in a scenario mapping in place, writing the profile's values over the current
    ones (the rotor block too when the actuation is the rotor chain)."""
    p = _profile(name, where)
    vehicle = data.get("vehicle") if isinstance(data.get("vehicle"), dict) else {}
    _check_model(vehicle, where)
    data["vehicle"] = {**vehicle, **p.vehicle_block(), "profile": p.name}
    act = data.get("actuation")
    if act is None or (isinstance(act, dict) and act.get("model") == "rotors"):
        data["actuation"] = {**(act or {}), **p.actuation_block()}
