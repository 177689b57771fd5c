"""Paper 000 closed loop: coordinate (7)/(8)/(34) -> track (9)-(14) -> derive (3)-(4).

Per-agent state (``S = 24`` columns):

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

Agent 0 is the virtual leader: its row carries the prescribed leader trajectory
(position, velocity; virtual = real) and is not integrated.

Diagnostics (``D = 19`` columns): v_hat_dot (3), U (3), thrust u (1), eta_d (3), tau (3),
reference position ``p_0 + r_i`` (3), leader velocity ``v_0`` (3).
"""

from __future__ import annotations

from .._jit import njit
from ..control.pid import track_agent
from ..coordination.protocols import coordinate_agent
from ..planning.polynomial import pp_eval
from ..vehicles.euler_drag import derivative
from .engine import DIVERGED_ATTITUDE, RUNNING, make_integrator

N_STATE = 24
X_POS, X_VEL, X_ETA, X_RATE, X_PHAT, X_VHAT, X_IPOS, X_IATT = 0, 3, 6, 9, 12, 15, 18, 21

N_DIAG = 19
D_VHAT_DOT, D_U, D_THRUST, D_ETA_D, D_TAU, D_REF_POS, D_REF_VEL = 0, 3, 6, 7, 10, 13, 16

N_HELD = 4   # thrust + 3 torques
N_WORK = 32  # leader (9) + coordination (6) + command (10)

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


@njit
def rhs(t, x, dx, diag, held, mode, work, r, model):
    """Closed-loop right-hand side of run ``r`` (see :mod:`quadswarm.sim.engine`).

    ``model = (breaks, coeffs, indptr, indices, weights, offsets, coord, track, vehicle, limits)``
    with per-run rows ``offsets (R, N+1, 3)``, ``coord (R, N_COORD)``, ``track (R, N_TRACK)``,
    ``vehicle (R, N_VEHICLE)``, ``limits (R, 1)``.
    """
    breaks, coeffs, indptr, indices, weights, offsets, coord, track, vehicle, _ = model
    lead = work[0:9].reshape((3, 3))
    pp_eval(breaks, coeffs, t, 2, lead)
    p0 = lead[0]
    v0 = lead[1]
    a0 = lead[2]
    co = work[9:15]
    cmd = work[15:25]
    off = offsets[r]
    cp = coord[r]
    tp = track[r]
    vp = vehicle[r]
    phat = x[:, X_PHAT:X_PHAT + 3]
    vhat = x[:, X_VHAT:X_VHAT + 3]
    for c in range(dx.shape[1]):
        dx[0, c] = 0.0
    for k in range(3):
        diag[0, D_REF_POS + k] = p0[k]
        diag[0, D_REF_VEL + k] = v0[k]
    for i in range(1, x.shape[0]):
        xi = x[i]
        dxi = dx[i]
        # coordinate: virtual layer of follower i from its neighbours
        coordinate_agent(i, phat, vhat, off, p0, v0, a0, indptr, indices, weights, cp, co)
        for k in range(3):
            dxi[X_PHAT + k] = co[k]
            dxi[X_VHAT + k] = co[3 + k]
        # track: PID cascade (9)-(14)
        track_agent(xi, X_PHAT, X_VHAT, co[3:6], X_IPOS, X_IATT, vp, tp, cmd, dxi)
        if mode == 1:
            for k in range(4):
                held[i, k] = cmd[3] if k == 0 else cmd[6 + k]
        if mode == 2:
            cmd[3] = held[i, 0]
            cmd[7] = held[i, 1]
            cmd[8] = held[i, 2]
            cmd[9] = held[i, 3]
        # derive: vehicle dynamics (3)-(4)
        derivative(xi, cmd[3], cmd[7], cmd[8], cmd[9], vp, dxi)
        di = diag[i]
        for k in range(3):
            di[D_VHAT_DOT + k] = co[3 + k]
            di[D_U + k] = cmd[k]
            di[D_ETA_D + k] = cmd[4 + k]
            di[D_TAU + k] = cmd[7 + k]
            di[D_REF_POS + k] = p0[k] + off[i, k]
            di[D_REF_VEL + k] = v0[k]
        di[D_THRUST] = cmd[3]


@njit
def post_step(t, x, work, r, model):
    """Write the prescribed leader into row 0 and check the attitude limit.

    Returns ``(DIVERGED_ATTITUDE, agent)`` when ``|phi|`` or ``|theta|`` of some follower
    exceeds ``limits[r, 0]`` (rad), else ``(RUNNING, -1)``.
    """
    breaks, coeffs = model[0], model[1]
    limits = model[9]
    lead = work[0:9].reshape((3, 3))
    pp_eval(breaks, coeffs, t, 2, lead)
    for k in range(3):
        x[0, X_POS + k] = lead[0, k]
        x[0, X_VEL + k] = lead[1, k]
        x[0, X_PHAT + k] = lead[0, k]
        x[0, X_VHAT + k] = lead[1, k]
    lim = limits[r, 0]
    for i in range(1, x.shape[0]):
        if abs(x[i, X_ETA]) > lim or abs(x[i, X_ETA + 1]) > lim:
            return DIVERGED_ATTITUDE, i
    return RUNNING, -1


#: compiled RK4 integrator of this model (see :func:`quadswarm.sim.engine.make_integrator`)
integrate = make_integrator(rhs, post_step, "hierarchical")


def _spec():
    from .runner import ModelSpec
    return ModelSpec(
        name="hierarchical (paper 000)", integrate=integrate, n_state=N_STATE, n_diag=N_DIAG, n_held=N_HELD,
        n_work=lambda n_agents: N_WORK, state_channels=STATE_CHANNELS, diag_channels=DIAG_CHANNELS,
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
