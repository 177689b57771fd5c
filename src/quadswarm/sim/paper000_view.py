"""The paper-000 parameter rows of a run set of the paper-000 composition, for the independent numpy reference.

``benchmarks/reference_numpy.py`` integrates paper 000's closed loop (7)/(8)/(34), (9)-(14) and (3)-(4) from
its own parameter rows (:mod:`quadswarm.control.pid`'s tracking row, the consensus row, the vehicle row);
:func:`view` assembles those from the components' rows (the consensus row is the coordination row, the
tracking row joins the pid and euler-pid rows and the yaw).  ``tests/sim/test_reference_agreement.py`` checks
the composed engine against that reference.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ..control import pid as T
from ..control.position_laws import Q_CLAMP, Q_FF, Q_KD, Q_KI, Q_KP, Q_TAN_TILT, Q_TILT, Q_UZ_MIN
from ..coordination import protocols as P
from ..vehicles.models import L_ATTITUDE

__all__ = ["view"]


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
