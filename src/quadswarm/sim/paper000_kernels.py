"""The paper-000 composition's specialised kernels, behind the composition interface.

The composition ``consensus (fixed-time | finite-time | linear) + pid + euler-pid + ideal +
euler-drag`` with a prescribed leader and a constant formation has one hand-tuned kernel left, the
digital controller of :mod:`quadswarm.sim.hierarchical_sampled` (``simulation.controller:
sampled``); its continuous-time loop runs on the generated kernel (:mod:`quadswarm.sim.generated`).

The sampled kernel takes the paper-000 parameter rows; :func:`view` assembles those from the
components' rows (the consensus row is the coordination row, the tracking row joins the pid and
euler-pid rows and the yaw).  This module also holds its state and diagnostics layout
(:data:`SPEC`): per-agent state (``S = 24`` columns)

======  =====================================================
0:3     position p (m)
3:6     velocity v (m/s)
6:9     Euler angles eta = (phi, theta, psi) (rad), Z-Y-X
9:12    Euler rates (rad/s)
12:15   virtual position p_hat (m)
15:18   virtual velocity v_hat (m/s)
18:21   position-PID integrator (m s)
21:24   attitude-PID integrator (rad s)
======  =====================================================

and diagnostics (``D = 19`` columns): v_hat_dot (3), U (3), thrust u (1), eta_d (3), tau (3),
reference position ``p_0 + r_i`` (3), leader velocity ``v_0`` (3).
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ..control import pid as T
from ..control.position_laws import Q_CLAMP, Q_FF, Q_KD, Q_KI, Q_KP, Q_TAN_TILT, Q_TILT, Q_UZ_MIN
from ..coordination import protocols as P
from ..vehicles.models import L_ATTITUDE

__all__ = ["eligible", "view", "FAST_KEYS", "SPEC"]

FAST_KEYS = {"coordinate": "coordinate:consensus", "position": "position:pid", "attitude": "attitude:euler-pid",
             "actuate": "actuate:ideal", "vehicle": "vehicle:euler-drag"}


def eligible(comp, s) -> str:
    """``""`` when the specialised kernels can run composition ``comp`` of scenario ``s``, else why not."""
    for st, key in FAST_KEYS.items():
        if comp.components[st].key != key:
            return f"{st} is {comp.components[st].name!r}"
    if comp.leader_mode != "prescribed":
        return "the leader is tracked"
    if s.formation.transition is not None:
        return "the formation changes in flight"
    return ""


def view(rs) -> SimpleNamespace:
    """The paper-000 run arrays of a run set of the paper-000 composition.

    Returns a namespace with ``topology, leader, x0 (R, N+1, 24), offsets (R, N+1, 3), coord
    (R, N_COORD), track (R, N_TRACK), vehicle (R, N_VEHICLE), limits (R, 1)``.
    """
    pp, pa = rs.params["position"], rs.params["attitude"]
    r = rs.n_runs
    track = np.zeros((r, T.N_TRACK))
    track[:, T.T_KP] = pp[:, Q_KP]
    track[:, T.T_KI] = pp[:, Q_KI]
    track[:, T.T_KD] = pp[:, Q_KD]
    track[:, T.T_FF] = pp[:, Q_FF]
    track[:, T.T_KP_ATT] = pa[:, 0]
    track[:, T.T_KI_ATT] = pa[:, 1]
    track[:, T.T_KD_ATT] = pa[:, 2]
    track[:, T.T_TILT_MAX] = pp[:, Q_TILT]
    track[:, T.T_UZ_MIN] = pp[:, Q_UZ_MIN]
    track[:, T.T_INT_CLAMP] = pp[:, Q_CLAMP]
    psi = rs.yaw[:, 1, 0]
    track[:, T.T_PSI_D] = psi
    track[:, T.T_ATT_INT_CLAMP] = pa[:, 3]
    track[:, T.T_TAN_TILT] = pp[:, Q_TAN_TILT]
    track[:, T.T_COS_PSI_D] = [math.cos(p) for p in psi]
    track[:, T.T_SIN_PSI_D] = [math.sin(p) for p in psi]
    offsets = np.broadcast_to(rs.h_coeffs[:, 0, :, 0], (r, rs.n_agents, 3)).copy()
    return SimpleNamespace(topology=rs.topology, leader=rs.leader, x0=rs.x0, offsets=offsets,
                           coord=np.ascontiguousarray(rs.params["coordinate"][:, :P.N_COORD]), track=track,
                           vehicle=np.ascontiguousarray(rs.params["vehicle"]),
                           limits=np.ascontiguousarray(rs.limits[:, L_ATTITUDE:L_ATTITUDE + 1]))


N_STATE = 24
X_POS, X_VEL, X_ETA, X_RATE, X_PHAT, X_VHAT, X_IPOS, X_IATT = 0, 3, 6, 9, 12, 15, 18, 21

N_DIAG = 19
D_VHAT_DOT, D_U, D_THRUST, D_ETA_D, D_TAU, D_REF_POS, D_REF_VEL = 0, 3, 6, 7, 10, 13, 16

STATE_CHANNELS = {
    "position": (X_POS, 3), "velocity": (X_VEL, 3), "attitude": (X_ETA, 3),
    "attitude_rate": (X_RATE, 3), "virtual_position": (X_PHAT, 3),
    "virtual_velocity": (X_VHAT, 3), "position_integral": (X_IPOS, 3),
    "attitude_integral": (X_IATT, 3),
}
DIAG_CHANNELS = {
    "virtual_acceleration": (D_VHAT_DOT, 3), "virtual_input": (D_U, 3), "thrust": (D_THRUST, 1),
    "attitude_desired": (D_ETA_D, 3), "torque": (D_TAU, 3), "reference_position": (D_REF_POS, 3),
    "leader_velocity": (D_REF_VEL, 3),
}


def _spec():
    from .runner import ModelSpec
    return ModelSpec(
        name="sampled (paper 000)", integrate=None, n_state=N_STATE, n_diag=N_DIAG, n_held=0,
        n_work=lambda n_agents: 0, state_channels=STATE_CHANNELS, diag_channels=DIAG_CHANNELS,
        units={"position": "m", "velocity": "m/s", "attitude": "rad", "attitude_rate": "rad/s",
               "virtual_position": "m", "virtual_velocity": "m/s", "position_integral": "m s",
               "attitude_integral": "rad s", "virtual_acceleration": "m/s^2", "virtual_input": "m/s^2",
               "thrust": "N", "attitude_desired": "rad", "torque": "N m (eq. 4 units)",
               "reference_position": "m", "leader_velocity": "m/s", "formation_offset": "m",
               "status_time": "s"},
        axis_labels={"attitude": ["roll phi", "pitch theta", "yaw psi"],
                     "attitude_rate": ["phi_dot", "theta_dot", "psi_dot"],
                     "attitude_desired": ["phi_d", "theta_d", "psi_d"]},
    )


SPEC = _spec()
